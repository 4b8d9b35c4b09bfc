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
#: a block scale's raw means count as converged when 90 % of them have a relative standard
#: error at most this (0.5 %: below the camera's noise); there the denoised means are set
#: to the raw ones in full
CONVERGED = 0.005


def match_local_mean(
    denoised: np.ndarray,
    raw: np.ndarray,
    variance: np.ndarray,
    scales=MEAN_SCALES,
    conserve: bool = True,
) -> np.ndarray:
    """``denoised`` (H, W, 3) rescaled so that its luminance, averaged over the whole
    frame and then over blocks of each size in ``scales``, equals the raw estimate's
    (H, W, 3) wherever the difference is larger than the raw block mean's own error, and
    exactly at every scale where the raw means have converged.

    Per block: d = raw mean / denoised mean - 1 and r, the raw mean's relative standard
    error (``variance``: (H, W), each pixel mean's luminance variance, independent between
    pixels, so a block of n pixels has sum(variance) / n^2, taken at least as its
    neighbourhood's: a block of all-black samples reads exact).  Coarse to fine, the gain
    1 + w d is applied with w = d^2 / (d^2 + r^2): a difference many standard errors wide
    (the denoiser's bias) is removed, one within the noise is left.  That soft weight
    cannot tell a systematic darkening smaller than the noise from the noise, and leaves
    it in every frame (heavy-tailed light read up to 12 % dark), so then (``conserve``)
    the means are set to the raw ones in full, fine to coarse: at every block scale whose
    raw means have converged (90 % of the blocks' r at most `CONVERGED`: a scale's
    decision, not a block's, whose own variance rises with its outliers), and at the
    frame, always -- the default's frame mean is the raw estimate's, so its expectation
    is the estimator's.  Gains are upsampled bilinearly: the correction has no block edges.
    """
    import cv2

    lum = np.array(LUMA, dtype=np.float32)
    y_raw = np.asarray(raw, dtype=np.float32) @ lum
    var = np.asarray(variance, dtype=np.float32)
    floor = DARK_FLOOR * max(float(np.percentile(y_raw, 99)), 1e-12)
    out = np.asarray(denoised, dtype=np.float32).copy()
    h, w = y_raw.shape

    def blocks(s: int):
        """Raw and denoised block means, the gain between them and the raw means'
        relative variance, over blocks of about s px."""
        size = (max(1, round(w / s)), max(1, round(h / s)))  # (cols, rows) of blocks
        n = (h * w) / (size[0] * size[1])  # pixels per block
        m_raw, m_var, m_out = (
            cv2.resize(a, size, interpolation=cv2.INTER_AREA) for a in (y_raw, var, out @ lum)
        )
        # a block's own variance misses the outliers it happened not to draw (a block of
        # all-black samples reads exact): at least its neighbourhood's, 4x the block wide
        around = (max(1, size[0] // 4), max(1, size[1] // 4))
        pooled = cv2.resize(
            cv2.resize(m_var, around, interpolation=cv2.INTER_AREA),
            size,
            interpolation=cv2.INTER_LINEAR,
        )
        r2 = (np.maximum(m_var, pooled) / n) / np.maximum(m_raw, floor) ** 2
        gain = np.clip((m_raw + 1e-3 * floor) / (m_out + 1e-3 * floor), 1 / MAX_GAIN, MAX_GAIN)
        return gain, r2

    for s in (max(h, w), *scales):
        gain, r2 = blocks(s)
        d2 = (gain - 1.0) ** 2
        g = 1.0 + (gain - 1.0) * d2 / np.maximum(d2 + r2, 1e-30)
        out *= cv2.resize(g, (w, h), interpolation=cv2.INTER_LINEAR)[..., None]
    if conserve:  # fine to coarse, in full: the converged scales, then the frame
        for s in sorted(scales):
            gain, r2 = blocks(s)
            if float(np.percentile(np.sqrt(r2), 90)) <= CONVERGED:
                out *= cv2.resize(gain, (w, h), interpolation=cv2.INTER_LINEAR)[..., None]
        out *= blocks(max(h, w))[0].mean()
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
    conserve: bool = True,
) -> np.ndarray:
    """(H, W, 3) float32 linear radiance, guides (H, W, 3) and the estimate's variance
    (H, W) -> denoised (H, W, 3) float32.  Where the variance is given, the denoised
    image's local means are matched to the raw estimate's (`match_local_mean`; off with
    ``match_mean=False``, its full-weight pass off with ``conserve=False``: both for
    benchmarks), then it is blended with the raw one by `confidence` (exact pixels keep
    their value)."""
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
            out = match_local_mean(out, color, variance, conserve=conserve)
        w = confidence(color, variance, albedo)[..., None]
        if match_mean and conserve:  # the blend keeps the raw frame mean too
            lum = np.array(LUMA, dtype=np.float64)
            wanted, given = float(((w * color) @ lum).sum()), float(((w * out) @ lum).sum())
            if given > 0:
                out = out * np.float32(wanted / given)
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
        f"(d: the relative difference, r: the raw block mean's relative standard error), "
        f"then in full at every block scale whose raw means converged (90 % within "
        f"{CONVERGED:g}) and over the frame, also after the blend",
        "blend": f"per pixel by the estimate's relative standard error r: "
        f"r^2 / (r^2 + {TOLERANCE}^2) of the denoised value",
    }
