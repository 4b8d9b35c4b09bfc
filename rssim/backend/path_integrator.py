"""rssim's unidirectional path tracer over `ObjectScenes` (moving objects exact per ray).

The estimator is Mitsuba 3's ``path``: BSDF sampling and emitter sampling (next event
estimation) combined by the power heuristic, Russian roulette from ``rr_depth``, paths
up to ``max_depth`` vertices, ``hide_emitters``.  It uses Mitsuba's own BSDFs, textures
and emitters (the static scene's); only the ray queries differ -- `ObjectScenes` meets
every moving object at the ray's own time, camera rays, bounces and shadow rays alike.
A moving area light is seen, and lights other surfaces through BSDF samples (MIS weight
1 there: emitter sampling draws the static scene's emitters only).
The whole path is one symbolic drjit loop, traced into one kernel with the camera rays.

On scenes without moving objects it computes what ``path`` computes (tested against it,
`tests/test_exact_motion.py`), so either may render a static scene.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from ..description.scene import IntegratorDesc
from .object_scenes import ObjectScenes

#: Most emitter surfaces a camera ray passes through when ``hide_emitters`` is set.
HIDDEN_LAYERS = 8


def mis_weight(a, b):
    """Power heuristic (beta 2) of strategy ``a`` against ``b``; 0 where undefined."""
    a2, b2 = dr.square(a), dr.square(b)
    w = a2 / (a2 + b2)
    return dr.select(dr.isfinite(w), w, 0.0)


class PathIntegrator:
    """Samples radiance along camera rays; the options of Mitsuba's ``path``, read from the
    scene's ``<integrator type="path">`` (`rssim.description.scene.IntegratorDesc`):

    .. list-table::
       :header-rows: 1

       * - Parameter
         - Type
         - Default
         - Description
       * - max_depth
         - integer
         - -1
         - Longest path in vertices (-1: unbounded; 1: emitters seen directly only).
       * - rr_depth
         - integer
         - 5
         - Depth from which Russian roulette may end a path.
       * - hide_emitters
         - boolean
         - false
         - Camera rays pass through emitters and see no environment (alpha 0 there).

    ``guides``: also return the first hit's diffuse albedo and shading normal (what
    Mitsuba's ``aov`` integrator names ``albedo`` and ``sh_normal``), for the denoiser.
    ``mis``: weight emitter samples by the power heuristic (False only to show, in a test,
    that the estimate is then wrong).
    """

    def __init__(
        self, scenes: ObjectScenes, options: IntegratorDesc, guides: bool = False, mis: bool = True
    ):
        self.scenes = scenes
        self.max_depth = 0xFFFFFFFF if options.max_depth < 0 else options.max_depth
        self.rr_depth = options.rr_depth
        self.hide_emitters = options.hide_emitters
        self.guides = guides
        self.mis = mis
        self.moving_lights = any(
            s.emitter() is not None for o in scenes.objects for s in o.scene.shapes()
        )

    def _shadow_ray(self, si: mi.SurfaceInteraction3f, ds: mi.DirectionSample3f) -> mi.Ray3f:
        """Towards the sampled emitter point; to infinity for environment and directional
        lights (the static scene's bounds, which place their points, exclude the objects)."""
        finite = si.spawn_ray_to(ds.p)
        infinite = si.spawn_ray(ds.d)
        far = mi.has_flag(ds.emitter.flags(), mi.EmitterFlags.Infinite)
        return mi.Ray3f(
            dr.select(far, infinite.o, finite.o),
            dr.select(far, infinite.d, finite.d),
            dr.select(far, infinite.maxt, finite.maxt),
            si.time,
            si.wavelengths,
        )

    @dr.syntax
    def _skip_emitters(
        self, ray: mi.Ray3f, si: mi.SurfaceInteraction3f, active: mi.Bool
    ) -> mi.SurfaceInteraction3f:
        """hide_emitters: camera rays pass through emitting surfaces (as Mitsuba's)."""
        skip = active & si.is_valid() & (si.shape.emitter() != None)  # noqa: E711 (a drjit pointer test)
        layer = mi.UInt32(0)
        while skip & (layer < HIDDEN_LAYERS):
            nxt = self.scenes.intersect(si.spawn_ray(ray.d), skip)
            si[skip] = nxt
            skip &= si.is_valid() & (si.shape.emitter() != None)  # noqa: E711
            layer += 1
        return si

    @dr.syntax
    def sample(self, sampler: mi.Sampler, ray: mi.Ray3f, active=True):
        """Radiance (Spectrum), validity (Bool, Mitsuba's alpha) and the guides (6 Floats:
        albedo RGB, normal XYZ; empty without ``guides``) of each camera ray."""
        scene = self.scenes.static
        ctx = mi.BSDFContext()
        ray = mi.Ray3f(ray)
        active = mi.Bool(active)
        albedo, normal = mi.Color3f(0.0), mi.Vector3f(0.0)

        L = mi.Spectrum(0.0)
        beta = mi.Spectrum(1.0)
        eta = mi.Float(1.0)
        depth = mi.UInt32(0)
        valid = mi.Bool((not self.hide_emitters) and scene.environment() is not None)
        si_prev = dr.zeros(mi.SurfaceInteraction3f)
        pdf_prev = mi.Float(1.0)
        delta_prev = mi.Bool(True)

        while dr.hint(active, label="rssim path"):
            # Camera rays and bounces share this one intersection: with a second one before
            # the loop, drjit 1.5 emits a moving emitter's shape callable twice (LLVM error).
            si = self.scenes.intersect(ray, active, coherent=depth == 0)
            if dr.hint(self.hide_emitters, mode="scalar"):
                si = self._skip_emitters(ray, si, depth == 0)
            bsdf = si.bsdf(ray)
            if dr.hint(self.guides, mode="scalar"):
                first = (depth == 0) & si.is_valid()
                albedo[first] = bsdf.eval_diffuse_reflectance(si, first)
                normal[first] = si.sh_frame.n
            # emission reached by the previous BSDF sample (or seen by the camera)
            ds = mi.DirectionSample3f(scene, si=si, ref=si_prev)
            em_pdf = scene.pdf_emitter_direction(si_prev, ds, ~delta_prev)
            if dr.hint(self.moving_lights, mode="scalar"):  # only BSDF samples reach them
                em_pdf = dr.select(self.scenes.moving_light(si), 0.0, em_pdf)
            weight = mis_weight(pdf_prev, em_pdf)
            seen = pdf_prev > 0
            if dr.hint(self.hide_emitters, mode="scalar"):
                seen &= ~((depth == 0) & ~si.is_valid())
            L += beta * weight * ds.emitter.eval(si, seen)

            active_next = si.is_valid() & (depth + 1 < self.max_depth)

            # next event estimation, the shadow ray at the path's time
            active_em = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
            ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(), False, active_em)
            active_em &= ds.pdf != 0.0
            active_em &= ~self.scenes.occluded(self._shadow_ray(si, ds), active_em)
            value, pdf = bsdf.eval_pdf(ctx, si, si.to_local(ds.d), active_em)
            mis_em = (
                dr.select(ds.delta, 1.0, mis_weight(ds.pdf, pdf)) if self.mis else mi.Float(1.0)
            )
            L += dr.select(active_em, beta * mis_em * value * em_weight, 0.0)

            # BSDF sampling
            bs, bsdf_weight = bsdf.sample(
                ctx, si, sampler.next_1d(), sampler.next_2d(), active_next
            )
            valid |= si.is_valid() & ~mi.has_flag(bs.sampled_type, mi.BSDFFlags.Null)
            ray = si.spawn_ray(si.to_world(bs.wo))
            beta *= bsdf_weight
            eta *= bs.eta
            si_prev = si
            pdf_prev = bs.pdf
            delta_prev = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)

            # Russian roulette
            depth[si.is_valid()] += 1
            beta_max = dr.max(beta)
            rr_prob = dr.minimum(beta_max * dr.square(eta), 0.95)
            rr_active = depth >= self.rr_depth
            beta[rr_active] *= dr.rcp(rr_prob)
            rr_continue = sampler.next_1d() < rr_prob
            active = active_next & (~rr_active | rr_continue) & (beta_max != 0)
        guides = [albedo.x, albedo.y, albedo.z, normal.x, normal.y, normal.z] if self.guides else []
        return L, valid, guides
