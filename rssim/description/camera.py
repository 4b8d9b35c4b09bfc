"""Pinhole intrinsics, radial lens distortion and camera-axis conventions (pure numpy).

Mitsuba's camera space looks down +z with +x to the left and +y up; rssim's public
poses (meta.json) use OpenCV axes: x right, y down, z forward.  ``MITSUBA_TO_OPENCV``
converts a Mitsuba camera-to-world matrix into an OpenCV one by right-multiplication.

Radial distortion is OpenCV's (Brown-Conrady) k1, k2: a camera point (X, Y, Z) has
normalised coordinates x = (X/Z, Y/Z), r^2 = |x|^2, and lands on pixel
``K (x * (1 + k1 r^2 + k2 r^4))``.  It belongs to the lens, so the RS and GS streams of
a sensor share it.  `distortion_factor` and `undistortion_factor` use arithmetic only,
so the sensor plugin runs the same functions on drjit arrays.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import RssimError

FOV_AXES = ("x", "y", "diagonal", "smaller", "larger")
MITSUBA_TO_OPENCV = np.diag([-1.0, -1.0, 1.0, 1.0])


def horizontal_fov(
    fov_deg: float, fov_axis: str, width: int, height: int, where: str = "sensor"
) -> float:
    """Field of view along x in degrees, following Mitsuba's ``fov_axis`` rules."""
    if fov_axis not in FOV_AXES:
        raise RssimError(
            f"{where}: unknown fov_axis {fov_axis!r} (expected one of {', '.join(FOV_AXES)})"
        )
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


def intrinsics(
    fov_deg: float,
    fov_axis: str,
    width: int,
    height: int,
    where: str = "sensor",
    principal_point: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """3x3 K (OpenCV: x right, y down, origin at the top-left pixel corner), pixels.

    ``principal_point``: Mitsuba's principal_point_offset_x/y, in film widths/heights:
    c = (W (1/2 - ox), H (1/2 - oy)) (measured against Mitsuba's perspective camera).
    """
    fx = (width / 2) / math.tan(
        math.radians(horizontal_fov(fov_deg, fov_axis, width, height, where)) / 2
    )
    ox, oy = principal_point
    return np.array(
        [[fx, 0.0, width * (0.5 - ox)], [0.0, fx, height * (0.5 - oy)], [0.0, 0.0, 1.0]]
    )


def distortion_factor(r2, k1: float, k2: float):
    """1 + k1 r^2 + k2 r^4 for undistorted normalised radius^2 ``r2`` (distorted = x * it)."""
    return 1.0 + k1 * r2 + k2 * r2 * r2


def radial_slope(r2, k1: float, k2: float):
    """d r_d / d r_u = 1 + 3 k1 r^2 + 5 k2 r^4 at undistorted radius^2 ``r2``."""
    return 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2


def undistortion_factor(rd2, k1: float, k2: float, iterations: int = 10):
    """s with undistorted = s * distorted, for distorted normalised radius^2 ``rd2``.

    Newton's method on s * F(s^2 rd2) = 1 from s = 1 (F = `distortion_factor`): on a lens
    that `check_distortion` accepts (monotonic over the film) it converges in a few steps.
    """
    s = 1.0 + 0.0 * rd2
    for _ in range(iterations):
        r2 = s * s * rd2
        s = s - (s * distortion_factor(r2, k1, k2) - 1.0) / radial_slope(r2, k1, k2)
    return s


def corner_radius(K: np.ndarray, width: int, height: int) -> float:
    """Pixels from the principal point to the farthest film corner."""
    cx, cy = K[0, 2], K[1, 2]
    return math.hypot(max(cx, width - cx), max(cy, height - cy))


def _corner_r2(K: np.ndarray, width: int, height: int) -> float:
    """Distorted normalised radius^2 of the farthest film corner."""
    return (corner_radius(K, width, height) / K[0, 0]) ** 2


def check_distortion(
    k1: float, k2: float, K: np.ndarray, width: int, height: int, where: str = "sensor"
) -> None:
    """Reject a lens whose radial mapping folds over (is not increasing) before the film's
    corner: such an image would show points twice and cannot be undistorted."""
    if not (math.isfinite(k1) and math.isfinite(k2)):
        raise RssimError(f"{where}: lens distortion k1, k2 must be finite, got {k1}, {k2}")
    if k1 == 0 and k2 == 0:
        return
    rd = math.sqrt(_corner_r2(K, width, height))
    ru = float(undistortion_factor(np.float64(rd * rd), k1, k2)) * rd
    ok = math.isfinite(ru) and ru > 0 and abs(ru * distortion_factor(ru * ru, k1, k2) - rd) < 1e-9
    if not (ok and (radial_slope(np.linspace(0.0, ru * ru, 257), k1, k2) > 0).all()):
        raise RssimError(
            f"{where}: lens distortion k1={k1:g}, k2={k2:g} folds the image before its corner "
            f"(the radial mapping must increase up to r = {rd:.3f})"
        )


def lens_extent(
    k1: float, k2: float, K: np.ndarray, width: int, height: int
) -> tuple[float, float]:
    """(magnification, reach) of an accepted lens over the film: the largest factor by which
    it stretches image displacements (radial or tangential), and the factor by which the
    pinhole frame must grow about the principal point to hold all the lens shows.  (1, 1)
    for a pinhole; conservative bounds for pinhole-space reasoning (object motion)."""
    if k1 == 0 and k2 == 0:
        return 1.0, 1.0
    rd2 = _corner_r2(K, width, height)
    s = float(undistortion_factor(np.float64(rd2), k1, k2))
    r2 = np.linspace(0.0, s * s * rd2, 257)
    mag = max(radial_slope(r2, k1, k2).max(), distortion_factor(r2, k1, k2).max())
    return float(mag), max(1.0, s)


def pixels(
    K: np.ndarray, p: np.ndarray, distortion: tuple[float, float] = (0.0, 0.0)
) -> np.ndarray:
    """OpenCV camera points (N, 3) -> pixel coordinates (N, 2) through the lens."""
    with np.errstate(divide="ignore", invalid="ignore"):
        x = p[:, :2] / p[:, 2:3]
    if distortion != (0.0, 0.0):
        x = x * distortion_factor((x * x).sum(1, keepdims=True), *distortion)
    return x * K[0, 0] + K[:2, 2]


def to_opencv_pose(c2w_mitsuba: np.ndarray) -> np.ndarray:
    """Mitsuba camera-to-world (4x4, or (..., 4, 4)) -> OpenCV camera-to-world."""
    return np.asarray(c2w_mitsuba) @ MITSUBA_TO_OPENCV


def project(
    K: np.ndarray,
    c2w_mitsuba: np.ndarray,
    points: np.ndarray,
    distortion: tuple[float, float] = (0.0, 0.0),
) -> tuple[np.ndarray, np.ndarray]:
    """Project world points (N, 3) -> pixel coords (N, 2) and depth z (N,)."""
    w2c = np.linalg.inv(to_opencv_pose(c2w_mitsuba))
    p = points @ w2c[:3, :3].T + w2c[:3, 3]
    return pixels(K, p, distortion), p[:, 2]
