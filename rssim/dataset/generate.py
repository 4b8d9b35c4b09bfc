"""`rssim generate OUT`: paired RS-blurry / GS-sharp sequences in the BS-RSCD layout.

* ``OUT/<split>/rssim/<seq>/`` is an `rssim render` folder (scene.xml, assets/, EXRs, gt/);
  the camera pipeline makes ``OUT/<split>/rolling/<seq>/<k>.png`` and ``global/``
  (`rssim.dataset.sequence`); the sequence's meta.json is written last and marks it
  complete (seeds, splits and shards: `rssim.dataset.plan`);
* a killed run resumes (render_scene resumes frame by frame; everything else is a
  deterministic function of the seed) and ends byte-identical to an uninterrupted one.

``OUT/.rssim-dataset.json`` records the dataset identity (config, seed, splits, gt):
another identity is refused unless ``overwrite``.  ``OUT/manifest.json`` and
``OUT/motion_histogram.png`` are written once all N sequences are complete (by the run
that completes them, or by ``finalize``).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import shutil
from pathlib import Path

from folderlock import FolderLock, holder, live_lock_below

from .. import __version__
from ..errors import RssimError
from ..io import cannot_write, check_path, write_json
from ..layout import DatasetLayout, sequence_name
from .plan import GenerateSettings, is_complete, plan
from .runners import make_runner
from .sequence import run_sequence


def _claim(out: Path, settings: GenerateSettings) -> None:
    """Refuse an OUT holding another dataset; with overwrite, clear it first."""
    layout = DatasetLayout(out)
    ident = layout.identity
    mine = json.loads(json.dumps(settings.identity()))
    if ident.is_file():
        try:
            theirs = json.loads(ident.read_text())
        except ValueError:
            theirs = None
        if theirs == mine:
            _claim_count(layout, settings)
            return
        if not settings.overwrite:
            raise RssimError(
                f"{out}: holds a dataset with a different config, seed, splits or gt "
                f"(see {ident.name}); use --overwrite to replace it"
            )
    elif out.is_dir() and any(out.iterdir()) and not settings.overwrite:
        raise RssimError(
            f"{out}: exists and is not an rssim dataset; use --overwrite or another folder"
        )
    if settings.overwrite and out.is_dir():
        # two overwrites at once: the second is one line, not a crash inside rmtree (#37)
        with FolderLock(out, error=RssimError):
            _refuse_while_written(layout)
            for p in layout.top_level():
                if p.is_dir():
                    shutil.rmtree(p)
                elif p.exists():
                    p.unlink()
            write_json(ident, mine)
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise cannot_write(out, e)
    write_json(ident, mine)


def _refuse_while_written(layout: DatasetLayout) -> None:
    """--overwrite must not remove a sequence another process is writing."""
    busy = live_lock_below(layout.root, f"*/{layout.RENDER}/*")
    if busy is not None:
        raise RssimError(
            f"{layout.root}: cannot --overwrite while {busy[0]} is being written by {holder(busy[1])}"
        )


def _claim_count(layout: DatasetLayout, settings: GenerateSettings) -> None:
    """The same dataset with fewer sequences than OUT holds: the extra ones would stay on
    disk outside manifest.json (and be read by trainers), so refuse, or with overwrite
    remove them."""
    wanted = {sequence_name(j) for j in range(settings.sequences)}
    extra = [p for p in layout.sequences_on_disk() if p.name not in wanted]
    if not extra:
        return
    if not settings.overwrite:
        names = sorted({p.name for p in extra})
        raise RssimError(
            f"{layout.root}: holds sequences beyond --sequences {settings.sequences} "
            f"({', '.join(names[:3])}{', ...' if len(names) > 3 else ''}), which would stay "
            f"outside manifest.json; ask for them, use --overwrite to remove them, or another "
            f"folder"
        )
    _refuse_while_written(layout)
    for p in extra:
        shutil.rmtree(p)
    layout.manifest.unlink(missing_ok=True)  # rewritten for the sequences asked for


def generate(out: str | Path, settings: GenerateSettings, progress: bool = True) -> Path | None:
    """Generate (or resume) the dataset; returns manifest.json once all N are complete.

    Python API of `rssim generate`::

        from rssim.dataset.generate import GenerateSettings, generate
        from rssim.dataset.config import load_config
        generate("data/rssim", GenerateSettings(sequences=4, config=load_config("small.toml")))
    """
    out = Path(out)
    settings.validate()
    check_path(out, "OUT")
    runner = make_runner(
        settings.workers, settings.threads, settings.ray
    )  # Ray connects before any write
    _claim(out, settings)
    tasks = [t for t in plan(out, settings) if not is_complete(t)]
    runner(
        functools.partial(run_sequence, settings=settings),
        tasks,
        settings.config.render.frames,
        progress,
        "rssim generate",
    )
    all_tasks = plan(out, dataclasses.replace(settings, shard=(0, 1)))
    if all(is_complete(t) for t in all_tasks):
        return finalize(out, settings)
    return None


def finalize(out: str | Path, settings: GenerateSettings) -> Path:
    """Write manifest.json and motion_histogram.png; every sequence must be complete."""
    out = Path(out)
    settings.validate()
    layout = DatasetLayout(out)
    ident = layout.identity
    if not ident.is_file() or json.loads(ident.read_text()) != json.loads(
        json.dumps(settings.identity())
    ):
        raise RssimError(f"{out}: no dataset with this config, seed, splits and gt to finalize")
    tasks = plan(out, dataclasses.replace(settings, shard=(0, 1)))
    missing = [t.name for t in tasks if not is_complete(t)]
    if missing:
        raise RssimError(
            f"{out}: {len(missing)} of {len(tasks)} sequences are incomplete "
            f"(first: {missing[0]}); run the remaining shards first"
        )
    metas = [json.loads(t.render_folder().meta.read_text()) for t in tasks]
    assets: dict = {}
    for m in metas:
        for a in m["generator"]["assets"]:
            assets.setdefault((a["source"], a["licence"]), set()).add(a["name"])
    import drjit
    import mitsuba

    manifest = {
        **settings.identity(),
        "versions": {
            "rssim": __version__,
            "mitsuba": mitsuba.__version__,
            "drjit": drjit.__version__,
        },
        "split_rule": "u_j = frac((j + 0.5) * golden ratio); split = the cumulative weight interval holding u_j",
        "seed_rule": "sequence seed = numpy SeedSequence([dataset seed, j]).generate_state(1)[0]",
        "layout": "<split>/rolling/<seq>/<k:05d>.png (RS blurry, camera pipeline), <split>/global/<seq>/ "
        "(GS sharp), <split>/rssim/<seq>/ (rssim render folder; meta.json written last)",
        "sequences": [
            {
                "index": t.index,
                "name": t.name,
                "split": t.split,
                "seed": t.seed,
                "ego": m["generator"]["scene"]["ego"]["mode"],
                "frames": len(m["frames"]),
            }
            for t, m in zip(tasks, metas)
        ],
        "assets": [
            {"source": s, "licence": lic, "files": sorted(names)}
            for (s, lic), names in sorted(assets.items())
        ],
    }
    from .measure.stats import motion_histogram

    motion_histogram(metas, [t.split for t in tasks], layout.motion_histogram)
    write_json(layout.manifest, manifest)
    return layout.manifest
