"""jcd: JCD (joint rolling-shutter correction and deblurring) in pure PyTorch.

Public names (``from jcd import JCD``), loaded on first use so that ``jcd --help`` does
not import torch:

* model: `JCD`, `JCDConfig`, `parameter_count`; operators `correlation`, `forward_warp`
* rssim's correctors around it: `CorrectorConfig`, `build_model`
* training: `load_config`, `Config`; losses `JCDLoss`, `LossConfig`
* data: `scan`, `RSCDWindows`, `time_map`
* metrics: `psnr`, `ssim`, `LPIPS`, `to_uint8`

The entry points live in their modules, named as the commands: `jcd.train.train`,
`jcd.evaluate.evaluate`, `jcd.infer.infer`; checkpoints in `jcd.checkpoint`.
"""

from __future__ import annotations

import importlib
import importlib.metadata

#: jcd ships in the rssim distribution: its version is rssim's (jcd imports nothing of rssim)
try:
    __version__ = importlib.metadata.version("rssim")
except importlib.metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "unknown"

_EXPORTS = {
    "JCD": "model",
    "JCDConfig": "model",
    "parameter_count": "model",
    "CorrectorConfig": "correctors",
    "build_model": "correctors",
    "correlation": "ops",
    "forward_warp": "ops",
    "load_config": "config",
    "Config": "config",
    "JCDLoss": "losses",
    "LossConfig": "losses",
    "scan": "data",
    "RSCDWindows": "data",
    "time_map": "data",
    "psnr": "metrics",
    "ssim": "metrics",
    "LPIPS": "metrics",
    "to_uint8": "metrics",
}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'jcd' has no attribute {name!r}")
