"""Typed training configuration, read from TOML, YAML or JSON by `strictconf` (unknown keys
and values of the wrong type are one-line errors).

    [model]  width, no_middle_stream, no_dcn, single_warp (`jcd.model.JCDConfig`: the
             published JCD and its ablations)
    [corrector]  base, max_displacement, time_in_frame_periods, displacement_weight
             (`jcd.correctors.CorrectorConfig`: rssim's correctors around it)
    [loss]   charbonnier_weight, perceptual_weight, variation_weight
    [data]   root, layout, split, crop, batch_size, workers, mirror, cache
    [train]  epochs, lr, lr_min, warmup_steps (the learning rate rises linearly from
             lr / warmup_steps to lr over them, then follows the cosine), grad_clip, seed,
             checkpoint_every, log_every, device, init (a checkpoint or weights file whose
             model weights start the run: pretrain, then fine-tune; the optimiser starts
             fresh)

Defaults are the published profile (Adam 3e-4, cosine to 1e-8 over 400 epochs, batch 8,
256x256 crops, gradient-norm clip 20, seed 39).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path

from strictconf import ConfigError, build, read_mapping

from .conventions import LAYOUTS
from .correctors import CorrectorConfig, moved_key
from .losses import LossConfig
from .model import JCDConfig

#: the largest learning rate taken: Adam's first step (lr / 0.1) must fit a float32
#: (1e300 raised an overflow inside it); 1e30 trains, to a diverging run that the
#: non-finite loss check stops
MAX_LR = 1e30
#: data loader processes: 4 per CPU core at most (a million spawned until the OOM killer came)
MAX_WORKERS = 4 * (os.cpu_count() or 1)


def resolve_device(name: str, what: str = "--device"):
    """``auto``, ``cpu``, ``cuda`` or ``cuda:N`` -> torch.device; one-line errors for
    unknown names and for CUDA on a machine without a usable GPU."""
    import torch

    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except (RuntimeError, TypeError):
        raise ConfigError(f"{what} {name!r}: not a device (auto, cpu, cuda or cuda:N)")
    if device.type not in ("cpu", "cuda"):
        raise ConfigError(f"{what} {name!r}: jcd runs on cpu or cuda")
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"{what} {name!r}: no CUDA device is usable on this machine")
    if (
        device.type == "cuda"
        and device.index is not None
        and device.index >= torch.cuda.device_count()
    ):
        raise ConfigError(
            f"{what} {name!r}: this machine has {torch.cuda.device_count()} CUDA device(s)"
        )
    return device


@dataclass(frozen=True)
class SourceConfig:
    """One dataset of a weighted mixture (``[[data.sources]]``)."""

    root: str = ""
    layout: str = "auto"
    weight: float = 1.0


@dataclass(frozen=True)
class DataConfig:
    """``root``/``layout``, or a mixture: ``sources`` drawn with probability ~ weight
    (e.g. rssim pretraining data mixed with real BS-RSCD)."""

    root: str = ""
    layout: str = "auto"
    sources: tuple[SourceConfig, ...] = ()
    split: str = "train"
    crop: tuple[int, int] = (256, 256)
    batch_size: int = 8
    workers: int = 0
    #: mirror windows left-right and up-down at random (`jcd.data.RSCDWindows`)
    mirror: bool = False
    #: keep decoded windows in memory (each worker its own copy)
    cache: bool = False

    def source_list(self) -> tuple[SourceConfig, ...]:
        return self.sources or (SourceConfig(self.root, self.layout, 1.0),)


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 400
    lr: float = 3e-4
    lr_min: float = 1e-8
    #: 0 as published; a model that starts at a good answer (the classical velocity) is
    #: thrown off it by Adam's first full-size steps, each about lr per weight
    warmup_steps: int = 0
    grad_clip: float = 20.0
    seed: int = 39
    checkpoint_every: int = 1000
    log_every: int = 50
    device: str = "auto"
    init: str = ""


@dataclass(frozen=True)
class Config:
    model: JCDConfig = field(default_factory=JCDConfig)
    corrector: CorrectorConfig = field(default_factory=CorrectorConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    data: DataConfig = field(default_factory=DataConfig)
    train: TrainConfig = field(default_factory=TrainConfig)

    def validate(self, where: str) -> None:
        checks = [
            (not self.model.problem(), f"model: {self.model.problem()}"),
            (not self.corrector.problem(), f"corrector: {self.corrector.problem()}"),
            (
                all(src.layout in LAYOUTS for src in self.data.source_list()),
                f"data layouts must be one of {', '.join(LAYOUTS)}",
            ),
            (
                all(src.weight > 0 for src in self.data.source_list()),
                "data.sources weights must be positive",
            ),
            (
                all(src.root for src in self.data.source_list()),
                "data.root (or every data.sources root) is required",
            ),
            (self.data.batch_size >= 1, "data.batch_size must be >= 1"),
            (
                0 <= self.data.workers <= MAX_WORKERS,
                f"data.workers must be in [0, {MAX_WORKERS}] (4 per CPU core here)",
            ),
            (
                len(self.data.crop) == 2 and all(c > 0 and c % 4 == 0 for c in self.data.crop),
                "data.crop must be two positive multiples of 4",
            ),
            (self.train.epochs >= 1, "train.epochs must be >= 1"),
            (
                0 < self.train.lr <= MAX_LR and 0 <= self.train.lr_min <= self.train.lr,
                f"need 0 <= train.lr_min <= train.lr, 0 < lr <= {MAX_LR:g}",
            ),
            (self.train.warmup_steps >= 0, "train.warmup_steps must be >= 0"),
            (self.train.grad_clip > 0, "train.grad_clip must be positive"),
            (0 <= self.train.seed < 2**63, "train.seed must be in [0, 2^63)"),
            (
                self.train.checkpoint_every >= 1 and self.train.log_every >= 1,
                "train.*_every must be >= 1",
            ),
            (
                self.train.device in ("auto", "cpu", "cuda"),
                "train.device must be auto, cpu or cuda",
            ),
            (all(w >= 0 for w in dataclasses.astuple(self.loss)), "loss weights must be >= 0"),
        ]
        for ok, message in checks:
            if not ok:
                raise ConfigError(f"{where}: {message}")


def load_config(path: str | Path) -> Config:
    tables = read_mapping(path)
    if moved_key(tables):
        raise ConfigError(f"{path}: {moved_key(tables)}")
    cfg = build(Config, tables, str(path))
    cfg.validate(str(path))
    return cfg


def to_toml(cfg: Config) -> str:
    """``cfg`` as a TOML config that `load_config` reads back equal."""
    import json

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return json.dumps(v) if isinstance(v, str) else repr(v)

    lines = []
    for section in dataclasses.fields(cfg):
        table = getattr(cfg, section.name)
        lines.append(f"[{section.name}]")
        nested = []
        for f in dataclasses.fields(table):
            v = getattr(table, f.name)
            if f.name == "sources":
                nested = v
            else:
                lines.append(f"{f.name} = {value(v)}")
        for src in nested:
            lines += ["", f"[[{section.name}.sources]]"] + [
                f"{f.name} = {value(getattr(src, f.name))}" for f in dataclasses.fields(src)
            ]
        lines.append("")
    return "\n".join(lines)
