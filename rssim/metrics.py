"""Image metrics of rssim datasets.

`striping_index(image, reference, axis)`: how much line-structured error an image has.
With luminance residual ``R = Y(image) - Y(reference)`` (the reference, e.g. the GS
target, removes the image content), row means ``r_i = mean_x R[i, x]`` and column means
``c_x = mean_i R[i, x]``:

    S = (W * var(diff(r))) / (H * var(diff(c)))

Differences of consecutive means remove smooth content left in R (motion differences);
the factors W and H make white noise give S = 1 whatever the image size (a mean of W
pixels has variance sigma^2 / W).  Striping -- rows (lines) that carry their own gain,
noise or time quantisation -- raises the row term only: S >> 1.  For column readouts
(left_to_right) pass ``axis=1`` to swap the roles of rows and columns.
"""
from __future__ import annotations

import numpy as np

LUMA = np.array([0.2126, 0.7152, 0.0722])


def striping_index(image: np.ndarray, reference: np.ndarray, axis: int = 0) -> float:
    """image, reference: (H, W, 3) or (H, W), any range (same for both) -> S (float)."""
    a = np.asarray(image, dtype=np.float64)
    b = np.asarray(reference, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"striping_index: shapes differ {a.shape} vs {b.shape}")
    r = (a @ LUMA - b @ LUMA) if a.ndim == 3 else a - b
    if axis == 1:
        r = r.T
    h, w = r.shape
    rows, cols = r.mean(1), r.mean(0)
    den = h * np.var(np.diff(cols))
    return float(w * np.var(np.diff(rows)) / den) if den > 0 else float("inf")
