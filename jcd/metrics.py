"""The published evaluation metrics, on uint8 images.

Conventions (tested in tests/jcd/test_metrics.py):
* `to_uint8`: clamp to [0, 1], x 255, round to nearest, uint8 -- (H, W, 3) RGB.
* PSNR over all three RGB channels, no border crop, peak 255; identical images give inf.
* SSIM: scikit-image ``structural_similarity`` with Gaussian weights (sigma 1.5), no
  sample covariance, data range 255, over the colour channels.
* LPIPS: the ``lpips`` package, AlexNet, inputs in [-1, 1]; unavailable (None) when its
  ImageNet backbone is not in torchvision's cache -- never a random backbone.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings

import numpy as np
import torch
from skimage.metrics import structural_similarity


def to_uint8(img: torch.Tensor) -> np.ndarray:
    """(3, H, W) float tensor -> (H, W, 3) uint8."""
    return (img.detach().clamp(0, 1) * 255.0).round().to(torch.uint8).permute(1, 2, 0).cpu().numpy()


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return math.inf if mse == 0 else 10 * math.log10(255.0**2 / mse)


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    return float(
        structural_similarity(
            a,
            b,
            gaussian_weights=True,
            sigma=1.5,
            use_sample_covariance=False,
            data_range=255,
            channel_axis=-1,
        )
    )


class LPIPS:
    """LPIPS-Alex if its weights are local; ``available`` and ``reason`` say which."""

    def __init__(self, device: str = "cpu"):
        self.model, self.reason = None, ""
        quiet = io.StringIO()  # torch.hub's "Downloading: ..." (stdout) and torchvision's warnings
        try:
            import lpips

            with (
                warnings.catch_warnings(),
                contextlib.redirect_stdout(quiet),
                contextlib.redirect_stderr(quiet),
            ):
                warnings.simplefilter("ignore", UserWarning)
                self.model = lpips.LPIPS(net="alex", verbose=False).to(device).eval()
        except Exception as e:  # the AlexNet backbone is a download: one quiet try a run;
            # results.md says it in one line
            self.reason = (
                f"LPIPS unavailable: AlexNet weights not in the torch cache ({type(e).__name__})"
            )
        self.device = device

    @property
    def available(self) -> bool:
        return self.model is not None

    def __call__(self, a: np.ndarray, b: np.ndarray) -> float | None:
        if self.model is None:
            return None
        ta, tb = (
            torch.from_numpy(x).permute(2, 0, 1)[None].float().div(127.5).sub(1).to(self.device)
            for x in (a, b)
        )
        with torch.no_grad():
            return float(self.model(ta, tb))
