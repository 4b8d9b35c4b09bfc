"""A `Track` evaluated per lane inside drjit kernels: one formula for the camera and the
moving objects.

Between keyframes the translation and the stretch are lerped and the rotation slerped
(`rssim.description.motion`, whose numpy ``Track.matrix_at`` is the reference); outside
the span the pose is held.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

from ..description.motion import Track


class JitTrack:
    """Keyframes of a Track as JIT arrays (a JIT variant must be set).

    ``pose(time)`` gives, per lane, the rotation R (Matrix3f), translation T (Point3f)
    and -- when the track has a non-identity stretch -- the lerped stretch S (Matrix3f,
    else None) of ``M(time) = T R S``.
    """

    def __init__(self, track: Track):
        times, trans, quats = track.keyframe_parts()
        stretch = track.keyframe_stretches()
        if len(times) == 1:  # a static track: two equal keyframes keep one code path
            times, trans, quats = (
                np.array([0.0, 1.0]),
                np.repeat(trans, 2, 0),
                np.repeat(quats, 2, 0),
            )
            stretch = np.repeat(stretch, 2, 0)
        self.num_keys = len(times)
        self.times = mi.Float(times.astype(np.float32))
        self.trans = [mi.Float(trans[:, a].astype(np.float32)) for a in range(3)]
        self.quats = [mi.Float(quats[:, a].astype(np.float32)) for a in range(4)]  # w, x, y, z
        self.stretch = None
        if not track.stretch_is_identity():
            self.stretch = [
                [mi.Float(stretch[:, r, c].astype(np.float32)) for c in range(3)] for r in range(3)
            ]

    def pose(self, time: mi.Float):
        """(R, T, S or None) at ``time`` (per lane)."""
        n = self.num_keys
        seg = dr.binary_search(0, n - 2, lambda i: dr.gather(mi.Float, self.times, i + 1) < time)
        seg = dr.minimum(seg, n - 2)
        t0 = dr.gather(mi.Float, self.times, seg)
        t1 = dr.gather(mi.Float, self.times, seg + 1)
        a = dr.clip((time - t0) / (t1 - t0), 0.0, 1.0)
        lerp = lambda c: dr.lerp(dr.gather(mi.Float, c, seg), dr.gather(mi.Float, c, seg + 1), a)  # noqa: E731
        pos = [lerp(c) for c in self.trans]
        q0 = [dr.gather(mi.Float, c, seg) for c in self.quats]
        q1 = [dr.gather(mi.Float, c, seg + 1) for c in self.quats]
        # Slerp with the angle from atan2 (accurate for the small steps of real motion).
        diff = dr.sqrt(sum(dr.square(b - c) for b, c in zip(q1, q0)))
        summ = dr.sqrt(sum(dr.square(b + c) for b, c in zip(q1, q0)))
        theta = 2.0 * dr.atan2(diff, summ)
        s = dr.sin(theta)
        small = s < 1e-6
        w0 = dr.select(small, 1.0 - a, dr.sin((1.0 - a) * theta) / s)
        w1 = dr.select(small, a, dr.sin(a * theta) / s)
        w, x, y, z = [w0 * b + w1 * c for b, c in zip(q0, q1)]
        inv = dr.rsqrt(w * w + x * x + y * y + z * z)
        w, x, y, z = w * inv, x * inv, y * inv, z * inv
        rot = mi.Matrix3f(
            1 - 2 * (y * y + z * z),
            2 * (x * y - w * z),
            2 * (x * z + w * y),
            2 * (x * y + w * z),
            1 - 2 * (x * x + z * z),
            2 * (y * z - w * x),
            2 * (x * z - w * y),
            2 * (y * z + w * x),
            1 - 2 * (x * x + y * y),
        )
        stretch = None
        if self.stretch is not None:
            stretch = mi.Matrix3f(*[lerp(self.stretch[r][c]) for r in range(3) for c in range(3)])
        return rot, mi.Point3f(*pos), stretch
