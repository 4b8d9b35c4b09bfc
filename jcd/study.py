"""`jcd study CONFIG --out DIR [--resume]`: train every arm alike, score every arm everywhere.

Steps, each resumable (a killed study continues where it stopped with ``--resume``):

1. **Data**: generated arms run ``rssim generate`` or ``rssim synth-rowcopy`` (subprocesses:
   jcd imports nothing from rssim) with the same seed, scenes and size, into
   ``DIR/data/<recipe>-<hash>`` (identical commands share a folder; rssim itself resumes
   an interrupted generation byte-identically).
2. **Training**: ``DIR/arms/<run>/`` is a `jcd train` run folder (its config.toml is the
   config used): same model, steps and seeds for every arm; the cosine schedule spans the
   steps.  A run is an arm trained with one of ``[study] seeds``: ``<arm>`` for the
   study's ``seed``, ``<arm>__seed<k>`` for another.  A finetune arm starts from its base
   arm's weights of the same seed.  Finished runs keep ``weights.pt`` (model only, half
   precision).
3. **Scoring**: every run on every test set with `jcd.evaluate.evaluate` (the published
   protocol; two-frame windows for single-warp models) into ``DIR/scores/<run>/<test>/``.
4. **Report** (`jcd.study_report`): results.md (over several seeds: mean and range),
   results.csv (a row per seed), bars.png, curves.png, sheets/<test>.png.

``DIR/study.toml`` is the study config as given; a second study into the same folder with
another config is refused unless it is the same config (--resume), a config that only adds
arms or test sets to it (--resume: the new arms are trained and scored, the rest kept), or
--overwrite.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from folderlock import LOCK_NAME, FolderLock

from .config import ConfigError, to_toml
from .study_config import (
    GENERATED,
    Arm,
    StudyConfig,
    TestSet,
    load_study,
    parse_test_spec,
    with_data,
)

RSSIM = (sys.executable, "-m", "rssim")


class StudyError(ValueError):
    pass


@dataclass(frozen=True)
class TestTarget:
    """A test set: a generated/dataset arm's held-out split or a [[tests]] folder."""

    name: str
    root: Path
    layout: str
    split: str
    readout_direction: str = "top_to_bottom"
    readout_ratio: float = 1.0


