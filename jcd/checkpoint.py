"""Checkpoints: atomic writes and architecture checks.

A checkpoint is a ``torch.save`` dict: {"format": "jcd-2", "model_config" (the JCDConfig
fields), "corrector" (the CorrectorConfig fields; absent: JCD as published), "model" (the
state dict of `jcd.model.JCD`, rssim's own parameter names; a corrector's is the same),
"optimizer", "scheduler", "step", "epoch", "batch_in_epoch", "config" (the training
config's text)}.  No RNG state is stored: data order and crops are functions of
(seed, epoch, item) and the model has no stochastic layers (jcd.train).  A weights file
(`save_weights`) holds only "model_config" and "model", in half precision (or float32, as
`jcd.official` writes converted official weights).  "jcd-1" files come from rssim < 0.3, whose
``JCD`` was another network (two flow estimators, other widths and decoder); they are
refused with a line that says so.  "jcd-2" files of rssim <= 0.5 hold the correctors in
"model_config" (``geometry``, ``identity_init``, ...): they load as the corrector they were
(`jcd.correctors.split_old_model_config`).
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import tempfile
import warnings
from pathlib import Path

import torch
import torch.nn as nn

from strictconf import ConfigError, build

from .correctors import CorrectorConfig, build_model, corrector_of, split_old_model_config
from .model import JCDConfig

FORMAT = "jcd-2"
#: formats of earlier jcd versions, with why they cannot be loaded
RETIRED = {
    "jcd-1": "written by rssim < 0.3, whose jcd.JCD was not the published network; retrain it"
}


#: the largest weight magnitude a loadable model may hold (trained JCD weights stay below
#: 10; 1e30 was accepted and restored black frames)
MAX_WEIGHT = 1e6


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
    except RuntimeError as e:  # torch's writer reports a full disk as a RuntimeError
        raise CheckpointError(
            f"{path}: cannot write: {str(e).splitlines()[0] if str(e) else 'torch.save failed'}"
        )
    except OSError as e:  # named by the file asked for, not the temp file beside it
        raise CheckpointError(f"{path}: cannot write: {e.strerror or type(e).__name__}")
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def read_safely(path: str | Path) -> object:
    """What a torch.save file holds, read with ``weights_only``: tensors, state dicts and
    plain types only, so a pickled object cannot run code here; one-line errors."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint")
    try:
        with warnings.catch_warnings():  # torch warns about pickle protocols before refusing
            warnings.simplefilter("ignore", UserWarning)
            return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        # the safe unpickler stopped at a class or function to call, or at the opcodes of a
        # plain pickle (not torch's zip format): a file made to be unpickled, refused
        with open(path, "rb") as f:
            plain_pickle = f.read(1) == b"\x80"
        unsafe = "GLOBAL" in str(e) or (plain_pickle and "Weights only load failed" in str(e))
        raise CheckpointError(
            f"{path}: refused: it holds Python objects other than tensors and plain data"
            if unsafe
            else f"{path}: not a readable checkpoint (UnpicklingError)"
        )
    except Exception as e:
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(e).__name__})")


def load(path: str | Path) -> dict:
    state = read_safely(path)
    if isinstance(state, dict) and state.get("format") in RETIRED:
        raise CheckpointError(f"{path}: {RETIRED[state['format']]}")
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a jcd checkpoint")
    missing = [k for k in ("model_config", "model") if not isinstance(state.get(k), dict)]
    if missing:
        raise CheckpointError(f"{path}: not a complete jcd checkpoint (no {missing[0]!r})")
    return state


def model_from(state: dict, path: str | Path = "checkpoint") -> nn.Module:
    """Rebuild the model a checkpoint was trained with and load its weights."""
    model_config, corrector = state["model_config"], state.get("corrector", {})
    old = "corrector" not in state  # rssim <= 0.5 kept the correctors in model_config
    if old:
        model_config, corrector = split_old_model_config(model_config)
    if not isinstance(corrector, dict):
        raise CheckpointError(f"{path}: not a complete jcd checkpoint ('corrector' is no table)")
    try:  # checked before anything is built: a file's width could ask for petabytes
        cfg = build(JCDConfig, model_config, f"{path} model_config")
        options = build(CorrectorConfig, corrector, f"{path} corrector")
    except ConfigError as e:
        raise CheckpointError(str(e))
    for table, problem in (("model_config", cfg.problem()), ("corrector", options.problem())):
        if problem:
            retrain = " (written by rssim <= 0.5 with switches no corrector has: retrain it)"
            raise CheckpointError(f"{path} {table}: {problem}{retrain if old else ''}")
    model = build_model(cfg, options)
    load_weights(model, state["model"], path)
    return model


def load_weights(
    model: nn.Module, weights: dict, path: str | Path, what: str = "the JCD architecture"
) -> None:
    """``model.load_state_dict`` with a one-line error when the shapes or names differ, or
    a weight is not a real float, not finite, or beyond `MAX_WEIGHT` (such a model
    restores black or garbage frames and exits 0)."""
    for name, w in weights.items():
        if not torch.is_tensor(w):
            raise CheckpointError(f"{path}: weight {name!r} is not a tensor")
        if not w.is_floating_point():
            raise CheckpointError(f"{path}: weight {name!r} is {w.dtype}, not a real float")
        if not bool(torch.isfinite(w).all()):
            raise CheckpointError(f"{path}: weight {name!r} holds NaN or infinite values")
        if w.numel() and float(w.abs().max()) > MAX_WEIGHT:
            raise CheckpointError(
                f"{path}: weight {name!r} reaches {float(w.abs().max()):.3g}, beyond "
                f"{MAX_WEIGHT:g}: not a trained JCD"
            )
    try:
        model.load_state_dict(weights)
    except (RuntimeError, KeyError) as e:
        lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
        first = lines[1] if len(lines) > 1 else (lines[0] if lines else type(e).__name__)
        raise CheckpointError(f"{path}: weights do not fit {what} ({first[:160]})")


def save_weights(path: Path, model: nn.Module, dtype: torch.dtype = torch.float16) -> None:
    """The model alone, in half precision by default (a shareable few-MB file that `load`,
    `model_from` and ``[train] init`` read like any checkpoint)."""
    save(
        path,
        {
            **architecture(model),
            "model": {
                k: v.detach().to(dtype) if v.is_floating_point() else v
                for k, v in model.state_dict().items()
            },
        },
    )


def architecture(model: nn.Module) -> dict:
    """What rebuilds ``model`` (`model_from`): its "model_config" and "corrector" tables."""
    config = model.config
    assert isinstance(config, JCDConfig)  # every model build_model makes has one
    return {
        "model_config": dataclasses.asdict(config),
        "corrector": dataclasses.asdict(corrector_of(model)),
    }
