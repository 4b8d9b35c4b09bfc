"""Keyframed rigid(+scale) motion, interpolated as Mitsuba's animated transforms will be.

A keyframe matrix ``M = T R S`` is split by polar decomposition into a translation T,
a rotation R (unit quaternion) and a symmetric stretch S.  Between keyframes T and S are
interpolated linearly and R by slerp (shortest path); outside the keyframe span the pose
is held at the nearest keyframe.  Keyframes may be spaced arbitrarily.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import trimesh.transformations as tf

from ..errors import RssimError


def decompose(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """4x4 affine -> (translation (3,), quaternion wxyz (4,), stretch (3, 3))."""
    a = np.asarray(m, dtype=np.float64)[:3, :3]
    u, sig, vt = np.linalg.svd(a)
    r = u @ vt
    if np.linalg.det(r) < 0:  # a reflection: keep it in the stretch, R stays proper
        u[:, -1] *= -1
        sig[-1] *= -1
        r = u @ vt
    s = vt.T @ np.diag(sig) @ vt
    r4 = np.eye(4)
    r4[:3, :3] = r
    return np.array(m, dtype=np.float64)[:3, 3].copy(), tf.quaternion_from_matrix(r4), s


def compose(t: np.ndarray, q: np.ndarray, s: np.ndarray) -> np.ndarray:
    m = tf.quaternion_matrix(q)
    m[:3, :3] = m[:3, :3] @ s
    m[:3, 3] = t
    return m


def keyframe_times(t0: float, t1: float, dt: float) -> np.ndarray:
    """Evenly spaced keyframe times from t0 to t1, at most ``dt`` apart (at least 2): (K,)."""
    return np.linspace(t0, t1, max(2, math.ceil((t1 - t0) / dt) + 1))


@dataclass
class Track:
    """A keyframed transform.

    times: (K,) seconds, strictly increasing.  matrices: (K, 4, 4) to_world matrices.
    A track with one keyframe is static.
    """

    times: np.ndarray
    matrices: np.ndarray
    name: str = "track"
    _parts: list = field(default_factory=list, repr=False)

    def __post_init__(self):
        self.times = np.asarray(self.times, dtype=np.float64).reshape(-1)
        self.matrices = np.asarray(self.matrices, dtype=np.float64).reshape(-1, 4, 4)
        if len(self.times) != len(self.matrices) or len(self.times) == 0:
            raise RssimError(f"{self.name}: need one matrix per keyframe time")
        if np.any(np.diff(self.times) <= 0):
            raise RssimError(
                f"{self.name}: keyframe times must be strictly increasing, got "
                f"{', '.join(f'{t:g}' for t in self.times)}"
            )
        self._parts = [decompose(m) for m in self.matrices]
        # Make consecutive quaternions lie in the same hemisphere (shortest slerp path).
        for i in range(1, len(self._parts)):
            t, q, s = self._parts[i]
            if np.dot(q, self._parts[i - 1][1]) < 0:
                self._parts[i] = (t, -q, s)

    @classmethod
    def static(cls, matrix: np.ndarray, name: str = "track") -> Track:
        return cls(np.zeros(1), np.asarray(matrix)[None], name)

    @property
    def is_static(self) -> bool:
        return len(self.times) == 1 or all(
            np.allclose(m, self.matrices[0], atol=1e-12) for m in self.matrices[1:]
        )

    @property
    def span(self) -> tuple[float, float]:
        return float(self.times[0]), float(self.times[-1])

    def covers(self, t0: float, t1: float) -> bool:
        """True when [t0, t1] lies within the keyframe span (static tracks cover all)."""
        if len(self.times) == 1:
            return True
        return t0 >= self.times[0] - 1e-12 and t1 <= self.times[-1] + 1e-12

    def matrix_at(self, t: float) -> np.ndarray:
        """Interpolated 4x4 at time t (held outside the span)."""
        if len(self.times) == 1 or t <= self.times[0]:
            return compose(*self._parts[0])
        if t >= self.times[-1]:
            return compose(*self._parts[-1])
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        a = (t - self.times[i]) / (self.times[i + 1] - self.times[i])
        (t0, q0, s0), (t1, q1, s1) = self._parts[i], self._parts[i + 1]
        q = tf.quaternion_slerp(q0, q1, a, shortestpath=False)
        return compose((1 - a) * t0 + a * t1, q, (1 - a) * s0 + a * s1)

    def keyframe_parts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times (K,), translations (K, 3), quaternions wxyz (K, 4)), hemisphere-aligned.

        Used by the sensor plugin, which interpolates the camera per ray.
        """
        return (
            self.times.copy(),
            np.array([p[0] for p in self._parts]),
            np.array([p[1] for p in self._parts]),
        )

    def keyframe_stretches(self) -> np.ndarray:
        """(K, 3, 3) symmetric stretches S of ``M = T R S``, lerped between keyframes."""
        return np.array([p[2] for p in self._parts])

    def swept_box(
        self, points: np.ndarray, t0: float, t1: float, substeps: int = 8
    ) -> tuple[np.ndarray, np.ndarray]:
        """World AABB (lo, hi), each (3,), holding ``M(t) x`` for every x in the convex hull
        of ``points`` (n, 3, object frame) and every t in [t0, t1].

        The hull's image at a time is the hull of the mapped points (M is affine).  Between
        sample times -- the keyframes inside [t0, t1] and ``substeps`` steps between them --
        a point moves at most ``speed * step / 2`` from the nearer end, with the speed bound
        of its keyframe segment: ``w |S x| + |S' x| + |T'|`` (w the slerp's constant angular
        rate, |S x| at its larger end since S is lerped), so the box holds rotation arcs.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        breaks = np.unique(np.clip(np.concatenate([[t0, t1], self.times]), t0, t1))
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for a, b in zip(breaks[:-1], breaks[1:]) if len(breaks) > 1 else [(t0, t0)]:
            pad = self._speed_bound(pts, (a + b) / 2) * (b - a) / substeps / 2
            for t in np.linspace(a, b, substeps + 1):
                m = self.matrix_at(t)
                world = pts @ m[:3, :3].T + m[:3, 3]
                lo, hi = np.minimum(lo, world.min(0) - pad), np.maximum(hi, world.max(0) + pad)
        return lo, hi

    def _speed_bound(self, pts: np.ndarray, t: float) -> float:
        """Largest speed (units/s) of M(t) x over ``pts`` within the keyframe segment at t."""
        if len(self.times) == 1 or t <= self.times[0] or t >= self.times[-1]:
            return 0.0  # the pose is held
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        dt = self.times[i + 1] - self.times[i]
        (t0, q0, s0), (t1, q1, s1) = self._parts[i], self._parts[i + 1]
        rate = 2 * np.arctan2(np.linalg.norm(q1 - q0), np.linalg.norm(q1 + q0)) / dt
        size = np.maximum(np.linalg.norm(pts @ s0.T, axis=1), np.linalg.norm(pts @ s1.T, axis=1))
        return float(
            np.max(rate * size + np.linalg.norm(pts @ (s1 - s0).T, axis=1) / dt)
            + np.linalg.norm(t1 - t0) / dt
        )

    def stretch_is_identity(self, atol: float = 1e-6) -> bool:
        return all(np.allclose(p[2], np.eye(3), atol=atol) for p in self._parts)
