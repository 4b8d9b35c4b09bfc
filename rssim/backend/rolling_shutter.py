"""The ``rolling_shutter`` Mitsuba sensor plugin.

Import this module only after a variant is set (`rssim.variant.select_variant`): the
class derives from the variant's ``mi.Sensor``.  `register()` registers it explicitly.
"""

from __future__ import annotations

import textwrap

import drjit as dr
import mitsuba as mi
import numpy as np

from ..description.camera import undistortion_factor
from ..description.motion import Track
from ..description.sensor_params import SENSOR_PARAMS, resolve_sensor, rst_table
from ..description.timing import STREAMS, StreamSpec, line_index, sample_times
from .keyframes import JitTrack


class RollingShutterSensor(mi.Sensor):
    __doc__ = (
        r"""Rolling-shutter pinhole camera with per-ray time and per-ray camera motion.

    Line i (0-based, in output-image coordinates along the scan) of frame k is exposed
    over ``[c_i - T/2, c_i + T/2]`` with ``c_i = k/frame_rate + (i - (M-1)/2) * line_time``.
    Each ray gets a continuous time inside its own line's window, and the camera pose is
    evaluated at that time (keyframes set by rssim from ``<animation name="to_world">``).
    Parameters (`rssim.description.sensor_params`, their single home):

"""
        + textwrap.indent(rst_table(), "    ")
        + r"""

    Besides these: ``to_world`` (camera-to-world, Mitsuba axes: +z forward, +y up, +x left;
    an ``<animation name="to_world">`` in rssim scenes), ``film`` (size and crop; the pixel
    filter is always a box, as a wider filter would mix line times) and ``sampler``.

    Used from plain ``mi.render`` the time sample ``u`` in [0, 1) is mapped into the
    ray's line window (optionally cut to a time slice, `set_slice`), so camera motion and
    RS timing are exact; object motion needs rssim's renderer (released Mitsuba ignores
    ``ray.time`` for geometry).
    """
    )

    def __init__(self, props: mi.Properties):
        # The render loop passes time = shutter_open + u * (shutter_close - shutter_open):
        # with [0, 1] the sensor receives the uniform sample u and maps it itself.
        props["shutter_open"] = 0.0
        props["shutter_close"] = 1.0
        super().__init__(props)
        size = self.film().size()
        self.width, self.height = int(size[0]), int(size[1])
        offset, crop = self.film().crop_offset(), self.film().crop_size()
        self.crop_offset = (int(offset[0]), int(offset[1]))
        self.crop_size = (int(crop[0]), int(crop[1]))
        values = {p.name: props.get(p.name) for p in SENSOR_PARAMS if p.name in props}
        resolved = resolve_sensor(values, self.width, self.height, where="rolling_shutter sensor")
        self.timing, self.K = resolved.timing, resolved.K
        self.k1, self.k2 = resolved.distortion
        self.near_clip, self.far_clip = resolved.near_clip, resolved.far_clip
        self.aperture_radius, self.focus_distance = (
            resolved.aperture_radius,
            resolved.focus_distance,
        )
        self.m_needs_sample_3 = self.thin_lens  # mi.render then draws aperture samples
        m = np.array(self.world_transform().matrix, dtype=np.float64).reshape(4, 4)
        self.set_motion(Track.static(m))
        self.set_stream(STREAMS["rs_blur"], 0)

    # ---- configuration set by rssim ---------------------------------------------
    def set_motion(self, track: Track) -> None:
        """Camera keyframes: evaluated per ray (lerp translation, slerp rotation)."""
        self.track = track
        if dr.is_jit_v(mi.Float):  # scalar variants evaluate the Track in Python
            self.keys = JitTrack(track)

    def set_stream(self, stream: StreamSpec, frame: int) -> None:
        """Which stream and frame `sample_ray` maps its time sample into."""
        t = self.timing
        centres = t.window_centres(stream, frame)
        self.t_line0 = _param(float(centres[0]))
        self.t_step = _param(t.line_time if stream.rolling else 0.0)
        self.t_exposure = _param(t.exposure_of(stream))
        self.set_slice()

    def set_slice(self, lo: float = -1e30, hi: float = 1e30) -> None:
        """Restrict `sample_ray`'s times to [lo, hi] (a time slice of a multi-pass render).

        A ray's time is then uniform over its line window intersected with the slice and
        its weight is that intersection's share of the exposure (0 outside), so the sum of
        the passes over a partition of time is the full-window estimate.
        """
        self.slice_lo, self.slice_hi = _param(lo), _param(hi)

    # ---- per-ray maths -------------------------------------------------------------
    def camera_at(self, time: mi.Float):
        """Camera rotation (Matrix3f, Mitsuba axes) and position (Point3f) at ``time``."""
        if not dr.is_jit_v(mi.Float):
            m = self.track.matrix_at(float(time))
            return mi.Matrix3f(m[:3, :3].tolist()), mi.Point3f(*m[:3, 3].tolist())
        rot, pos, _ = self.keys.pose(time)
        return rot, pos

    @property
    def thin_lens(self) -> bool:
        """True when rays start on an aperture disk (depth of field), not at a pinhole."""
        return self.aperture_radius > 0.0

    def ray_at(
        self, pixel: mi.Point2f, time: mi.Float, aperture: mi.Point2f | None = None
    ) -> mi.Ray3f:
        """Primary ray through full-film pixel coordinates ``pixel`` at absolute ``time``.

        With a thin lens, ``aperture`` (a uniform sample of [0, 1)^2; None: the lens
        centre, the chief ray the ground truth uses) picks the ray's point on the aperture
        disk, aimed at the pinhole ray's point on the plane z = focus_distance (as
        Mitsuba's thinlens).
        """
        fx, cx, cy = float(self.K[0, 0]), float(self.K[0, 2]), float(self.K[1, 2])
        x, y = (pixel.x - cx) / fx, (pixel.y - cy) / fx  # distorted normalised coordinates
        if self.k1 != 0.0 or self.k2 != 0.0:  # the lens: back to the pinhole ray
            s = undistortion_factor(x * x + y * y, self.k1, self.k2)
            x, y = x * s, y * s
        local = mi.Vector3f(-x, -y, 1.0)  # Mitsuba camera axes: +x left, +y up
        lens = None
        if self.thin_lens and aperture is not None:
            disk = self.aperture_radius * mi.warp.square_to_uniform_disk_concentric(aperture)
            lens = mi.Point3f(disk.x, disk.y, 0.0)
            local = local * self.focus_distance - mi.Vector3f(lens)
        local = dr.normalize(local)
        rot, origin = self.camera_at(time)
        if self.thin_lens and aperture is not None:
            origin = origin + rot @ mi.Vector3f(lens)
        d = rot @ local
        inv_z = dr.rcp(local.z)
        near_t, far_t = self.near_clip * inv_z, self.far_clip * inv_z
        return mi.Ray3f(origin + d * near_t, d, far_t - near_t, time, mi.Color0f())

    def line_index(self, pixel: mi.Point2f) -> mi.Float:
        return line_index(
            pixel.x, pixel.y, self.timing.readout_direction, self.width, self.height, floor=dr.floor
        )

    # ---- mi.Sensor interface -------------------------------------------------------
    def sample_ray(self, time, sample1, sample2, sample3, active=True):
        pixel = mi.Point2f(
            self.crop_offset[0] + sample2.x * self.crop_size[0],
            self.crop_offset[1] + sample2.y * self.crop_size[1],
        )
        centre = self.t_line0 + self.line_index(pixel) * self.t_step
        lo = dr.maximum(centre - 0.5 * self.t_exposure, self.slice_lo)
        hi = dr.minimum(centre + 0.5 * self.t_exposure, self.slice_hi)
        width = dr.maximum(hi - lo, 0.0)
        # mi.render gives one uniform sample per ray: a single stratum of the clipped window
        return self.ray_at(pixel, sample_times(lo, width, 0.0, time, 1), sample3), mi.Spectrum(
            width / self.t_exposure
        )

    def sample_ray_differential(self, time, sample1, sample2, sample3, active=True):
        ray, weight = self.sample_ray(time, sample1, sample2, sample3, active)
        return mi.RayDifferential3f(ray), weight

    def to_string(self):
        t = self.timing
        return (
            f"RollingShutterSensor[{self.width}x{self.height}, {t.readout_direction}, "
            f"line_time={t.line_time:g}, exposure={t.exposure_time:g}]"
        )


def _param(value: float):
    """An opaque JIT scalar (changing it must not recompile kernels), or a float."""
    return dr.opaque(mi.Float, value) if dr.is_jit_v(mi.Float) else float(value)


def register() -> None:
    """Register ``rolling_shutter`` with Mitsuba (call after the variant is set)."""
    mi.register_sensor("rolling_shutter", lambda props: RollingShutterSensor(props))