class Study:
    def __init__(self, cfg: StudyConfig, out: Path, log=print):
        self.cfg, self.out, self.log = cfg, out, log

    # ---------------------------------------------------------------- data
    def generate_command(self, arm: Arm, out: Path) -> list[str]:
        g, s = self.cfg.generate, self.cfg.study
        tool = "generate" if arm.kind == "rssim" else "synth-rowcopy"
        cmd = [
            *RSSIM,
            tool,
            str(out),
            "--sequences",
            str(arm.sequences or g.sequences),
            "--frames",
            str(g.frames),
            "--size",
            f"{g.size[0]}x{g.size[1]}",
            "--spp",
            str(g.spp),
            "--seed",
            str(s.seed),
            "--splits",
            g.splits,
            "--gt",
            # the displacement supervision's ground truth (row copy has none)
            "rs_to_gs" if arm.kind == "rssim" else "none",
            "--no-progress",
        ]
        config = arm.config or g.config
        if config:
            cmd += ["--config", str(Path(config).resolve())]
        if arm.kind == "rowcopy":
            cmd += ["--rowcopy-average", str(arm.rowcopy_average)]
            if arm.rowcopy_fps:
                cmd += ["--rowcopy-fps", f"{arm.rowcopy_fps:g}"]
        return cmd

    def data_folder(self, arm: Arm) -> Path:
        """Where a generated arm's data lives: named by its recipe and a hash of its command,
        with the rssim config's contents in place of its path (a moved checkout keeps its
        data)."""
        cmd = self.generate_command(arm, Path("OUT"))[len(RSSIM) :]
        if "--config" in cmd:
            at = cmd.index("--config") + 1
            cmd[at] = hashlib.sha256(Path(cmd[at]).read_bytes()).hexdigest()
        key = hashlib.sha256(json.dumps(cmd).encode()).hexdigest()[:10]
        return self.out / "data" / f"{arm.kind}-{key}"

    def ensure_data(self, arm: Arm) -> None:
        folder = self.data_folder(arm)
        if (folder / "manifest.json").is_file():
            return
        self.log(f"study: generating {arm.name} -> {folder.relative_to(self.out)}")
        cmd = self.generate_command(arm, folder)
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            last = (p.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise StudyError(
                f"{' '.join(cmd[len(RSSIM) - 1 : len(RSSIM) + 1])} for arm {arm.name} failed: {last}"
            )

    def check_plan(self, arm: Arm) -> None:
        """`check_splits` before anything is generated: ``rssim generate --plan`` says
        which split each sequence would go to, and writes nothing."""
        cmd = [*self.generate_command(arm, self.data_folder(arm)), "--plan"]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            last = (p.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise StudyError(f"arm {arm.name}: its generate command is refused: {last}")
        self._refuse_empty_splits(arm, {s["split"] for s in json.loads(p.stdout)["sequences"]})

    def check_splits(self, arm: Arm) -> None:
        """Refuse, before any training, a generated arm whose sequences left its train or
        test split empty (rssim assigns splits by sequence index: a small ``sequences``
        may give no test sequence)."""
        folder = self.data_folder(arm)
        self._refuse_empty_splits(
            arm, {s for s in ("train", "test") if (folder / s / "rolling").is_dir()}
        )

    def _refuse_empty_splits(self, arm: Arm, present: set[str]) -> None:
        for split in ("train", "test"):
            if split not in present:
                raise StudyError(
                    f"arm {arm.name}: its {arm.sequences or self.cfg.generate.sequences} "
                    f"sequences give no {split} sequence under splits "
                    f"{self.cfg.generate.splits!r} (raise sequences)"
                )

    def sources(self, arm: Arm) -> list[tuple[str, str, float]]:
        """(root, layout, weight) of an arm's training data."""
        if arm.kind in GENERATED:
            return [(str(self.data_folder(arm)), "bsrscd", 1.0)]
        if arm.kind == "dataset":
            return [(arm.root, arm.layout, 1.0)]
        if arm.kind == "mixture":
            out = []
            for part, w in zip(arm.parts, arm.weights):
                out += [(r, lay, w * pw) for r, lay, pw in self.sources(self.cfg.arm(part))]
            return out
        return self.sources(self.cfg.arm(arm.data))  # finetune

    def train_split(self, arm: Arm) -> str:
        base = self.cfg.arm(arm.data) if arm.kind == "finetune" else arm
        return base.train_split if base.kind == "dataset" else "train"

    # ---------------------------------------------------------------- training
    @property
    def scored_arms(self) -> list[Arm]:
        """The arms that are rows of the tables (not the data-only ones)."""
        return [a for a in self.cfg.arms if a.trained]

    @property
    def seeds(self) -> tuple[int, ...]:
        """The training seeds of every learned arm, the first the one sheets show."""
        return self.cfg.study.train_seeds

    def run_name(self, arm: Arm, seed: int) -> str:
        """The arm trained with ``seed``: its folder under arms/ and scores/ (the study's
        own seed keeps the arm's name, so a study that gained seeds keeps its runs)."""
        return arm.name if seed == self.cfg.study.seed else f"{arm.name}__seed{seed}"

    def arm_folder(self, arm: Arm, seed: int | None = None) -> Path:
        """``seed`` None: the first training seed."""
        return self.out / "arms" / self.run_name(arm, self.seeds[0] if seed is None else seed)

    def train_arm(
        self,
        arm: Arm,
        steps: int,
        folder: Path,
        seed: int,
        corrector_overrides: dict | None = None,
    ) -> Path:
        """Train ``arm`` with ``seed`` for ``steps`` into ``folder`` (resuming a partial
        run); returns weights.pt."""
        from . import checkpoint
        from .data import RSCDWindows, scan
        from .train import train

        weights = folder / "weights.pt"
        if weights.is_file():
            return weights
        t = self.cfg.training_of(arm)
        window = 2 if t.model.single_warp else 3
        windows = sum(
            len(RSCDWindows(scan(r, self.train_split(arm), lay), frames=window))
            for r, lay, _ in self.sources(arm)
        )
        per_epoch = max(1, windows // t.data.batch_size)
        init = (
            str(self.arm_folder(self.cfg.arm(arm.base), seed) / "weights.pt")
            if arm.kind == "finetune"
            else ""
        )
        cfg = with_data(
            t, self.sources(arm), self.train_split(arm), math.ceil(steps / per_epoch), init
        )
        cfg = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, seed=seed))
        if corrector_overrides:
            corrector = dataclasses.replace(cfg.corrector, **corrector_overrides)
            cfg = dataclasses.replace(cfg, corrector=corrector)
        folder.mkdir(parents=True, exist_ok=True)
        config_path = (
            folder.parent / f"{folder.name}.toml"
        )  # outside the run folder: train copies it in
        config_path.write_text(to_toml(cfg))
        ckpt = folder / "checkpoint.pt"
        resume = ckpt.is_file()
        if resume and checkpoint.load(ckpt).get("step", 0) >= steps:
            pass
        else:
            self.log(
                f"study: training {folder.name} ({steps} steps{', resumed' if resume else ''})"
            )
            train(
                config_path,
                folder,
                resume=resume,
                max_steps=steps,
                progress=False,
                overwrite=not resume,
            )
        state = checkpoint.load(ckpt)
        model = checkpoint.model_from(state, ckpt)
        checkpoint.save_weights(weights, model)
        return weights

    # ---------------------------------------------------------------- scoring
    def test_targets(self) -> list[TestTarget]:
        targets = []
        for a in self.cfg.arms:
            if a.kind in GENERATED:
                folder = self.data_folder(a)
                targets.append(
                    TestTarget(
                        a.name, folder, "bsrscd", "test", readout_ratio=readout_ratio_of(folder)
                    )
                )
            elif a.kind == "dataset":
                targets.append(TestTarget(a.name, Path(a.root), a.layout, a.test_split))
        targets += [
            TestTarget(
                t.name, Path(t.root), t.layout, t.split, t.readout_direction, t.readout_ratio
            )
            for t in self.cfg.tests
        ]
        return targets

    @property
    def window(self) -> int:
        """Frames per window of every arm (the classical one is scored alike)."""
        return 2 if self.cfg.training.model.single_warp else 3

    def score(self, run_name: str, weights: Path | None, target: TestTarget) -> dict:
        """``weights`` None: the classical arm, with the target's readout ratio."""
        from .evaluate import evaluate

        folder = self.out / "scores" / run_name / target.name
        done = folder / "summary.json"
        if done.is_file():
            return json.loads(done.read_text())
        self.log(f"study: scoring {run_name} on {target.name}")
        summary = evaluate(
            weights,
            target.root,
            target.split,
            target.layout,
            folder,
            "cpu" if self.cfg.training.train.device == "cpu" else self.cfg.training.train.device,
            readout_direction=target.readout_direction,
            unroll_ratio=None if weights is not None else target.readout_ratio,
            unroll_window=self.window,
            readout_ratio=target.readout_ratio,
        )
        done.write_text(json.dumps(summary, indent=1, sort_keys=True))
        return summary

    # ---------------------------------------------------------------- all of it
    def run(self) -> Path:
        from .study_report import write_report

        for arm in self.cfg.arms:
            if arm.kind in GENERATED:
                self.ensure_data(arm)
                self.check_splits(arm)
        # (arm, seed) -> weights; the classical arm has no seed and no weights
        weights: dict[tuple[str, int | None], Path | None] = {}
        for seed in self.seeds:  # seed by seed: a killed study has whole seeds trained
            for arm in self.scored_arms:
                if arm.kind == "classical":
                    weights[(arm.name, None)] = None
                    continue
                folder = self.arm_folder(arm, seed)
                weights[(arm.name, seed)] = self.train_arm(
                    arm, self.cfg.steps_of(arm), folder, seed
                )
        ablation = None
        if self.cfg.study.identity_ablation_steps:
            first = self.scored_arms[0]
            ablation = self.out / "arms" / f"{first.name}__default_init"
            self.train_arm(
                first,
                self.cfg.study.identity_ablation_steps,
                ablation,
                self.seeds[0],
                {"base": "published"},
            )
        runs = {
            (a, seed, t.name): self.score(
                a if seed is None else self.run_name(self.cfg.arm(a), seed), w, t
            )
            for (a, seed), w in weights.items()
            for t in self.test_targets()
        }
        return write_report(self, runs, ablation)


def readout_ratio_of(dataset: Path) -> float:
    """Readout span / frame period of a generated dataset's camera (its first meta.json);
    1.0 when it records none."""
    from .data import readout_ratio_in

    for meta in sorted(Path(dataset).glob("*/rssim/*/meta.json")):
        ratio = readout_ratio_in(meta)
        return 1.0 if ratio is None else ratio
    return 1.0


def growth_refused(held_path: Path, new: StudyConfig) -> str:
    """Why the study held in ``held_path`` cannot be continued as ``new`` ("" when it can).
    It can when ``new`` only adds arms, seeds or test sets: everything the held study made (data,
    arm folders, scores, all keyed by name or recipe) then stays what ``new`` would make."""
    try:
        held = load_study(held_path)
    except ConfigError as e:
        return f"its study.toml no longer loads: {e}"
    if not set(held.study.train_seeds) <= set(new.study.train_seeds):
        return "[study] seeds lost a seed"
    for section in ("study", "generate", "training"):
        if section == "study":  # seeds may grow (above)
            same = dataclasses.replace(held.study, seeds=()) == dataclasses.replace(
                new.study, seeds=()
            )
        else:
            same = getattr(held, section) == getattr(new, section)
        if not same:
            table = (
                "[model], [loss], [data] or [train]" if section == "training" else f"[{section}]"
            )
            return f"{table} changed"
    arms = {a.name: a for a in new.arms}
    for a in held.arms:
        if a.name not in arms:
            return f"arm {a.name} removed"
        if arms[a.name] != a:
            return f"arm {a.name} changed"
    tests = {t.name: t for t in new.tests}
    for t in held.tests:
        if tests.get(t.name) != t:
            return f"test set {t.name} {'changed' if t.name in tests else 'removed'}"
    return ""


def prepare_folder(
    config_path: Path,
    new: StudyConfig,
    out: Path,
    resume: bool,
    overwrite: bool,
    tests: tuple[TestSet, ...] = (),
) -> None:
    """A study folder for this config (and the command line's test sets, kept in the held
    study.toml as [[tests]] tables): refuse another study's folder unless --overwrite.
    ``new`` is this config parsed (with ``tests``): ``--resume`` also continues a held
    study that it only adds arms or test sets to, and the folder then holds it."""
    held = out / "study.toml"
    text = Path(config_path).read_text()
    if tests:
        text += "\n# added by jcd study --test\n" + "".join(
            f"[[tests]]\nname = {json.dumps(t.name)}\nroot = {json.dumps(t.root)}\n"
            f"readout_ratio = {t.readout_ratio!r}\n"
            for t in tests
        )
    if held.is_file():
        if held.read_text() == text and resume:
            return
        if resume and not overwrite:
            why = growth_refused(held, new)
            if why:
                raise StudyError(
                    f"{out}: holds another study ({why}); --resume continues a study whose "
                    f"config only gained arms or test sets (--overwrite starts over)"
                )
            partial = held.with_name("study.toml.partial")  # a kill leaves the old one whole
            partial.write_text(text)
            partial.replace(held)
            return
        if not overwrite:
            what = "this study" if held.read_text() == text else "another study"
            raise StudyError(
                f"{out}: holds {what}; use --resume to continue it or --overwrite to start over"
            )
        for child in _contents(out):  # the folder's lock stays: this process holds it
            shutil.rmtree(child) if child.is_dir() and not child.is_symlink() else child.unlink()
    elif out.exists() and _contents(out) and not overwrite:
        raise StudyError(f"{out}: not empty and not a study folder (use --overwrite to replace it)")
    out.mkdir(parents=True, exist_ok=True)
    held.write_text(text)


def _contents(out: Path) -> list[Path]:
    """What ``out`` holds besides its writer's lock file."""
    return [p for p in out.iterdir() if p.name != LOCK_NAME] if out.is_dir() else []


def run_study(
    config_path: str | Path,
    out: str | Path,
    resume: bool = False,
    overwrite: bool = False,
    log=print,
    tests: tuple[str, ...] = (),
) -> Path:
    """Validate everything, then run (or continue) the study; returns results.md.
    ``tests``: ``NAME=PATH[:r=R]`` test sets added to the config's [[tests]]."""
    config_path, out = Path(config_path), Path(out)
    if resume and overwrite:
        raise StudyError(
            "--resume continues the study in --out and --overwrite replaces it: give one"
        )
    if resume and not (out / "study.toml").is_file():
        raise StudyError(f"{out}: holds no study to resume (no study.toml); leave out --resume")
    try:
        extra = tuple(parse_test_spec(s) for s in tests)
        cfg = load_study(config_path, extra)
    except ConfigError as e:
        raise StudyError(str(e))
    study = Study(cfg, out, log)
    for arm in cfg.arms:  # a split left empty shows before any data is generated
        if arm.kind in GENERATED:
            study.check_plan(arm)
    # one study writes a folder; one refused before writing leaves none behind
    with FolderLock(out, error=StudyError):
        prepare_folder(config_path, cfg, out, resume, overwrite, extra)
        return study.run()
