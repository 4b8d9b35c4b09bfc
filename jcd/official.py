"""The authors' JCD checkpoints (``model_best.pth.tar`` of the official RSCD code) as jcd
weights: ``jcd convert-official CKPT --out FILE``.

The official checkpoint is a dict whose ``state_dict`` holds ``model/JCD.py``'s parameters
under ``nn.DataParallel`` ("module." in front).  The published network and `jcd.model.JCD()`
have the same parameters, one for one, under other names; `RENAMES` maps each official
name onto jcd's.  The file is read with ``torch.load(weights_only=True)``: tensors and plain
data only, so a checkpoint that would run code on loading is refused, never unpickled.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import torch

from . import checkpoint
from .checkpoint import CheckpointError
from .model import JCD, JCDConfig

_LEVEL = {"2": "4", "1": "2", "0": "1"}  # official level (2 = 1/4 scale) -> jcd's scale suffix
_ENC = {"0": "s1", "1": "s2", "2": "s4"}
_RES = r"net\.(\d+)\.conv_block\.([01])\.net\.0\."  # official Cascade_resnet_blocks


def _res(m: re.Match, k: int) -> str:
    return f"{m.group(k)}.body.{2 * int(m.group(k + 1))}."


#: (official name pattern, jcd name), applied to the name after "module."; the first match wins
RENAMES: list[tuple[re.Pattern, Callable[[re.Match], str]]] = [
    (re.compile(p), r)
    for p, r in [
        (r"^encoder\.conv([012])\.net\.0\.", lambda m: f"encoder.{_ENC[m.group(1)]}.0."),
        (
            r"^encoder\.resblocks([012])\." + _RES,
            lambda m: f"encoder.{_ENC[m.group(1)]}.2.{_res(m, 2)}",
        ),
        (
            r"^middle_net\.RDBs\.(\d+)\.dense_layers\.(\d+)\.conv\.",
            lambda m: f"deblur.blocks.{m[1]}.layers.{m[2]}.0.",
        ),
        (r"^middle_net\.RDBs\.(\d+)\.conv1x1\.", lambda m: f"deblur.blocks.{m[1]}.fuse."),
        (r"^middle_net\.conv1x1\.", lambda m: "deblur.fuse.0."),
        (r"^middle_net\.conv3x3\.", lambda m: "deblur.fuse.2."),
        (r"^flow_decoder\.conv2_(\d)\.net\.0\.", lambda m: f"flow.dense4.layers.{m[1]}.0."),
        (r"^flow_decoder\.conv1_(\d)\.net\.0\.", lambda m: f"flow.dense2.layers.{m[1]}.0."),
        (r"^flow_decoder\.predict_flow2\.", lambda m: "flow.flow4."),
        (r"^flow_decoder\.predict_flow1\.", lambda m: "flow.flow2."),
        (r"^flow_decoder\.deconv2\.", lambda m: "flow.upflow4."),
        (r"^flow_decoder\.upfeat2\.", lambda m: "flow.upfeat4."),
        (
            r"^img_decoder\.fusion([012])\.attention\.F_f\.([02])\.",
            lambda m: f"fuse{_LEVEL[m[1]]}.se.{m[2]}.",
        ),
        (
            r"^img_decoder\.fusion([012])\.attention\.condense\.",
            lambda m: f"fuse{_LEVEL[m[1]]}.condense.",
        ),
        (
            r"^img_decoder\.fusion([012])\.deform\.deform_offset\.",
            lambda m: f"fuse{_LEVEL[m[1]]}.align.offset_mask.",
        ),
        (r"^img_decoder\.fusion([012])\.deform\.deform\.", lambda m: f"fuse{_LEVEL[m[1]]}.align."),
        (r"^img_decoder\.resblocks([012])\." + _RES, lambda m: f"dec{_LEVEL[m[1]]}.{_res(m, 2)}"),
        (r"^img_decoder\.upconv2\.net\.0\.net\.0\.", lambda m: "up42.1."),
        (r"^img_decoder\.upconv1\.net\.0\.net\.0\.", lambda m: "up21.1."),
        (r"^img_decoder\.pred_img([012])\.conv0\.", lambda m: f"out{_LEVEL[m[1]]}."),
    ]
]


def jcd_name(official: str) -> str | None:
    """jcd's parameter name for an official one (with or without "module."), or None."""
    name = official.removeprefix("module.")
    for pattern, rename in RENAMES:
        m = pattern.match(name)
        if m:
            return rename(m) + name[m.end() :]
    return None


def convert_state(official: dict, where: str = "checkpoint") -> dict:
    """Official state dict -> jcd state dict (same tensors); one-line errors for names
    that are not the published model's."""
    out = {}
    for name, tensor in official.items():
        ours = jcd_name(name)
        if ours is None:
            raise CheckpointError(f"{where}: {name!r} is not a parameter of the published JCD")
        out[ours] = tensor
    return out


def read_official(path: str | Path) -> dict:
    """The official checkpoint's state dict, read without running any code."""
    state = checkpoint.read_safely(path)
    weights = state.get("state_dict", state) if isinstance(state, dict) else None
    if not isinstance(weights, dict) or not all(torch.is_tensor(v) for v in weights.values()):
        raise CheckpointError(f"{path}: no state_dict of tensors (not an official JCD checkpoint)")
    if isinstance(state, dict) and state.get("model", "JCD") != "JCD":
        raise CheckpointError(f"{path}: a checkpoint of {state['model']!r}, not of JCD")
    return weights


def convert_official(path: str | Path, out: str | Path, overwrite: bool = False) -> Path:
    """Write the official checkpoint ``path`` as a float32 jcd weights file ``out``
    (`jcd.checkpoint.load` / ``jcd test`` / ``[train] init`` read it)."""
    out = Path(out)
    if out.exists() and not overwrite:
        raise CheckpointError(f"{out}: exists; use --overwrite to replace it")
    model = JCD(JCDConfig())
    checkpoint.load_weights(
        model, convert_state(read_official(path), str(path)), path, "the published JCD"
    )
    checkpoint.save_weights(out, model, dtype=torch.float32)
    return out
