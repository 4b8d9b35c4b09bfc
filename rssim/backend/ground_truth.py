"""Ground-truth fields from the renderer's own geometry and poses (docs/conventions.md kinds).

One primary ray per pixel centre finds the visible surface point X at the pixel's time
through the renderer's own intersector (camera exact per ray; moving objects exact per
ray too, or -- when the renderer uses time slices -- posed as it poses them, so an object
point is off by at most ``object_tolerance_px``).  The point is then carried to
any other time: static points stay, object points follow their object's track,
``X(t) = M(t) M(t_hit)^-1 X``, and it is projected with the camera at that time.  Sky
pixels (no hit) are points at infinity along the ray: they move with camera rotation
only.  Everything here is geometry, not radiance: fields are exact up to the keyframe
interpolation (and the slice bound, with slices), and noise-free.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from ..description.camera import pixels, to_opencv_pose
from ..description.timing import STREAMS
from ..errors import RssimError
from .renderer import Renderer
from .sampling import jit_float, wavefronts

#: Sky points sit this far along their ray (metres): translation is then negligible.
SKY_DISTANCE = 1e7


@dataclass
class Hits:
    """Visible surface points of n pixels.

    point: (n, 3) float64 world position when hit; obj: (n,) int, 0 for static scenery
    and sky, else 1 + index into ``GroundTruth.object_names``; sky: (n,) bool;
    time: (n,) float64, the time the object was posed at when hit (the ray's own time, or
    with slices the slice centre).
    """

    point: np.ndarray
    obj: np.ndarray
    sky: np.ndarray
    time: np.ndarray


class GroundTruth:
    """Ground-truth fields of one loaded scene (uses the Renderer's scene and sensor)."""

    def __init__(self, renderer: Renderer):
        if not dr.is_jit_v(mi.Float):
            raise RssimError("ground truth needs a JIT variant (llvm_ad_rgb or cuda_ad_rgb)")
        self.r = renderer
        self.desc = renderer.desc
        self.object_names = sorted(self.desc.objects)
        if renderer.scenes is not None:
            moving = renderer.scenes.object_shapes()
        else:
            moving = {}
            for shape in renderer.scene.shapes():
                moving.setdefault(shape.id(), []).append(shape)
        registry = {}
        for oid, shapes in moving.items():
            if oid in self.desc.objects:
                for shape in shapes:
                    registry[int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape))[0])] = (
                        1 + self.object_names.index(oid)
                    )
        # shape registry ids (sorted) and their object ids, for a vectorised lookup
        self._shape_keys = np.array(sorted(registry), dtype=np.int64)
        self._shape_objects = np.array([registry[k] for k in self._shape_keys], dtype=np.int64)
        self.K = self.desc.sensor.K
        self.cx = renderer.px + 0.5  # pixel centres, full-film coordinates
        self.cy = renderer.py + 0.5

    # ---- geometry ---------------------------------------------------------------------
    def hits(self, times: np.ndarray, index: np.ndarray | None = None) -> Hits:
        """Surface points seen through every pixel centre (or the pixels ``index``, flat
        indices) at ``times`` (one per pixel) seconds."""
        times = np.asarray(times, dtype=np.float64)
        cx, cy = (self.cx, self.cy) if index is None else (self.cx[index], self.cy[index])
        n = len(times)
        t0, t1 = float(times.min()), float(times.max())
        slices = self.r.slices(t0, t1)
        self.r.set_span(t0, t1)
        slot = slices.slot(times)
        point = np.zeros((n, 3))
        obj = np.zeros(n, dtype=np.int64)
        sky = np.zeros(n, dtype=bool)
        when = times.copy()
        for j in range(slices.count):
            sel = np.flatnonzero(slot == j)
            if not len(sel):
                continue
            if self.r.motion.moving:
                centre = slices.centre(j)
                self.r.motion.pose_at(centre)
                when[sel] = centre
            for c0, c1, size in wavefronts(len(sel)):
                part = sel[np.resize(np.arange(c0, c1), size)]
                p, o, s = self._cast(cx[part], cy[part], times[part])
                m = c1 - c0
                point[part[:m]], obj[part[:m]], sky[part[:m]] = p[:m], o[:m], s[:m]
        return Hits(point, obj, sky, when)

    def _cast(self, x, y, t):
        ray = self.r.sensor.ray_at(mi.Point2f(jit_float(x), jit_float(y)), jit_float(t))
        si = self.r.intersect(ray)
        valid = si.is_valid()
        pos = dr.select(valid, si.p, ray.o + ray.d * SKY_DISTANCE)
        ptrs = (
            [dr.reinterpret_array(mi.UInt32, p) for p in (si.shape, si.instance)]
            if len(self._shape_keys)
            else []
        )
        # one kernel: each output read on its own would trace the intersection again
        dr.eval(valid, pos, *ptrs)
        valid = np.array(valid, dtype=bool)
        obj = np.zeros(len(valid), dtype=np.int64)
        if ptrs:  # a hit inside an instance names the instance too
            keys, ids = self._shape_keys, self._shape_objects
            for p in ptrs:
                p = np.array(p, dtype=np.int64)
                at = np.minimum(np.searchsorted(keys, p), len(keys) - 1)
                obj = np.maximum(obj, np.where(keys[at] == p, ids[at], 0))
        obj[~valid] = 0
        return np.array(pos, dtype=np.float64).T, obj, ~valid

    def points_at(self, hits: Hits, t: np.ndarray | float) -> np.ndarray:
        """World positions (n, 3) of the hit points at time(s) ``t``."""
        t = np.broadcast_to(np.asarray(t, dtype=np.float64), hits.time.shape)
        out = hits.point.copy()
        for o in np.unique(hits.obj[hits.obj > 0]):
            track = self.desc.objects[self.object_names[o - 1]]
            sel = np.flatnonzero(hits.obj == o)
            pairs, inv = np.unique(
                np.stack([t[sel], hits.time[sel]], 1), axis=0, return_inverse=True
            )
            mats = np.stack(
                [track.matrix_at(a) @ np.linalg.inv(track.matrix_at(b)) for a, b in pairs]
            )
            m = mats[inv.ravel()]
            out[sel] = np.einsum("nij,nj->ni", m[:, :3, :3], hits.point[sel]) + m[:, :3, 3]
        return out

    def project(self, points: np.ndarray, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (n, 2) (OpenCV, pixel centres at +0.5) and z-depth (n,)."""
        t = np.broadcast_to(np.asarray(t, dtype=np.float64), points.shape[:1])
        uniq, inv = np.unique(t, return_inverse=True)
        w2c = np.stack(
            [np.linalg.inv(to_opencv_pose(self.desc.sensor.camera.matrix_at(a))) for a in uniq]
        )
        m = w2c[inv.ravel()]
        p = np.einsum("nij,nj->ni", m[:, :3, :3], points) + m[:, :3, 3]
        return pixels(self.K, p, self.desc.sensor.distortion), p[:, 2]

    # ---- fields (each (H_crop, W_crop[, C]) ) --------------------------------------------
    def line_centres(self, frame: int) -> np.ndarray:
        """(npix,) RS line-centre time c_i of every pixel, seconds."""
        timing = self.desc.sensor.timing
        return timing.window_centres(STREAMS["rs_blur"], frame)[self.r.pixel_line]

    def frame(self, frame: int, kinds) -> dict[str, np.ndarray]:
        """The requested kinds for frame ``frame``.

        depth (H, W) float32 metres (inf for sky); rs_to_gs, flow_fwd, flow_bwd
        (H, W, 2) float32 pixels (dx, dy); line_time (H, W) float32 seconds;
        object_id (H, W) uint16.
        """
        timing = self.desc.sensor.timing
        tk = timing.frame_time(frame)
        shape = self.r.shape
        out: dict[str, np.ndarray] = {}
        here = np.stack([self.cx, self.cy], 1)
        if any(k in kinds for k in ("depth", "flow_fwd", "flow_bwd", "object_id")):
            gs = self.hits(np.full(len(self.cx), tk))
            if "depth" in kinds:
                _, z = self.project(gs.point, tk)
                out["depth"] = np.where(gs.sky, np.inf, z).reshape(shape).astype(np.float32)
            for kind, other in (("flow_fwd", frame + 1), ("flow_bwd", frame - 1)):
                if kind in kinds:
                    t = timing.frame_time(other)
                    uv, _ = self.project(self.points_at(gs, t), t)
                    out[kind] = (uv - here).reshape(*shape, 2).astype(np.float32)
            if "object_id" in kinds:
                if len(self.object_names) > 65535:
                    raise RssimError("more than 65535 moving objects do not fit object_id's uint16")
                out["object_id"] = gs.obj.reshape(shape).astype(np.uint16)
        centres = self.line_centres(frame)
        if "rs_to_gs" in kinds:
            rs = self.hits(centres)
            uv, _ = self.project(self.points_at(rs, tk), tk)
            out["rs_to_gs"] = (uv - here).reshape(*shape, 2).astype(np.float32)
        if "line_time" in kinds:
            out["line_time"] = (centres - tk).reshape(shape).astype(np.float32)
        return {k: out[k] for k in kinds}

    def motion_lengths(
        self, frame: int, step: int = 8, substeps: int = 4
    ) -> tuple[np.ndarray, np.ndarray]:
        """Blur length and RS skew (px) of every ``step``-th pixel of frame ``frame``.

        blur: length of the image path of the point seen at the line centre over the RS
        exposure (``substeps`` segments); skew: |rs_to_gs|.  Both (n,) float64.
        """
        timing = self.desc.sensor.timing
        h, w = self.r.shape
        keep = (
            (np.arange(h)[:, None] % step == step // 2) & (np.arange(w)[None] % step == step // 2)
        ).ravel()
        centres = self.line_centres(frame)[keep]
        hits = self.hits(centres, np.flatnonzero(keep))
        te = timing.exposure_time
        tracks = [
            self.project(
                self.points_at(hits, centres + (a / substeps - 0.5) * te),
                centres + (a / substeps - 0.5) * te,
            )[0]
            for a in range(substeps + 1)
        ]
        blur = sum(np.linalg.norm(b - a, axis=1) for a, b in zip(tracks, tracks[1:]))
        tk = timing.frame_time(frame)
        uv, _ = self.project(self.points_at(hits, tk), tk)
        skew = np.linalg.norm(uv - np.stack([self.cx[keep], self.cy[keep]], 1), axis=1)
        return blur, skew
