"""Pinhole intrinsics and camera-axis conventions (pure numpy).

Mitsuba's camera space looks down +z with +x to the left and +y up; rssim's public
poses (meta.json) use OpenCV axes: x right, y down, z forward.  ``MITSUBA_TO_OPENCV``
converts a Mitsuba camera-to-world matrix into an OpenCV one by right-multiplication.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import RssimError

FOV_AXES = ("x", "y", "diagonal", "smaller", "larger")
MITSUBA_TO_OPENCV = np.diag([-1.0, -1.0, 1.0, 1.0])


def horizontal_fov(fov_deg: float, fov_axis: str, width: int, height: int,
                   where: str = "sensor") -> float:
    """Field of view along x in degrees, following Mitsuba's ``fov_axis`` rules."""
    if fov_axis not in FOV_AXES:
        raise RssimError(f"{where}: unknown fov_axis {fov_axis!r} (expected one of {', '.join(FOV_AXES)})")
    if not (0.0 < fov_deg < 180.0):
        raise RssimError(f"{where}: fov must be in (0, 180) degrees, got {fov_deg}")
    aspect = width / height
    if fov_axis == "smaller":
        fov_axis = "x" if aspect <= 1 else "y"
    elif fov_axis == "larger":
        fov_axis = "x" if aspect > 1 else "y"
    half = math.tan(math.radians(fov_deg) / 2)
    if fov_axis == "x":
        return fov_deg
    if fov_axis == "y":
        return math.degrees(2 * math.atan(half * aspect))
    # diagonal
    w = 2 * half / math.sqrt(1 + 1 / aspect**2)
    return math.degrees(2 * math.atan(w / 2))


def intrinsics(fov_deg: float, fov_axis: str, width: int, height: int,
               where: str = "sensor") -> np.ndarray:
    """3x3 K (OpenCV: x right, y down, origin at the top-left pixel corner), pixels."""
    fx = (width / 2) / math.tan(math.radians(horizontal_fov(fov_deg, fov_axis, width, height, where)) / 2)
    return np.array([[fx, 0.0, width / 2], [0.0, fx, height / 2], [0.0, 0.0, 1.0]])


def to_opencv_pose(c2w_mitsuba: np.ndarray) -> np.ndarray:
    """Mitsuba camera-to-world (4x4, or (..., 4, 4)) -> OpenCV camera-to-world."""
    return np.asarray(c2w_mitsuba) @ MITSUBA_TO_OPENCV


def project(K: np.ndarray, c2w_mitsuba: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project world points (N, 3) -> pixel coords (N, 2) and depth z (N,)."""
    w2c = np.linalg.inv(to_opencv_pose(c2w_mitsuba))
    p = points @ w2c[:3, :3].T + w2c[:3, 3]
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = (p[:, :2] / z[:, None]) * K[0, 0] + K[:2, 2]
    return uv, z
