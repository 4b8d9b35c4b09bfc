"""Exact rigid object motion in one pass: every ray meets each moving object at its own time.

Released Mitsuba ignores ``ray.time`` for geometry, so rssim loads the scene as a
*static* `mi.Scene` (everything that does not move, every emitter, the sensor) and one
small scene per moving object -- the shapes that share one keyframe track, as the parts
of a generated car do (`rssim.description.scene_split`).  An object's scene holds its
shapes as loaded, at their first keyframe
pose A0.  A ray at time t is carried into it by ``(M(t) A0^-1)^-1`` (M lerped/slerped per
ray, `JitTrack`), after a slab test against the object's *swept bound* (a world box holding
the object over the whole time span of the stream's frame) has culled it; the nearest hit
over the static scene and the objects wins, and its interaction -- position, normals,
shading frame, derivatives, wi -- is carried back to world space.  Shadow rays test the
objects the same way at their own time, so a shadow moves with its caster.

Nothing is posed between passes and nothing is approximated: the object error is 0 by
construction.  A moving area emitter is seen and reached by BSDF samples at the ray's
time; emitter sampling knows only the static scene's emitters (`moving_light`).
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from ..description.motion import Track
from ..description.scene import SceneDesc
from ..description.scene_split import object_groups, object_xml, static_xml
from ..errors import RssimError
from .keyframes import JitTrack
from .loading import load_mitsuba_scene


def _opaque3(v) -> mi.Point3f:
    """A Point3f whose value can change without recompiling kernels."""
    return mi.Point3f(*[dr.opaque(mi.Float, float(x)) for x in v])


def _opaque_matrix(m: np.ndarray) -> mi.Matrix3f:
    mat = mi.Matrix3f(np.asarray(m, dtype=np.float64)[:3, :3].tolist())
    dr.make_opaque(mat)
    return mat


@dataclass
class MovingObject:
    """One rigid object: its shapes' scene at load pose and its track."""

    ids: tuple[str, ...]
    track: Track
    scene: mi.Scene
    keys: JitTrack
    #: corners (8, 3) of the shapes' load-time box in the object's frame (A0^-1 applied)
    corners: np.ndarray
    #: True when the stretch never changes, so M(t) A0^-1 is a rotation plus translation
    rigid: bool
    a0_rot: mi.Matrix3f = None  # R0^T (rigid) or A0^-1's linear part
    a0_t: mi.Point3f = None  # A0's translation (rigid) or A0^-1's
    lo: mi.Point3f = None  # swept bound, world
    hi: mi.Point3f = None

    def relative(self, time: mi.Float):
        """Per lane: F (Matrix3f), c (Vector3f) with world = F x_load + c at ``time``."""
        rot, trans, stretch = self.keys.pose(time)
        if self.rigid:  # M(t) A0^-1 = R R0^T (x - T0) + T
            f = rot @ self.a0_rot
            return f, mi.Vector3f(trans) - f @ mi.Vector3f(self.a0_t)
        lin = rot @ stretch if stretch is not None else rot
        return lin @ self.a0_rot, lin @ mi.Vector3f(self.a0_t) + mi.Vector3f(trans)

    def local_ray(self, ray: mi.Ray3f):
        """(ray in the object's load-pose frame, its direction's length there, F, c)."""
        f, c = self.relative(ray.time)
        inv = f.T if self.rigid else dr.rcp(f)
        d = inv @ ray.d
        scale = dr.norm(d)
        local = mi.Ray3f(
            mi.Point3f(inv @ (mi.Vector3f(ray.o) - c)),
            d / scale,
            ray.maxt * scale,
            ray.time,
            ray.wavelengths,
        )
        return local, scale, f, c

    def culled(self, ray: mi.Ray3f, active) -> mi.Bool:
        """``active`` where the ray's segment meets the swept bound."""
        hit, near, far = mi.BoundingBox3f(self.lo, self.hi).ray_intersect(ray)
        return active & hit & (far >= 0) & (near <= ray.maxt)

    def nearest(self, ray: mi.Ray3f, si: mi.SurfaceInteraction3f) -> mi.SurfaceInteraction3f:
        """``si`` or, where the object at the ray's time is nearer, the object's hit."""
        local, scale, f, c = self.local_ray(ray)
        pi = self.scene.ray_intersect_preliminary(local, coherent=False)
        t = dr.select(pi.is_valid(), pi.t / scale, dr.inf)
        closer = t < si.t
        mine = self.to_world(
            pi.compute_surface_interaction(local, mi.RayFlags.All, closer), ray, t, f, c
        )
        return dr.select(closer, mine, si)

    def blocks(self, ray: mi.Ray3f) -> mi.Bool:
        """True where the object at the ray's time lies on its segment."""
        return self.scene.ray_test(self.local_ray(ray)[0])

    def to_world(
        self, si: mi.SurfaceInteraction3f, ray: mi.Ray3f, t, f, c
    ) -> mi.SurfaceInteraction3f:
        """A load-pose interaction carried to world space at the ray's time."""
        nmat = f if self.rigid else dr.rcp(f).T
        out = mi.SurfaceInteraction3f(si)
        out.t = t
        out.p = mi.Point3f(f @ mi.Vector3f(si.p) + c)
        out.n = dr.normalize(nmat @ si.n)
        n = dr.normalize(nmat @ si.sh_frame.n)
        s = f @ si.sh_frame.s
        s = dr.normalize(s - n * dr.dot(n, s))
        out.sh_frame = mi.Frame3f(s, dr.cross(n, s), n)
        out.dp_du, out.dp_dv = f @ si.dp_du, f @ si.dp_dv
        out.dn_du, out.dn_dv = nmat @ si.dn_du, nmat @ si.dn_dv
        out.wi = out.to_local(-ray.d)
        return out


