"""What a dataset is: its settings, its sequences, their seeds and splits.

Per sequence j (docs/conventions.md):

* scene seed ``SeedSequence([dataset seed, j])`` alone, so growing N keeps the first
  sequences and the result does not depend on ``--workers``, ``--shard`` or Ray;
* split by the golden-ratio rule: ``u_j = frac((j + 0.5) * phi)`` falls into the split
  whose cumulative weight interval holds it.  It depends on j alone (stable as N grows)
  and keeps every prefix of sequences within about one sequence of the weights;
* ``--shard k/n`` takes the sequences with ``j % n == k``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..description.gt_kinds import GT_KINDS
from ..errors import RssimError
from ..layout import SPLITS, DatasetLayout, RenderFolder, sequence_name
from ..memory import DEVELOP_BYTES_PER_PIXEL, SUBFRAME_BYTES_PER_PIXEL, check_fits, render_bytes
from .config import GenerateConfig
from .rowcopy import DEFAULT_FPS, DEFAULT_GAIN_JITTER

PHI = (1 + 5**0.5) / 2
#: rendered for both recipes: rowcopy datasets keep the physical RS as the third arm of a
#: recipe ablation on identical scenes
STREAMS = ("rs_blur", "gs_sharp")


@dataclass(frozen=True)
class GenerateSettings:
    """Everything `generate` needs; the CLI builds one, notebooks may too."""

    sequences: int
    config: GenerateConfig = dataclasses.field(default_factory=GenerateConfig)
    seed: int = 0
    splits: tuple[tuple[str, float], ...] = (("train", 50.0), ("valid", 15.0), ("test", 15.0))
    gt: tuple[str, ...] = GT_KINDS
    workers: int = 1
    threads: int | None = None
    ray: str | None = None
    shard: tuple[int, int] = (0, 1)
    overwrite: bool = False
    preview: bool = False
    variant: str | None = None
    #: "rssim" (the physical estimator) or "rowcopy" (the Fastec/GOPRO baseline, rssim.dataset.rowcopy)
    recipe: str = "rssim"
    rowcopy_fps: float = DEFAULT_FPS
    #: sub-frames averaged per line: 0 = GOPRO-style round(t_e * fps), 1 = Fastec-RS (no blur)
    rowcopy_average: int = 0
    #: std of the per-sub-frame exposure/gain factor
    rowcopy_jitter: float = DEFAULT_GAIN_JITTER
    #: memory limit in GiB for all local workers together (None: 80 % of the available memory)
    max_memory_gib: float | None = None

    def validate(self) -> GenerateSettings:
        if self.sequences < 1:
            raise RssimError(f"--sequences must be >= 1, got {self.sequences}")
        if not 0 <= self.seed < 2**32:
            raise RssimError(f"--seed must be in [0, 2^32), got {self.seed}")
        names = [n for n, _ in self.splits]
        if not names or len(set(names)) != len(names) or any(n not in SPLITS for n in names):
            raise RssimError(
                f"--splits: names must be distinct, from {', '.join(SPLITS)}; got {names}"
            )
        if any(not (w > 0 and math.isfinite(w)) for _, w in self.splits):
            raise RssimError(f"--splits: weights must be positive, got {dict(self.splits)}")
        k, n = self.shard
        if not (n >= 1 and 0 <= k < n):
            raise RssimError(f"--shard must be k/n with 0 <= k < n, got {k}/{n}")
        if self.workers < 1 or (self.threads is not None and self.threads < 1):
            raise RssimError("--workers and --threads must be >= 1")
        for g in self.gt:
            if g not in GT_KINDS:
                raise RssimError(f"unknown ground-truth kind {g!r}")
        if self.recipe not in ("rssim", "rowcopy"):
            raise RssimError(f"unknown recipe {self.recipe!r}")
        self.config.validate()
        if self.recipe == "rowcopy":
            if not (
                self.rowcopy_fps >= self.config.render.frame_rate
                and math.isfinite(self.rowcopy_fps)
            ):
                raise RssimError(
                    f"--rowcopy-fps must be a finite rate >= the frame rate, got {self.rowcopy_fps}"
                )
            if self.rowcopy_average < 0 or not 0 <= self.rowcopy_jitter < 0.5:
                raise RssimError(
                    f"--rowcopy-average must be >= 0 and --rowcopy-jitter in [0, 0.5), got "
                    f"{self.rowcopy_average} and {self.rowcopy_jitter}"
                )
        if self.max_memory_gib is not None and not self.max_memory_gib > 0:
            raise RssimError(f"--max-memory must be positive (GiB), got {self.max_memory_gib}")
        check_fits(
            self.workers_in_parallel() * self.memory_per_sequence(),
            f"generating {self.config.render.width}x{self.config.render.height} sequences on "
            f"{self.workers_in_parallel()} worker(s)",
            self.max_memory_gib,
        )
        return self

    def workers_in_parallel(self) -> int:
        """Sequences rendered at once on this machine (Ray spreads over its own nodes)."""
        return 1 if self.ray and self.ray != "local" else self.workers

    def memory_per_sequence(self) -> int:
        """Estimated peak bytes of one sequence job (rssim.memory)."""
        r = self.config.render
        pixels = r.width * r.height
        need = render_bytes(pixels) + DEVELOP_BYTES_PER_PIXEL * pixels
        if self.recipe == "rowcopy":
            span = r.readout_time + r.exposure_time + 2 / self.rowcopy_fps
            subframes = math.ceil(span * self.rowcopy_fps) + max(1, self.rowcopy_average)
            need += subframes * SUBFRAME_BYTES_PER_PIXEL * pixels
        return need

    def identity(self) -> dict:
        """What makes two runs the same dataset (N, workers, shard and Ray do not)."""
        ident = {
            "format": "rssim-dataset/1",
            "config": self.config.to_dict(),
            "seed": self.seed,
            "splits": [list(s) for s in self.splits],
            "gt": list(self.gt),
            "recipe": self.recipe,
        }
        if self.recipe == "rowcopy":
            ident.update(
                rowcopy_fps=self.rowcopy_fps,
                rowcopy_average=self.rowcopy_average,
                rowcopy_jitter=self.rowcopy_jitter,
            )
        return ident


# --------------------------------------------------------------------------- planning
def sequence_seed(seed: int, j: int) -> int:
    return int(np.random.SeedSequence([seed, j]).generate_state(1)[0])


def split_of(j: int, splits) -> str:
    """Golden-ratio rule (module docstring)."""
    u = ((j + 0.5) * PHI) % 1.0
    total = sum(w for _, w in splits)
    acc = 0.0
    for name, w in splits:
        acc += w / total
        if u < acc:
            return name
    return splits[-1][0]


@dataclass(frozen=True)
class SequenceTask:
    index: int
    split: str
    seed: int
    out: str  # dataset root

    @property
    def name(self) -> str:
        return sequence_name(self.index)

    def render_folder(self) -> RenderFolder:
        """``<split>/rssim/<seq>``: the sequence's render folder (the unit a job owns)."""
        return DatasetLayout(Path(self.out)).render_folder(self.split, self.name)


def plan(out: Path, settings: GenerateSettings) -> list[SequenceTask]:
    k, n = settings.shard
    return [
        SequenceTask(j, split_of(j, settings.splits), sequence_seed(settings.seed, j), str(out))
        for j in range(settings.sequences)
        if j % n == k
    ]


def is_complete(task: SequenceTask) -> bool:
    return task.render_folder().meta.is_file()
