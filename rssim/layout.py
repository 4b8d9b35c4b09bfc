"""Where every output file lives: the folder layouts of docs/conventions.md, in one place.

* `RenderFolder`: an ``rssim render`` output folder --
  ``<stream>/<k:05d>.exr|png``, ``gt/<kind>/<k:05d>.exr``, ``meta.json`` (written last),
  ``.rssim-job.json`` and ``.rssim-progress/`` (resume bookkeeping).
* `DatasetLayout`: an ``rssim generate`` dataset in the BS-RSCD layout --
  ``<split>/rolling|global/<seq>/<k:05d>.png`` and ``<split>/rssim/<seq>/`` (a render
  folder), ``manifest.json``, ``motion_histogram.png``, ``.rssim-dataset.json``.

Frame files are named by the absolute frame index, zero-padded to 5 digits; sequences by
their global index, zero-padded to 4 digits.  jcd reads the same layout from the on-disk
contract (it imports nothing from rssim).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

SPLITS = ("train", "valid", "test")


def frame_name(k: int, suffix: str) -> str:
    """``00007.png`` for frame 7."""
    return f"{k:05d}.{suffix}"


#: an atomic write's temp name beside ``<stem><suffix>``: ``.<stem>.<random>.tmp<suffix>``
#: (`rssim.io.atomic_path`; tempfile's random part is 8 of [a-z0-9_])
_ATOMIC_TEMP = re.compile(r"\.(?P<stem>.+)\.[a-z0-9_]+\.tmp(?P<suffix>\.[^.]+)?")


def atomic_temp_of(name: str) -> str | None:
    """The file name an atomic write's temp file ``name`` was to become
    (``.facade_1.p3ojlwvg.tmp.png`` -> ``facade_1.png``), or None for any other name."""
    m = _ATOMIC_TEMP.fullmatch(name)
    return None if m is None else m["stem"] + (m["suffix"] or "")


def written_by_rssim(name: str) -> bool:
    """Whether a file name inside a render folder's stream or ground-truth folders is one
    rssim writes: a frame (``00007.exr``, ``00007.png``) or an atomic write's temp file
    of one (``.00007.<random>.tmp.exr``)."""
    target = atomic_temp_of(name) or name
    stem, dot, suffix = target.partition(".")
    return stem.isdigit() and len(stem) >= 5 and suffix in ("exr", "png")


def sequence_name(j: int) -> str:
    """``0003`` for sequence 3."""
    return f"{j:04d}"


@dataclass(frozen=True)
class RenderFolder:
    """Paths of one ``rssim render`` output folder."""

    root: Path

    #: image folders the dataset layer adds to a sequence's render folder (row copy's
    #: noise-free assembly), and the preview files `rssim preview` may write there
    ROWCOPY = "rs_rowcopy"
    PREVIEW_SHEET, PREVIEW_ANIMATION = "preview.png", "preview.gif"
    PREVIEWS = (PREVIEW_SHEET, PREVIEW_ANIMATION)
    #: the scene a folder holds: what ``render --motion`` writes (the scene as it moved)
    #: and what ``generate`` writes for each sequence (with ``assets/``)
    SCENE = "scene.xml"

    def owned(self, streams) -> list[Path]:
        """Everything a render job writes here (``streams``: every stream name); the
        scene and its assets are inputs and are not listed."""
        return [
            self.job,
            self.meta,
            self.progress_dir,
            self.root / "gt",
            *(self.root / s for s in (*streams, self.ROWCOPY)),
            *(self.root / p for p in self.PREVIEWS),
        ]

    @property
    def meta(self) -> Path:
        return self.root / "meta.json"

    @property
    def scene(self) -> Path:
        return self.root / self.SCENE

    @property
    def preview_sheet(self) -> Path:
        return self.root / self.PREVIEW_SHEET

    @property
    def preview_animation(self) -> Path:
        return self.root / self.PREVIEW_ANIMATION

    @property
    def job(self) -> Path:
        return self.root / ".rssim-job.json"

    @property
    def progress_dir(self) -> Path:
        return self.root / ".rssim-progress"

    def image(self, stream: str, k: int, suffix: str = "exr") -> Path:
        return self.root / stream / frame_name(k, suffix)

    def gt(self, kind: str, k: int) -> Path:
        return self.root / "gt" / kind / frame_name(k, "exr")

    def progress(self, name: str, k: int) -> Path:
        """Marks that ``name`` (a stream, or "gt") of frame k is finished."""
        return self.progress_dir / f"{name}_{k:05d}.json"


@dataclass(frozen=True)
class DatasetLayout:
    """Paths of one ``rssim generate`` dataset rooted at ``root``."""

    root: Path

    #: PNG folders of a sequence: RS blurry input, GS sharp target (BS-RSCD names)
    ROLLING, GLOBAL, RENDER = "rolling", "global", "rssim"

    @property
    def manifest(self) -> Path:
        return self.root / "manifest.json"

    @property
    def identity(self) -> Path:
        return self.root / ".rssim-dataset.json"

    @property
    def motion_histogram(self) -> Path:
        return self.root / "motion_histogram.png"

    def top_level(self) -> tuple[Path, ...]:
        """Everything a dataset owns at its root (what ``--overwrite`` clears)."""
        return (
            *(self.root / s for s in SPLITS),
            self.manifest,
            self.motion_histogram,
            self.identity,
        )

    def sequence(self, split: str, kind: str, name: str) -> Path:
        """``<split>/<kind>/<seq>``; kind is rolling, global or rssim."""
        return self.root / split / kind / name

    def render_folder(self, split: str, name: str) -> RenderFolder:
        return RenderFolder(self.sequence(split, self.RENDER, name))

    def frame(self, split: str, kind: str, name: str, k: int) -> Path:
        """A developed PNG: kind rolling or global."""
        return self.sequence(split, kind, name) / frame_name(k, "png")

    def sequences_on_disk(self) -> list[Path]:
        """Every ``<split>/<kind>/<seq>`` folder, sorted (complete or not)."""
        kinds = (self.ROLLING, self.GLOBAL, self.RENDER)
        return sorted(
            p
            for split in SPLITS
            for kind in kinds
            for p in (self.root / split / kind).glob("*")
            if p.is_dir()
        )

    def complete_sequences(self) -> list[tuple[str, str]]:
        """(split, sequence name) of every sequence whose meta.json exists, sorted."""
        return sorted(
            (p.parent.parent.parent.name, p.parent.name)
            for p in self.root.glob(f"*/{self.RENDER}/*/meta.json")
            if p.parent.parent.parent.name in SPLITS
        )

    @classmethod
    def of_render_folder(cls, folder: Path) -> tuple[DatasetLayout, str, str] | None:
        """(layout, split, name) when ``folder`` is a dataset sequence's render folder."""
        folder = Path(folder)
        split = folder.parent.parent.name
        if folder.parent.name != cls.RENDER or split not in SPLITS:
            return None
        layout = cls(folder.parent.parent.parent)
        if not layout.sequence(split, cls.ROLLING, folder.name).is_dir():
            return None
        return layout, split, folder.name
