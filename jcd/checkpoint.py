"""Checkpoints: atomic writes and architecture checks.

A checkpoint is a ``torch.save`` dict: {"format": "jcd-1", "model_config" (the JCDConfig
fields), "model" (the state dict of `jcd.model.JCD`, rssim's own parameter names),
"optimizer", "scheduler", "step", "epoch", "batch_in_epoch", "config" (the training
config's text)}.  No RNG state is stored: data order and crops are functions of
(seed, epoch, item) and the model has no stochastic layers (jcd.train).
"""
from __future__ import annotations

import dataclasses
import os
import tempfile
from pathlib import Path

import torch

from .model import JCD, JCDConfig

FORMAT = "jcd-1"


class CheckpointError(ValueError):
    pass


def save(path: Path, state: dict) -> None:
    """Write ``state`` to ``path`` via a temp file and rename (a kill leaves the old one)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:
        torch.save({"format": FORMAT, **state}, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def load(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(e).__name__})")
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a jcd checkpoint")
    return state


def model_from(state: dict, path: str | Path = "checkpoint") -> JCD:
    """Rebuild the model a checkpoint was trained with and load its weights."""
    try:
        cfg = JCDConfig(**state["model_config"])
    except TypeError as e:
        raise CheckpointError(f"{path}: unknown model configuration ({e})")
    model = JCD(cfg)
    try:
        model.load_state_dict(state["model"])
    except (RuntimeError, KeyError) as e:
        first = str(e).splitlines()[1].strip() if "\n" in str(e) else str(e)
        raise CheckpointError(f"{path}: weights do not fit the JCD architecture ({first[:160]})")
    return model


def model_config_dict(model: JCD) -> dict:
    return dataclasses.asdict(model.config)