class ObjectScenes:
    """The static scene plus one scene per moving object, intersected as one.

    ``static`` holds every emitter (emitter queries go there); `intersect` and `occluded`
    are the ray queries of a path tracer.  `set_span` must be called with the time span
    the coming rays cover before tracing (the swept bounds).
    """

    def __init__(self, desc: SceneDesc):
        if not dr.is_jit_v(mi.Float):
            raise RssimError("exact object motion needs a JIT variant (llvm_ad_rgb or cuda_ad_rgb)")
        # no mesh merging: Mitsuba's merge order differs between loads (same seed, other bytes)
        self.static = load_mitsuba_scene(desc, static_xml(desc), optimize=False)
        self.objects: list[MovingObject] = []
        for ids in object_groups(desc):
            scene = load_mitsuba_scene(desc, object_xml(desc, ids), optimize=False)
            parts = [s for s in scene.shapes()]
            found = {s.id() for s in parts}
            if not set(ids) <= found:
                raise RssimError(
                    f"{desc.path}: animated shape id={sorted(set(ids) - found)[0]!r} "
                    f"was not found after loading"
                )
            track = desc.objects[ids[0]]
            lo = np.min([np.array(s.bbox().min, dtype=np.float64) for s in parts], 0)
            hi = np.max([np.array(s.bbox().max, dtype=np.float64) for s in parts], 0)
            a0 = track.matrix_at(track.times[0])
            a0_inv = np.linalg.inv(a0)
            box = np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            stretches = track.keyframe_stretches()
            rigid = bool(np.allclose(stretches, stretches[0], atol=1e-9))
            obj = MovingObject(
                tuple(ids),
                track,
                scene,
                JitTrack(track),
                box @ a0_inv[:3, :3].T + a0_inv[:3, 3],
                rigid,
            )
            if rigid:
                r0 = a0[:3, :3] @ np.linalg.inv(stretches[0])
                obj.a0_rot, obj.a0_t = _opaque_matrix(r0.T), _opaque3(a0[:3, 3])
            else:
                obj.a0_rot, obj.a0_t = _opaque_matrix(a0_inv), _opaque3(a0_inv[:3, 3])
            self.objects.append(obj)
        self.set_span(0.0, 0.0)

    def moving_light(self, si: mi.SurfaceInteraction3f) -> mi.Bool:
        """True where ``si`` lies on a moving emitter (which emitter sampling never picks)."""
        hit = mi.Bool(False)
        for obj in self.objects:
            for shape in obj.scene.shapes():
                if shape.emitter() is not None:
                    hit |= si.shape == mi.ShapePtr(shape)
        return hit

    def refused_by_optix(self) -> str | None:
        """Trace one tiny batch through every scene at once; the reason if that fails."""
        try:
            self.set_span(0.0, 0.0)
            zero = dr.zeros(mi.Float, 4)
            dr.eval(
                self.intersect(
                    mi.Ray3f(mi.Point3f(zero, zero, zero), mi.Vector3f(zero, zero, zero + 1.0))
                ).t
            )
        except Exception as e:  # whatever OptiX or drjit raise
            return f"tracing several scenes in one kernel failed on {mi.variant()}: {str(e).splitlines()[0]}"
        return None

    def object_shapes(self) -> dict[str, list[mi.Shape]]:
        """The shapes each moving id renders with (for ground truth's object ids)."""
        out: dict[str, list[mi.Shape]] = {}
        for obj in self.objects:
            for shape in obj.scene.shapes():
                out.setdefault(shape.id(), []).append(shape)
        return out

    def set_span(self, t0: float, t1: float) -> None:
        """Swept bounds for rays whose times lie in [t0, t1] (seconds)."""
        for obj in self.objects:
            lo, hi = obj.track.swept_box(obj.corners, t0, t1)
            grow = 1e-4 * (1.0 + np.abs(np.concatenate([lo, hi])).max())  # float32 rays and poses
            obj.lo, obj.hi = _opaque3(lo - grow), _opaque3(hi + grow)

    @dr.syntax
    def intersect(self, ray: mi.Ray3f, active=True, coherent=False) -> mi.SurfaceInteraction3f:
        """The nearest surface along ``ray`` with every object at the ray's time (world space).

        Each object's work sits in a symbolic ``if`` on its cull mask: the kernel skips it
        for every SIMD packet in which no ray meets the object's swept bound.
        """
        active = mi.Bool(active)
        si = self.static.ray_intersect(ray, mi.RayFlags.All, coherent=coherent, active=active)
        for obj in self.objects:
            if obj.culled(ray, active):
                si = obj.nearest(ray, si)
        return si

    @dr.syntax
    def occluded(self, ray: mi.Ray3f, active=True) -> mi.Bool:
        """True where anything, objects at the ray's time included, lies on ``ray``'s segment."""
        active = mi.Bool(active)
        hit = self.static.ray_test(ray, active)
        for obj in self.objects:
            if obj.culled(ray, active & ~hit):
                hit = hit | obj.blocks(ray)
        return hit
