"""The typed parts of a street that later build steps stand on (no drjit): the road's
cross-section and the ego camera.  `street._Builder` exposes them as properties that
refuse to be read before the step that draws them has run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Road:
    """The street's cross-section, drawn by `_Builder.layout`: lanes per direction, the
    parking strip along each kerb, the half-width kerb to kerb (m), and the cross street
    (its centre along z and its half-width)."""

    lanes: int
    parking: float
    half: float
    z_cross: float
    cross_half: float


@dataclass(frozen=True)
class EgoCamera:
    """The camera's keyframes (`movers.ego`): times (K,) s, camera-to-world matrices
    (K, 4, 4), horizontal fov (deg), the lane's x when driving (else None), and its
    nominal path along the street, z0 + speed (t - t_mid)."""

    times: np.ndarray
    matrices: list
    fov: float
    lane_x: float | None
    z0: float
    speed: float
    t_mid: float

    def z_at(self, t: float) -> float:
        return self.z0 + self.speed * (t - self.t_mid)

    def positions(self, times) -> np.ndarray:
        """(N, 3) world positions at ``times`` (N,), lerped between the keyframes."""
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        return np.stack(
            [np.interp(times, self.times, [m[c, 3] for m in self.matrices]) for c in range(3)], 1
        )
