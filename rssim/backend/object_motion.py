"""Object motion for released Mitsuba (which ignores ``ray.time`` for geometry).

`ObjectMotion` is the one interface the renderer uses: ``moving``, ``pose_at(t)`` and
``image_speed_bound(t0, t1)``.  `ParameterObjectMotion` implements it by updating
``mi.traverse`` parameters between render passes: ``<id>.to_world`` for shapes and
instances that expose it, ``<id>.vertex_positions`` (and normals) for meshes.  When a
Mitsuba release carries native animated transforms, a class whose ``moving`` is False
(so the renderer needs a single pass) can replace it without touching the renderer.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np

from ..description.camera import corner_radius, lens_extent, project
from ..description.scene import SceneDesc
from ..errors import RssimError


class ObjectMotion:
    """Interface: how rigid object motion reaches the backend."""

    moving: bool = False

    def pose_at(self, t: float) -> None:
        """Place every animated object at its pose at time ``t`` (seconds)."""

    def image_speed_bound(self, t0: float, t1: float) -> float:
        """Upper bound on any animated object point's image speed (px/s) in [t0, t1]."""
        return 0.0


class ParameterObjectMotion(ObjectMotion):
    """Moves objects by rewriting scene parameters (BVH rebuilt by ``params.update()``)."""

    def __init__(self, scene: mi.Scene, desc: SceneDesc):
        self.desc = desc
        self.params = mi.traverse(scene)
        self.tracks = desc.objects
        self.moving = bool(self.tracks)
        shapes = {s.id(): s for s in scene.shapes()}
        self.kind: dict[str, str] = {}
        self.rest: dict[str, tuple] = {}
        self.corners: dict[str, np.ndarray] = {}
        self.boxes: dict[
            str, tuple[np.ndarray, np.ndarray, np.ndarray]
        ] = {}  # world AABB at load (lo, hi) and A0^-1, for distances
        for oid, track in self.tracks.items():
            a0_inv = np.linalg.inv(track.matrices[0])
            if f"{oid}.to_world" in self.params:
                self.kind[oid] = "to_world"
            elif f"{oid}.vertex_positions" in self.params:
                self.kind[oid] = "vertices"
                pos = np.array(self.params[f"{oid}.vertex_positions"], dtype=np.float64).reshape(
                    -1, 3
                )
                pos = pos @ a0_inv[:3, :3].T + a0_inv[:3, 3]
                nkey = f"{oid}.vertex_normals"
                nrm = None
                if nkey in self.params and dr.width(self.params[nkey]):
                    nrm = np.array(self.params[nkey], dtype=np.float64).reshape(-1, 3)
                    nrm = nrm @ track.matrices[0][:3, :3]  # world -> object: A0^T n
                self.rest[oid] = (pos, nrm)
            else:
                raise RssimError(
                    f"{desc.path}: shape id={oid!r} cannot be animated "
                    f"(it exposes neither to_world nor vertex_positions)"
                )
            if oid not in shapes:
                raise RssimError(
                    f"{desc.path}: animated shape id={oid!r} was not found after loading"
                )
            bb = shapes[oid].bbox()
            lo, hi = np.array(bb.min, dtype=np.float64), np.array(bb.max, dtype=np.float64)
            c = np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            self.corners[oid] = c @ a0_inv[:3, :3].T + a0_inv[:3, 3]
            self.boxes[oid] = (lo, hi, a0_inv)

    def pose_at(self, t: float) -> None:
        normals = {}
        for oid, track in self.tracks.items():
            m = track.matrix_at(t)
            if self.kind[oid] == "to_world":
                # Opaque: a literal matrix would be baked into (and recompile) every kernel.
                mat = mi.Matrix4f(m.tolist())
                dr.make_opaque(mat)
                self.params[f"{oid}.to_world"] = mi.Transform4f(mat)
            else:
                pos, nrm = self.rest[oid]
                key = f"{oid}.vertex_positions"
                self.params[key] = type(self.params[key])(
                    (pos @ m[:3, :3].T + m[:3, 3]).astype(np.float32).ravel()
                )
                if nrm is not None:
                    n = nrm @ np.linalg.inv(m[:3, :3])  # (M^-T n) as row vectors
                    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
                    normals[f"{oid}.vertex_normals"] = n.astype(np.float32).ravel()
        self.params.update()
        if normals:
            # Mitsuba recomputed the moved meshes' normals (with atomic, order-dependent
            # sums: rssim.backend.mesh_normals); the rest normals carried along are exact.
            for key, n in normals.items():
                self.params[key] = type(self.params[key])(n)
            self.params.update()

    def image_speed_bound(self, t0: float, t1: float, steps: int = 64) -> float:
        """max f * |corner displacement| / (dt * depth) over sampled times in [t0, t1].

        Uses the 8 corners of each object's rest bounding box (rotation included) and
        the camera at the same times; depth is clamped to the near clip.  A step where
        the box lies wholly outside the view frustum (behind the camera, or beyond one
        image border, at both ends of the step) cannot move anything in the image and
        is skipped.
        """
        sensor = self.desc.sensor
        K, f = sensor.K, sensor.K[0, 0]
        w, h = sensor.film.width, sensor.film.height
        # pinhole-space reasoning, made conservative for a lens: speeds x its largest
        # magnification, frustum test against the frame grown by its reach
        mag, reach = lens_extent(*sensor.distortion, K, w, h)
        # a visible point lies within the frustum's corner angle of the axis: z >= |p| cos
        cos_corner = 1.0 / math.hypot(1.0, reach * corner_radius(K, w, h) / f)
        times = np.linspace(t0, t1, steps + 1)
        bound = 0.0
        for oid, track in self.tracks.items():
            mats = [track.matrix_at(t) for t in times]
            pts = [self.corners[oid] @ m[:3, :3].T + m[:3, 3] for m in mats]
            proj = [project(K, sensor.camera.matrix_at(t), p) for t, p in zip(times, pts)]
            dist = [
                _box_distance(*self.boxes[oid], m, sensor.camera.matrix_at(t)[:3, 3])
                for t, m in zip(times, mats)
            ]
            outside = [
                _outside((uv - K[:2, 2]) / reach + K[:2, 2], z, w, h, sensor.near_clip)
                for uv, z in proj
            ]
            for a in range(steps):
                dt = times[a + 1] - times[a]
                if dt <= 0 or (outside[a] and outside[a + 1]):
                    continue
                move = np.linalg.norm(pts[a + 1] - pts[a], axis=1).max()
                # depth of the box's visible part: over its corners, or (when it straddles
                # the camera plane) from its distance to the camera
                z = max(
                    min(proj[a][1].min(), proj[a + 1][1].min()),
                    sensor.near_clip,
                    cos_corner * min(dist[a], dist[a + 1]),
                )
                bound = max(bound, mag * f * move / (dt * z))
        return bound


def _box_distance(
    lo: np.ndarray, hi: np.ndarray, a0_inv: np.ndarray, m: np.ndarray, point: np.ndarray
) -> float:
    """Lower bound on the distance from ``point`` to the load-time AABB [lo, hi] carried
    by m A0^-1 (an affine map: the closest point in box space, times its least stretch)."""
    rel = m @ a0_inv
    q = np.linalg.solve(rel[:3, :3], point - rel[:3, 3])
    return float(
        np.linalg.svd(rel[:3, :3], compute_uv=False).min() * np.linalg.norm(q - np.clip(q, lo, hi))
    )


def _outside(uv: np.ndarray, z: np.ndarray, w: int, h: int, near: float) -> bool:
    """True when a convex point set (a box's corners) cannot touch the image."""
    if np.all(z < near):
        return True
    if np.any(z < near):
        return False  # straddles the camera plane: may cover any part of the image
    return bool(
        np.all(uv[:, 0] < 0) or np.all(uv[:, 0] > w) or np.all(uv[:, 1] < 0) or np.all(uv[:, 1] > h)
    )
