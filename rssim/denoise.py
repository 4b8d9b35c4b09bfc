"""Removing the path tracer's Monte Carlo noise before the camera adds its own.

``--denoise oidn`` (the default) runs Intel Open Image Denoise (the ``pyoidn`` package:
OIDN 2.5 with its trained weights built in, CPU and CUDA devices, nothing downloaded) on
every rendered image, guided by the first hit's albedo and shading normal that the
renderer averages over the same samples -- hence over each line's own exposure window,
so rolling-shutter skew and motion blur are in the guides exactly as in the colour.
``--denoise none`` keeps the raw estimate.  The EXRs hold the result (linear radiance,
never sensor noise); meta.json records what was done.

The colour is passed as HDR linear radiance.  The guides are passed as noisy
(``clean_aux`` off: OIDN prefilters them), which measured best on textured streets
(benchmarks/denoise_quality.py).

A denoiser is a biased estimator: on heavy-tailed estimates (rare bright paths: direct
BSDF sampling, small lights, caustics) OIDN removes the bright outliers and with them
their share of the mean, so images came out darker than the radiance they estimate
(median -0.8 %, up to -40 % on Mitsuba's scenes).  `match_local_mean` therefore rescales
the denoised image so that its local mean equals the raw estimate's at every scale where
the two differ by more than the raw estimate's own error (benchmarks/denoise_bias.py
measures it).
"""

from __future__ import annotations

import numpy as np

from .colour import LUMA
from .errors import RssimError

METHODS = ("oidn", "none")
DEFAULT_METHOD = "oidn"


def check_available(method: str) -> None:
    """Raise a one-line error when ``method`` cannot run here (before any rendering)."""
    if method not in METHODS:
        raise RssimError(f"--denoise {method!r}: choose one of {', '.join(METHODS)}")
    if method == "oidn":
        try:
            _pyoidn()  # the check is the import
        except (ImportError, OSError) as e:
            raise RssimError(
                f"--denoise oidn needs Intel Open Image Denoise: pip install pyoidn "
                f"(or --denoise none); {type(e).__name__}: {e}"
            )


def _pyoidn():
    """pyoidn, imported without its optional torch support where torch is not loaded
    yet: rssim hands it numpy arrays, and importing torch cost every rssim process about
    2 s (a bad-config error took 3.7 s).  torch stays importable afterwards."""
    import sys

    if "pyoidn" in sys.modules or "torch" in sys.modules:
        import pyoidn

        return pyoidn
    sys.modules["torch"] = None  # pyoidn: `import torch` then fails
    try:
        import pyoidn
    finally:
        del sys.modules["torch"]
    return pyoidn


#: relative standard error below which a pixel's own estimate is kept (0.2 %: far below
#: the camera's noise, about 1 % of mid-grey)
TOLERANCE = 0.002
#: dark pixels' errors count relative to this share of the frame's bright level
DARK_FLOOR = 0.01
#: block sizes (px) at which the denoised mean is matched to the raw one, after the whole
#: frame, coarse to fine
MEAN_SCALES = (64, 32, 16, 8)
#: the most a block's mean is scaled by (a block the denoiser blackened stays bounded)
MAX_GAIN = 8.0


def match_local_mean(
    denoised: np.ndarray, raw: np.ndarray, variance: np.ndarray, scales=MEAN_SCALES
) -> np.ndarray:
    """``denoised`` (H, W, 3) rescaled so that its luminance, averaged over the whole
    frame and then over blocks of each size in ``scales``, equals the raw estimate's
    (H, W, 3) wherever the difference is larger than the raw block mean's own error.

    Per block: d = raw mean / denoised mean - 1 and r, the raw mean's relative standard
    error (``variance``: (H, W), each pixel mean's luminance variance, independent between
    pixels, so a block of n pixels has sum(variance) / n^2).  The gain 1 + w d is applied
    with w = d^2 / (d^2 + r^2): a difference many standard errors wide (the denoiser's
    bias) is removed, one within the noise (the raw estimate's own scatter) is left, and
    since w is even in d, the noise adds no bias of its own.  Gains are upsampled
    bilinearly, so the correction has no block edges.
    """
    import cv2

    lum = np.array(LUMA, dtype=np.float32)
    y_raw = np.asarray(raw, dtype=np.float32) @ lum
    var = np.asarray(variance, dtype=np.float32)
    floor = DARK_FLOOR * max(float(np.percentile(y_raw, 99)), 1e-12)
    out = np.asarray(denoised, dtype=np.float32).copy()
    h, w = y_raw.shape
    for s in (max(h, w), *scales):
        size = (max(1, round(w / s)), max(1, round(h / s)))  # (cols, rows) of blocks
        n = (h * w) / (size[0] * size[1])  # pixels per block
        m_raw, m_var, m_out = (
            cv2.resize(a, size, interpolation=cv2.INTER_AREA) for a in (y_raw, var, out @ lum)
        )
        m_var = m_var / n
        r2 = m_var / np.maximum(m_raw, floor) ** 2
        gain = np.clip((m_raw + 1e-3 * floor) / (m_out + 1e-3 * floor), 1 / MAX_GAIN, MAX_GAIN)
        d2 = (gain - 1.0) ** 2
        g = 1.0 + (gain - 1.0) * d2 / np.maximum(d2 + r2, 1e-30)
        out *= cv2.resize(g, (w, h), interpolation=cv2.INTER_LINEAR)[..., None]
    return out


