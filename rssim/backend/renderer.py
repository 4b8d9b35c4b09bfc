"""The rolling-shutter estimator on Mitsuba.

For a pixel on line i the target is the time average of radiance over the line window
``W_i = [s_i, s_i + T]``.  Every pixel draws S time samples stratified over its own
window, ``t = s_i + (s + xi) / S * T`` (xi uniform, independent per pixel and sample), so
there is no line-to-line structure in the noise.  The camera ray is generated at ``t``
by the sensor plugin (exact camera motion).  Moving objects go one of two ways
(``object_motion``):

* ``exact`` (the default when objects move): rssim's path tracer
  (`rssim.backend.path_integrator`) meets every object at each ray's own time
  (`rssim.backend.object_scenes`).  One pass, object error 0.
* ``slices`` (the fallback): Mitsuba's integrator, one wavefront pass per equal time
  slice of the frame's span, objects posed at the slice centre; P slices keep an object
  point within ``object_tolerance_px`` of its exact image position (`ObjectMotion`
  bounds the image speed).

Without moving objects Mitsuba's integrator renders in one pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from ..colour import LUMA
from ..description.scene import SceneDesc, check_object_motion
from ..description.scene_split import moving_emitters
from ..description.timing import STREAMS, sample_times
from ..errors import RssimError, note, warn
from ..wall_time import stage
from .loading import load_mitsuba_scene
from .object_motion import ObjectMotion, ParameterObjectMotion
from .object_scenes import ObjectScenes
from .path_integrator import PathIntegrator
from .rolling_shutter import RollingShutterSensor
from .sampling import (
    BLOCK,
    CHUNK,
    TimeSlices,
    jit_float,
    multijitter_count,
    seed32,
    wavefronts,
)

#: accumulated per pixel: R, G, B and the valid-sample count (alpha), then with AOVs the
#: albedo (3) and shading normal (3) of Mitsuba's aov integrator
CHANNELS = 4
AOV_CHANNELS = 11  # + albedo, normal and the squared luminance (the estimate's variance)
AOVS = "al:albedo,nn:sh_normal"  # its outputs: img.RGBA, al.RGB, nn.XYZ


@dataclass
class StreamResult:
    """One rendered stream of one frame.

    image: (H_crop, W_crop, 3) float32, linear RGB radiance (time average over each
    line's window).  passes: number of time slices.  object_error_px: bound on the image
    distance between an object point's rendered and exact position (0 without objects).
    alpha: (H_crop, W_crop) float32, the share of samples the integrator calls valid
    (Mitsuba's film alpha: 1 everywhere under an environment emitter).
    albedo, normal: (H_crop, W_crop, 3) float32 when the renderer was asked for AOVs: the
    first hit's diffuse albedo and world shading normal (0 on misses), averaged over the
    same samples as the radiance -- so over each line's own window, like the image.
    """

    image: np.ndarray
    passes: int
    object_error_px: float
    alpha: np.ndarray | None = None
    albedo: np.ndarray | None = None
    normal: np.ndarray | None = None
    #: (H_crop, W_crop) float32 with AOVs: the variance of each pixel's luminance estimate
    variance: np.ndarray | None = None


class Renderer:
    """Loads a SceneDesc into Mitsuba (variant already set) and renders streams;
    ``method`` is how objects move: ``exact``, ``slices`` or ``still`` (none moves)."""

    def __init__(
        self,
        desc: SceneDesc,
        object_tolerance_px: float = 0.25,
        max_passes: int = 512,
        aovs: bool = False,
        object_motion: str = "auto",
    ):
        if not mi.variant().endswith("_rgb"):
            raise RssimError(f"variant {mi.variant()} is not an RGB variant")
        if not object_tolerance_px > 0:  # NaN too
            raise RssimError(f"--object-tolerance-px must be positive, got {object_tolerance_px}")
        self.desc = desc
        self.tolerance = object_tolerance_px
        self.max_passes = max_passes
        self.aovs = aovs
        self.channels = AOV_CHANNELS if aovs else CHANNELS
        self.method = self._object_method(object_motion)
        self.scenes: ObjectScenes | None = None
        self.tracer: PathIntegrator | None = None
        if self.method == "exact":
            self.scenes = ObjectScenes(desc)
            why = self.scenes.refused_by_optix() if mi.variant().startswith("cuda") else None
            if why is not None:
                self.method = self._fall_back(why)
                self.scenes = None
        # the exact path renders from the static part, which holds the sensor
        self.scene = self.scenes.static if self.scenes is not None else load_mitsuba_scene(desc)
        sensor = self.scene.sensors()[0]
        if not isinstance(sensor, RollingShutterSensor):
            raise RssimError(f"{desc.path}: the first sensor did not load as rolling_shutter")
        sensor.set_motion(desc.sensor.camera)
        self.sensor = sensor
        self.motion: ObjectMotion = ObjectMotion()  # exact and still scenes: nothing to pose
        if self.scenes is not None:
            self.tracer = PathIntegrator(self.scenes, desc.integrator, guides=aovs)
        else:
            # Mitsuba's default when the scene names none: a path tracer.
            self.integrator = self.scene.integrator() or mi.load_dict({"type": "path"})
            if aovs:  # Mitsuba's aov integrator wraps the scene's: same radiance, plus the features
                self.integrator = mi.load_dict(
                    {"type": "aov", "aovs": AOVS, "img": self.integrator}
                )
            if self.method == "slices":
                self.motion = ParameterObjectMotion(self.scene, desc)
        # the time-slice path traces samples of many pixels mixed: they stay independent
        self.sampler = mi.load_dict({"type": "independent"})
        self._pixel_samplers: dict[int, mi.Sampler] = {}
        film = desc.sensor.film
        (ox, oy), (cw, ch) = film.crop_offset, film.crop_size
        ys, xs = np.mgrid[oy : oy + ch, ox : ox + cw]
        self.px = xs.ravel().astype(np.float32)
        self.py = ys.ravel().astype(np.float32)
        if dr.is_jit_v(mi.Float):
            self.px_jit, self.py_jit = jit_float(self.px), jit_float(self.py)
        self.pixel_line = desc.sensor.timing.line_of_pixel(xs.ravel(), ys.ravel())
        self.shape = (ch, cw)

    def _object_method(self, requested: str) -> str:
        """The method for ``requested``; what cannot be met falls back with a warning."""
        check_object_motion(requested)
        moving = bool(self.desc.objects)
        if requested == "slices" or (requested == "auto" and not moving):
            return "slices" if moving else "still"
        why = None
        if not dr.is_jit_v(mi.Float):
            why = f"variant {mi.variant()} has no JIT kernels"
        elif self.desc.integrator.type != "path":
            why = f"{self.desc.integrator.where} is not a path integrator"
        if why is not None:
            return self._fall_back(why)
        lights = moving_emitters(self.desc)
        if lights and self.desc.integrator.max_depth != 1:
            note(
                f"{self.desc.path}: shape id={lights[0]!r} is a moving emitter: it lights other surfaces "
                f"through BSDF samples only (unbiased, noisier than emitter sampling)"
            )
        return "exact"

    def _fall_back(self, why: str) -> str:
        """The method (with a warning saying ``why``) when exact motion cannot be used."""
        if self.desc.objects:
            warn(
                f"{self.desc.path}: moving objects are rendered by time slices, not exactly: {why}"
            )
            return "slices"
        warn(
            f"{self.desc.path}: rssim's path integrator cannot render this scene ({why}); using Mitsuba's"
        )
        return "still"

    def set_span(self, t0: float, t1: float) -> None:
        """The times the next rays cover (exact motion's swept bounds)."""
        if self.scenes is not None:
            self.scenes.set_span(t0, t1)

    def intersect(self, ray: mi.Ray3f) -> mi.SurfaceInteraction3f:
        """Nearest surfaces along rays (objects as the renderer poses them)."""
        return (
            self.scenes.intersect(ray) if self.scenes is not None else self.scene.ray_intersect(ray)
        )

    def pixel_sampler(self, spp: int) -> mi.Sampler:
        """The scene's sampler type for wavefronts of ``spp`` contiguous samples per pixel
        (each pixel's samples stratified together where the type stratifies)."""
        if spp not in self._pixel_samplers:
            count = spp
            if self.desc.sensor.sampler == "multijitter":
                count = multijitter_count(spp)
            sampler = mi.load_dict({"type": self.desc.sensor.sampler, "sample_count": count})
            sampler.set_samples_per_wavefront(spp)
            self._pixel_samplers[spp] = sampler
        return self._pixel_samplers[spp]

    def _sample(self, sampler: mi.Sampler, ray: mi.Ray3f):
        """(radiance, validity, guides: 6 Floats with AOVs, else []) of camera rays."""
        if self.tracer is not None:
            return self.tracer.sample(sampler, ray)
        spec, valid, aovs = self.integrator.sample(
            self.scene, sampler, mi.RayDifferential3f(ray), None, True
        )
        return spec, valid, aovs[4:10] if self.aovs else []

    def slices(self, t0: float, t1: float) -> TimeSlices:
        """The time slices over [t0, t1] that keep moving objects within the tolerance."""
        if not self.motion.moving or t1 <= t0:
            return TimeSlices(t0, t1, 1, 0.0)
        speed = self.motion.image_speed_bound(t0, t1)
        if speed <= 0:
            return TimeSlices(t0, t1, 1, 0.0)
        passes = max(1, math.ceil(speed * (t1 - t0) / (2 * self.tolerance)))
        if passes > self.max_passes:
            warn(
                f"objects move up to {speed:.0f} px/s: {passes} time slices needed for "
                f"{self.tolerance} px, capped at {self.max_passes}"
            )
            passes = self.max_passes
        return TimeSlices(t0, t1, passes, speed * (t1 - t0) / passes / 2)

    def render(self, stream_name: str, frame: int, spp: int, seed: int) -> StreamResult:
        """Render one stream of frame ``frame`` with ``spp`` samples per pixel."""
        stream = STREAMS[stream_name]
        timing = self.desc.sensor.timing
        start, _ = timing.windows(stream, frame)
        exposure = timing.exposure_of(stream)
        pix_start = start[self.pixel_line]
        t0, t1 = float(pix_start.min()), float(pix_start.max() + exposure)
        for oid, track in [("camera", self.desc.sensor.camera), *self.desc.objects.items()]:
            if not track.covers(t0, t1):
                warn(
                    f"{self.desc.path}: exposure windows leave the keyframe span of {oid}, "
                    f"whose pose is held there (e.g. frame {frame}, {stream_name}, "
                    f"{t0:.4f} to {t1:.4f} s)"
                )
        slices = self.slices(t0, t1)
        self.set_span(t0, t1)
        passes, err = slices.count, slices.error_px
        sidx = list(STREAMS).index(stream_name)
        if not dr.is_jit_v(mi.Float):
            image, alpha = self._render_scalar(stream_name, sidx, frame, spp, seed, slices)
            return StreamResult(image, passes, err, alpha)
        if passes == 1:
            if self.motion.moving:
                self.motion.pose_at(slices.centre(0))
            return StreamResult(
                passes=passes,
                object_error_px=err,
                **self._render_one_pass(pix_start, exposure, spp, (seed, frame, sidx)),
            )
        rng = np.random.default_rng(np.random.SeedSequence([seed, frame, sidx]))
        npix = len(pix_start)
        acc = np.zeros((self.channels, npix), dtype=np.float64)
        per_block = max(1, min(spp, BLOCK // npix))
        for b, s0 in enumerate(range(0, spp, per_block)):
            ns = min(per_block, spp - s0)
            times = sample_times(
                pix_start[:, None], exposure, np.arange(s0, s0 + ns), rng.random((npix, ns)), spp
            )  # (npix, ns), seconds
            slot = slices.slot(times).ravel()
            order = np.argsort(slot, kind="stable")
            bounds = np.concatenate([[0], np.cumsum(np.bincount(slot, minlength=passes))])
            for j in range(passes):
                sel = order[bounds[j] : bounds[j + 1]]
                if len(sel) == 0:
                    continue
                if self.motion.moving:
                    self.motion.pose_at(slices.centre(j))
                self._splat(acc, sel // ns, times.ravel()[sel], rng, (seed, frame, sidx, b, j))
        return StreamResult(passes=passes, object_error_px=err, **self._pixels(acc, spp))

    def _sample_rows(self, spec, valid, guides) -> list:
        """Per-sample values summed per pixel: RGB, validity and, with AOVs, albedo,
        normal and squared luminance (CHANNELS / AOV_CHANNELS rows)."""
        rgb = [*dr.select(valid, spec, 0.0)]
        rows = [*rgb, mi.Float(valid)]
        if self.aovs:
            y = LUMA[0] * rgb[0] + LUMA[1] * rgb[1] + LUMA[2] * rgb[2]
            rows += [*guides, y * y]
        return rows

    def _pixels(self, acc: np.ndarray, spp: int) -> dict:
        """(channels, npix) per-pixel sums of whole crop lines -> StreamResult's image,
        alpha (and AOV) fields, (npix / W_crop, W_crop, ...)."""
        mean = (acc / spp).astype(np.float32)
        shape = (acc.shape[1] // self.shape[1], self.shape[1])
        image = lambda rows: mean[rows].T.reshape(*shape, 3)  # noqa: E731
        out = {"image": image(slice(0, 3)), "alpha": mean[3].reshape(shape)}
        if self.aovs:
            y = np.tensordot(LUMA, acc[:3] / spp, 1)
            # of the pixel mean; stratified samples (multijitter) make it an upper bound
            var = np.maximum(acc[10] / spp - y * y, 0.0) / max(spp - 1, 1)
            out.update(
                albedo=image(slice(4, 7)),
                normal=image(slice(7, 10)),
                variance=var.astype(np.float32).reshape(shape),
            )
        return out

    def _render_one_pass(
        self,
        pix_start: np.ndarray,
        exposure: float,
        spp: int,
        seed_parts,
        lines: tuple[int, int] | None = None,
    ) -> dict:
        """Single time slice: everything per sample happens inside the kernel.

        Samples of a pixel are contiguous, ``t = start + (s + xi) / spp * exposure``, and
        ``dr.block_sum`` adds them per pixel (deterministic, no atomics).  Every pass of a
        render job has the same pixels, so the frame goes in the fewest launches of one
        size (`wavefronts`): one kernel, traced as few times as possible.  ``lines``
        (y0, y1): only the crop's image rows y0..y1-1 (pixels are row-major).  Returns
        `_pixels`.
        """
        y0, y1 = lines or (0, self.shape[0])
        first, npix = y0 * self.shape[1], (y1 - y0) * self.shape[1]
        acc = np.zeros((self.channels, npix), dtype=np.float64)
        start = jit_float(pix_start)
        for c, (p0, p1, size) in enumerate(wavefronts(npix, max(1, CHUNK // spp))):
            with stage("trace"):
                rows = self._wavefront(
                    start, exposure, spp, seed32(*seed_parts, c), first + p0, first + p1, size
                )
            with stage("kernel"):
                dr.eval(*rows)  # one kernel for the channels, then the per-pixel sums
                for row, value in enumerate(rows):
                    sums = np.array(dr.block_sum(value, spp), dtype=np.float64)
                    acc[row, p0:p1] += sums[: p1 - p0]
        return self._pixels(acc, spp)

    def _wavefront(self, start, exposure: float, spp: int, seed: int, p0: int, p1: int, size: int):
        """The traced (not yet evaluated) sample rows of pixels p0..p1 (padded to ``size``)."""
        n = size * spp
        sampler = self.pixel_sampler(spp)
        sampler.seed(dr.opaque(mi.UInt32, seed), n)
        idx = dr.arange(mi.UInt32, n)
        local = idx // spp
        pixel = dr.minimum(local, dr.opaque(mi.UInt32, p1 - p0 - 1)) + dr.opaque(mi.UInt32, p0)
        jitter = sampler.next_2d()
        xi = sampler.next_1d()
        aperture = sampler.next_2d() if self.sensor.thin_lens else None  # pinholes: as ever
        t = sample_times(
            dr.gather(mi.Float, start, pixel),
            dr.opaque(mi.Float, exposure),
            mi.Float(idx - local * spp),
            xi,
            spp,
        )
        pos = mi.Point2f(
            dr.gather(mi.Float, self.px_jit, pixel) + jitter.x,
            dr.gather(mi.Float, self.py_jit, pixel) + jitter.y,
        )
        return self._sample_rows(*self._sample(sampler, self.sensor.ray_at(pos, t, aperture)))

    def _render_scalar(
        self, stream_name, sidx, frame, spp, seed, slices: TimeSlices
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """scalar_rgb: one plain ``mi.render`` per time slice, every pixel at ``spp``,
        the sensor weighting each ray by its window's overlap with the slice.

        Costs passes x spp samples per pixel (the wavefront path traces only the samples
        inside each slice); it exists so that machines without LLVM still render.
        """
        self.sensor.set_stream(STREAMS[stream_name], frame)
        total: np.ndarray | float = 0.0
        for j in range(slices.count):
            if self.motion.moving:
                self.motion.pose_at(slices.centre(j))
            if slices.count > 1:
                self.sensor.set_slice(*slices.bounds(j))
            img = np.array(
                mi.render(
                    self.scene, sensor=self.sensor, spp=spp, seed=seed32(seed, frame, sidx, j)
                ),
                dtype=np.float64,
            )
            total = total + (img[..., :3] if img.shape[-1] >= 3 else np.repeat(img[..., :1], 3, -1))
        self.sensor.set_slice()
        return np.asarray(total, dtype=np.float32), None

    def render_instant(
        self, time: float, spp: int, seed: int, lines: tuple[int, int] | None = None
    ) -> StreamResult:
        """A global-shutter image of one instant: camera and objects at ``time``.

        The building block of frame-averaging and row-copy baselines (sub-frames of a
        high-speed GS video): a StreamResult (image (H_crop, W_crop, 3) float32 linear
        RGB, alpha and -- with AOVs -- the guides), one pass, no object error.  ``lines``
        (y0, y1): only the crop's image rows y0..y1-1, (y1 - y0, W_crop, ...) fields (a
        row copy needs only the rows it copies).
        """
        if self.motion.moving:
            self.motion.pose_at(time)
        self.set_span(time, time)
        instant = int(round(time * 1e9)) & 0xFFFFFFFF  # ns: each instant its own samples
        # the one-pass kernel of a stream, every pixel's window shrunk to the instant
        return StreamResult(
            passes=1,
            object_error_px=0.0,
            **self._render_one_pass(
                np.full(len(self.px), time), 0.0, spp, (seed, instant, 0x5EED), lines
            ),
        )

    def _splat(
        self,
        acc: np.ndarray,
        pix: np.ndarray,
        times: np.ndarray,
        rng: np.random.Generator,
        seed_parts: tuple,
    ) -> None:
        """Trace one sample in each listed pixel (uniform within it) at ``times`` and add
        radiance, validity and AOVs into ``acc`` (channels, npix).  pix, times: (n,)."""
        npix = acc.shape[1]
        jitter = rng.random((2, len(pix)), dtype=np.float32)
        for c, (c0, c1, size) in enumerate(wavefronts(len(pix))):
            part = np.resize(np.arange(c0, c1), size)  # pad by repeating; extras dropped
            p = pix[part]
            rgb = self._trace(
                self.px[p] + jitter[0, part],
                self.py[p] + jitter[1, part],
                times[part],
                seed32(*seed_parts, c),
            )
            n = c1 - c0
            for ch in range(acc.shape[0]):
                acc[ch] += np.bincount(p[:n], weights=rgb[ch, :n], minlength=npix)

    def _trace(self, x: np.ndarray, y: np.ndarray, t: np.ndarray, seed: int) -> np.ndarray:
        """Radiance, validity (1/0) and AOVs of rays through pixels (x, y) at times t:
        (channels, n) float64."""
        n = len(x)
        self.sampler.seed(dr.opaque(mi.UInt32, seed), n)  # opaque: no recompile per seed
        aperture = self.sampler.next_2d() if self.sensor.thin_lens else None
        ray = self.sensor.ray_at(mi.Point2f(jit_float(x), jit_float(y)), jit_float(t), aperture)
        rows = self._sample_rows(*self._sample(self.sampler, ray))
        return np.stack([np.array(r, dtype=np.float64) for r in rows])
