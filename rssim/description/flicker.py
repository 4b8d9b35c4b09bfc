"""Mains flicker of artificial lights: the time maths (no drjit), shared with the plugin.

A lamp on AC mains emits ``L(t) = L * (1 + depth * cos(2 pi f t + phase))``, f twice the
mains frequency (100 Hz on 50 Hz mains, 120 Hz on 60 Hz), depth in [0, 1] (about 0.1 for
incandescent, up to 1 for cheap LED drivers).  A pixel exposed over [t0, t1] records the
window mean of the factor:

    g(t0, t1) = 1 + depth * (sin(w t1 + phase) - sin(w t0 + phase)) / (w (t1 - t0)),  w = 2 pi f

Rolling-shutter lines have windows shifted by the line time, so g varies with the line:
horizontal bands of period 1 / (f * line_time) lines, of amplitude
``depth * |sinc(f t_e)|`` -- gone when t_e is a multiple of 1/f (anti-flicker exposure).
A global shutter scales the whole frame by one g: no bands.
"""

from __future__ import annotations

import math

import numpy as np


def flicker_factor(t, frequency: float, depth: float, phase_deg: float = 0.0, cos=np.cos):
    """Instantaneous factor 1 + depth cos(2 pi f t + phase); t in seconds (float or array).
    The ``flicker`` plugin passes drjit times and ``cos=dr.cos``: one formula for both."""
    return 1.0 + depth * cos((2.0 * math.pi * frequency) * t + math.radians(phase_deg))


def window_mean(t0, t1, frequency: float, depth: float, phase_deg: float = 0.0) -> np.ndarray:
    """Mean factor over exposure windows [t0, t1] (arrays of equal shape, seconds); an
    empty window (t1 == t0) gives the instantaneous factor."""
    t0, t1 = np.asarray(t0, dtype=np.float64), np.asarray(t1, dtype=np.float64)
    w, p = 2.0 * math.pi * frequency, math.radians(phase_deg)
    span = w * (t1 - t0)
    tiny = np.abs(span) < 1e-9
    mean = np.where(
        tiny,
        np.cos(w * t0 + p),
        (np.sin(w * t1 + p) - np.sin(w * t0 + p)) / np.where(tiny, 1.0, span),
    )
    return 1.0 + depth * mean