def confidence(
    image: np.ndarray, variance: np.ndarray, albedo: np.ndarray | None = None
) -> np.ndarray:
    """(H, W) weight in [0, 1] of the denoised value: r^2 / (r^2 + TOLERANCE^2), r the
    pixel estimate's relative standard error.  An estimate that is already exact (a flat
    emitter, a constant sky) keeps its value bit for bit; a noisy one takes the
    denoiser's.  Without this, OIDN's small ripples (1 % on flat regions, 0.2 at film
    corners) moved the measured edges of the analytic scenes by 10 % of their skew.

    A pixel on a surface (albedo > 0) whose samples all came back black has a sample
    variance of 0 but is an unlucky estimate, not an exact one: it takes the denoiser's
    value (left alone, dim streets kept such pixels as black dots)."""
    y = np.asarray(image, dtype=np.float64) @ np.array(LUMA)
    floor = DARK_FLOOR * max(float(np.percentile(y, 99)), 1e-12)
    variance = np.asarray(variance, dtype=np.float64)
    r2 = variance / np.maximum(y, floor) ** 2
    w = r2 / (r2 + TOLERANCE**2)
    if albedo is not None:
        w[(variance == 0) & (y == 0) & (np.asarray(albedo).max(-1) > 0)] = 1.0
    return w.astype(np.float32)


def denoise(
    image: np.ndarray,
    albedo: np.ndarray | None,
    normal: np.ndarray | None,
    method: str = DEFAULT_METHOD,
    variance: np.ndarray | None = None,
    match_mean: bool = True,
) -> np.ndarray:
    """(H, W, 3) float32 linear radiance, guides (H, W, 3) and the estimate's variance
    (H, W) -> denoised (H, W, 3) float32.  Where the variance is given, the denoised
    image's local means are matched to the raw estimate's (`match_local_mean`; off with
    ``match_mean=False``, for benchmarks), then it is blended with the raw one by
    `confidence` (exact pixels keep their value)."""
    if method == "none":
        return image
    pyoidn = _pyoidn()
    color = np.ascontiguousarray(np.nan_to_num(image, nan=0.0, posinf=0.0), dtype=np.float32)
    aux = (
        ()
        if albedo is None or normal is None
        else (
            np.ascontiguousarray(np.clip(albedo, 0, 1), dtype=np.float32),
            np.ascontiguousarray(np.clip(normal, -1, 1), dtype=np.float32),
        )
    )
    try:
        out = np.maximum(pyoidn.denoise(color, *aux, hdr=True, quality="high"), 0.0)
    except RuntimeError as e:
        raise RssimError(f"Open Image Denoise failed: {str(e).splitlines()[0]}")
    if variance is not None:
        if match_mean:
            out = match_local_mean(out, color, variance)
        w = confidence(color, variance, albedo)[..., None]
        out = color + w * (out - color)
    return out.astype(np.float32)


def record(method: str) -> dict:
    """meta.json's ``denoise`` entry."""
    if method == "none":
        return {"method": "none"}
    pyoidn = _pyoidn()
    return {
        "method": "oidn",
        "library": f"Open Image Denoise {pyoidn.version.oidn_version} (pyoidn)",
        "inputs": "colour (HDR linear) + albedo + shading normal, averaged over each pixel's own samples",
        "quality": "high",
        "mean": f"denoised luminance matched to the raw estimate's over the frame, then "
        f"blocks of {', '.join(map(str, MEAN_SCALES))} px, with weight d^2 / (d^2 + r^2) "
        f"(d: the relative difference, r: the raw block mean's relative standard error)",
        "blend": f"per pixel by the estimate's relative standard error r: "
        f"r^2 / (r^2 + {TOLERANCE}^2) of the denoised value",
    }
