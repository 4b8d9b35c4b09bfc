"""Image metrics of rssim datasets.

`noise_sigma(image)`: Immerkaer's fast noise variance estimator (1996) on the grey image
in 8-bit levels: the mean absolute response to the 3x3 Laplacian-difference kernel
[[1, -2, 1], [-2, 4, -2], [1, -2, 1]], times sqrt(pi/2) / 6.  The kernel cancels
smooth image content to second order, so what remains is mostly noise (strong texture
and edges add a little); the same instrument measures rssim frames and real footage.

`striping_index(image, reference, axis)`: how much line-structured error an image has.
With luminance residual ``R = Y(image) - Y(reference)``, row means ``r_i = mean_x R[i, x]``
and column means ``c_x = mean_i R[i, x]``:

    S = (W * var(diff(r))) / (H * var(diff(c)))

The factors W and H make white noise give S = 1 whatever the image size (a mean of W
pixels has variance sigma^2 / W); differences of consecutive means suppress smooth
trends left in R.  Striping -- lines that carry their own exposure, gain or noise level,
as when each line is copied from another frame of a high-speed video -- raises the row
term only: S >> 1.  For column readouts (left_to_right) pass ``axis=1``.

The reference must show the same scene in the same geometry without noise, or R holds
image content (motion differences) that swamps the lines.  `noise_free_reference` makes
it from the EXR the PNG was developed from (rssim's physical rendering; the row-copy
recipe's noise-free assembly) through the same camera pipeline with its noise switched
off, so R is what the camera adds: line-independent sensor noise for rssim (S ~ 1 for its
RS and GS images alike) and, for the row-copy recipe, its per-sub-frame exposure steps.
The index measures intensity banding; the row-copy
recipe's other artifact, line times quantised to the sub-frame interval, is geometric and
shows in edge positions instead (tests/test_rowcopy_stats_preview.py measures both).
"""

from __future__ import annotations

import numpy as np

from ... import colour
from ..camera_pipeline import CameraProfile, develop

LUMA = np.array(colour.LUMA)


def to_grey(image: np.ndarray) -> np.ndarray:
    """(H, W, C >= 3) or (H, W) -> (H, W) float64: the luminance of the first three
    channels, or the grey frame as it is."""
    a = np.asarray(image, dtype=np.float64)
    return a[..., :3] @ LUMA if a.ndim == 3 else a


def striping_index(image: np.ndarray, reference: np.ndarray, axis: int = 0) -> float:
    """image, reference: (H, W, 3) or (H, W), any range (same for both) -> S (float)."""
    a = np.asarray(image, dtype=np.float64)
    b = np.asarray(reference, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"striping_index: shapes differ {a.shape} vs {b.shape}")
    r = to_grey(a) - to_grey(b)
    if axis == 1:
        r = r.T
    h, w = r.shape
    rows, cols = r.mean(1), r.mean(0)
    den = h * np.var(np.diff(cols))
    return float(w * np.var(np.diff(rows)) / den) if den > 0 else float("inf")


def noise_free_reference(
    linear: np.ndarray, profile: CameraProfile, exposure: float, exposure_gain: float = 1.0
) -> np.ndarray:
    """Linear (H, W, 3) render -> uint8 (H, W, 3) as ``profile``'s camera would deliver it
    without shot or read noise (CFA, demosaic, response and misalignment as the PNGs)."""
    return develop(
        linear, profile.without_noise(), exposure, np.random.default_rng(0), exposure_gain
    )


def noise_sigma(image: np.ndarray) -> float:
    """image: (H, W, 3) or (H, W) in 8-bit levels (uint8 or float) -> Immerkaer's sigma."""
    from scipy.signal import convolve2d

    grey = to_grey(image)
    kernel = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], dtype=np.float64)
    response = convolve2d(grey, kernel, mode="valid")
    return float(np.sqrt(np.pi / 2) / 6 * np.abs(response).mean())


#: gradient magnitude (8-bit grey levels per pixel) above which a pixel is an edge
EDGE_THRESHOLD = 20.0


def edge_density(image: np.ndarray, threshold: float = EDGE_THRESHOLD) -> float:
    """(H, W, 3) or (H, W) in 8-bit levels -> the fraction of pixels whose grey gradient
    magnitude (scikit-image's Sobel, in levels per pixel) exceeds ``threshold``: how much
    of a frame is fine structure.  Sensor noise of 1.5 levels crosses 20 on one pixel in
    a million."""
    from skimage.filters import sobel

    grey = to_grey(image)
    # skimage's sobel is normalised so that a unit step gives 1/4 per axis: x4 for levels/px
    return float((sobel(grey) * 4 > threshold)[1:-1, 1:-1].mean())


def spectrum_slope(image: np.ndarray) -> float:
    """(H, W, 3) or (H, W) -> the slope of log radially averaged power against log spatial
    frequency (Hann-windowed grey image, from 10 cycles per image to 0.3 cycles per
    pixel).  Natural images are near -2; flatter (closer to 0) means more fine detail,
    steeper means smoother.  NaN for a flat image: it has no spectrum."""
    grey = to_grey(image)
    if float(np.ptp(grey)) <= 1e-6 * max(1.0, float(np.abs(grey).max())):
        return float("nan")
    h, w = grey.shape
    win = np.outer(np.hanning(h), np.hanning(w))
    power = np.abs(np.fft.fft2((grey - grey.mean()) * win)) ** 2
    fy, fx = np.meshgrid(np.fft.fftfreq(h), np.fft.fftfreq(w), indexing="ij")
    f = np.hypot(fy, fx)
    edges = np.geomspace(10 / min(h, w), 0.3, 16)
    centres, means = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        ring = (f >= lo) & (f < hi)
        if ring.any():
            centres.append(np.sqrt(lo * hi))
            means.append(power[ring].mean())
    return float(np.polyfit(np.log(centres), np.log(means), 1)[0])


#: the width (px) the image figures are measured at, whatever a frame's size: real pairs
#: (640 px) and generated frames (320 px and up) are set side by side at one scale
FIGURE_WIDTH = 320
#: the Gaussian (px at FIGURE_WIDTH) before the sharpness measure: noise of 1 grey level
#: then adds under 1 % to a street frame's mean gradient
SHARPNESS_SIGMA = 1.0


def at_figure_width(grey: np.ndarray) -> np.ndarray:
    """(H, W) grey -> (H * 320 / W, 320) by area averaging (the scale of the figures)."""
    import cv2

    h, w = grey.shape
    size = (FIGURE_WIDTH, max(1, round(h * FIGURE_WIDTH / w)))
    return cv2.resize(np.asarray(grey, dtype=np.float64), size, interpolation=cv2.INTER_AREA)


def sharpness(grey: np.ndarray) -> float:
    """(H, W) grey -> the mean gradient magnitude after a `SHARPNESS_SIGMA` Gaussian:
    motion blur lowers it, noise barely moves it."""
    from scipy.ndimage import gaussian_filter

    gy, gx = np.gradient(gaussian_filter(np.asarray(grey, dtype=np.float64), SHARPNESS_SIGMA))
    return float(np.hypot(gx, gy).mean())


def colourfulness(rgb: np.ndarray) -> float:
    """(H, W, 3) encoded RGB in 8-bit levels -> Hasler and Suesstrunk's colourfulness
    (2003): sqrt(sd(rg)^2 + sd(yb)^2) + 0.3 sqrt(mean(rg)^2 + mean(yb)^2) with
    rg = R - G, yb = (R + G) / 2 - B.  0 for a grey frame; they rate 15 "slightly", 33
    "moderately" and 45 "averagely" colourful."""
    a = np.asarray(rgb, dtype=np.float64)
    rg, yb = a[..., 0] - a[..., 1], (a[..., 0] + a[..., 1]) / 2 - a[..., 2]
    return float(np.hypot(rg.std(), yb.std()) + 0.3 * np.hypot(rg.mean(), yb.mean()))


def image_figures(rs_grey: np.ndarray, gs: np.ndarray) -> dict:
    """An RS/GS pair's picture figures at `FIGURE_WIDTH`; ``rs_grey`` (H, W) grey and
    ``gs`` (H, W) grey or (H, W, 3) colour, encoded values in [0, 1]: the GS frame's
    ``edge_density`` and ``spectrum_slope`` (how much fine detail a scene has), its
    ``brightness`` (mean grey level, 8-bit: where the camera's exposure put the scene)
    and, for colour frames, its `colourfulness`; and the ``sharpness_ratio`` RS over GS
    (how much more the RS exposure blurs: 1.0 for real pairs without blur, below 1 for
    long exposures)."""
    gs = np.asarray(gs, dtype=np.float64)
    colour = None
    if gs.ndim == 3:  # area averaging is linear: the resampled colour's grey is the resampled grey
        colour = np.stack([at_figure_width(gs[..., c]) for c in range(3)], -1)
        grey = to_grey(colour)
    else:
        grey = at_figure_width(gs)
    rs = at_figure_width(rs_grey)
    figures = {
        "edge_density": edge_density(grey * 255.0),
        "spectrum_slope": spectrum_slope(grey),
        "sharpness_ratio": sharpness(rs) / max(sharpness(grey), 1e-12),
        "brightness": float(grey.mean() * 255.0),
    }
    if colour is not None:
        figures["colourfulness"] = colourfulness(colour * 255.0)
    return figures


def summarize_figures(frames: list[dict], quantiles=(10, 50, 90)) -> dict:
    """Quantiles over frames of each `image_figures` value, over the frames where it is
    defined (a flat frame has no spectrum slope); None where it is defined on none."""
    out = {}
    for key in frames[0] if frames else {}:
        values = [f[key] for f in frames if np.isfinite(f[key])]
        out[key] = {
            f"q{q}": round(float(np.percentile(values, q)), 4) if values else None
            for q in quantiles
        }
    return out
