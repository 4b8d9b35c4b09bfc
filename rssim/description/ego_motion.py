"""Ego-motion of a camera: handheld, walking, panning and driving, as keyframes (no drjit).

Motion is given relative to a *base pose* and in its axes (Mitsuba camera axes: +z
forward, +y up, +x left): ``pose(t) = base @ T(p(t)) @ R_y(yaw(t)) @ R_x(pitch(t)) @
R_z(roll(t))``.  The procedural street uses a base at the camera's start position with
world axes; ``rssim render --motion`` uses the scene camera's own pose, so a preset moves
any scene's camera along its viewing direction and turns it about its own up axis.

Rotation is the sum of

* a constant pan rate (``pan_rate``, deg/s, about +y),
* *sway*: the swings of a hand-held camera, a walker's head or a car's suspension,
  ``sway`` deg/s rms angular velocity per axis over ``sway_frequency`` Hz -- raised
  where needed so that no axis swings by more than `AXIS_ANGLE_RMS`,
* *tremor*: physiological hand tremor, or a vehicle's vibration, ``tremor`` deg/s rms per
  axis over ``tremor_frequency`` Hz,

both given as angular *velocity*, since that is what a rolling shutter sees (a line's
skew is its image speed times the line time),

and translation of a forward speed (``speed`` m/s along +z), hand drift (``drift`` m/s rms)
and, walking, a gait bob (``bob`` m at the step rate, with a lateral sway at half of it).
Each oscillation is a sum of a few sinusoids with random frequencies and phases from the
given generator, so one seed fixes the track.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import RssimError

EGO_MODES = ("handheld", "walking", "panning", "driving")
#: relative strength of the oscillations on yaw, pitch and roll
AXIS_WEIGHTS = (1.0, 1.0, 0.5)
#: rms angle (deg) a swing may reach on yaw, pitch and roll: a camera stays pointed at the
#: street; a fast swing of a small angle is a quick one (its frequencies are raised)
AXIS_ANGLE_RMS = (20.0, 6.0, 3.0)
#: step length of a walker (m): steps per second = speed / STEP_LENGTH
STEP_LENGTH = 0.75


def rotation_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rotation_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rotation_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass(frozen=True)
class EgoMotion:
    """One camera motion (module docstring).  Angles in degrees, lengths in metres."""

    mode: str = "handheld"
    speed: float = 0.0
    pan_rate: float = 0.0
    yaw: float = 0.0
    pitch: float = 0.0
    sway: float = 30.0
    sway_frequency: tuple[float, float] = (0.3, 2.0)
    tremor: float = 6.0
    tremor_frequency: tuple[float, float] = (6.0, 12.0)
    drift: float = 0.0
    bob: float = 0.0

    def validate(self, where: str = "ego motion") -> EgoMotion:
        if self.mode not in EGO_MODES:
            raise RssimError(
                f"{where}: unknown mode {self.mode!r} (expected {', '.join(EGO_MODES)})"
            )
        for name in ("speed", "pan_rate", "yaw", "pitch", "sway", "tremor", "drift", "bob"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise RssimError(f"{where}: {name} must be a finite number, got {v!r}")
        for name in ("sway", "tremor", "drift", "bob"):
            if getattr(self, name) < 0:
                raise RssimError(f"{where}: {name} must be >= 0, got {getattr(self, name)}")
        for name in ("sway_frequency", "tremor_frequency"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi < 1e4:
                raise RssimError(f"{where}: {name} must be [low, high] Hz with 0 < low <= high")
        return self


#: what ``--motion`` presets start from: the middle of the generator's default ranges
PRESETS = {
    "handheld": EgoMotion("handheld", sway=60.0, tremor=10.0, drift=0.05),
    "walking": EgoMotion("walking", speed=1.4, sway=40.0, tremor=10.0, bob=0.03),
    "panning": EgoMotion("panning", pan_rate=120.0, sway=20.0, tremor=8.0, drift=0.03),
    "driving": EgoMotion(
        "driving",
        speed=12.0,
        sway=10.0,
        sway_frequency=(0.5, 2.0),
        tremor=15.0,
        tremor_frequency=(8.0, 20.0),
    ),
}


def preset(mode: str, where: str = "--motion", **overrides) -> EgoMotion:
    if mode not in PRESETS:
        raise RssimError(f"{where}: unknown preset {mode!r} (expected {', '.join(EGO_MODES)})")
    fields = {f.name for f in dataclasses.fields(EgoMotion)} - {"mode"}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise RssimError(
            f"{where}: unknown key {unknown[0]!r} (expected preset, seed or {', '.join(sorted(fields))})"
        )
    values: dict = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    return dataclasses.replace(PRESETS[mode], **values).validate(where)


class Oscillation:
    """A sum of ``n`` sinusoids with frequencies log-uniform in ``band`` Hz and random
    phases, scaled to an rms of ``rms`` (of the value, or with ``velocity`` of its time
    derivative).  ``max_value_rms``: with ``velocity``, all frequencies are multiplied by
    the factor that brings the value's rms down to it, keeping the velocity's."""

    def __init__(
        self,
        rng: np.random.Generator,
        rms: float,
        band: tuple[float, float],
        n: int = 4,
        velocity: bool = False,
        max_value_rms: float | None = None,
    ):
        self.f = np.exp(rng.uniform(math.log(band[0]), math.log(band[1]), n))
        self.phase = rng.uniform(0, 2 * math.pi, n)
        weights = rng.dirichlet(np.ones(n))
        gain = 2 * math.pi * self.f if velocity else np.ones(n)
        # sum_i (a_i g_i)^2 / 2 = rms^2, split by the weights
        self.a = np.sqrt(2 * weights) * rms / gain
        if velocity and max_value_rms is not None and self.value_rms() > max_value_rms:
            k = self.value_rms() / max_value_rms
            self.f, self.a = self.f * k, self.a / k

    def value_rms(self) -> float:
        return math.sqrt(float((self.a**2).sum()) / 2)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)[..., None]
        return (self.a * np.sin(2 * math.pi * self.f * t + self.phase)).sum(-1)


def ego_poses(
    motion: EgoMotion,
    base: np.ndarray,
    times: np.ndarray,
    rng: np.random.Generator,
    t_ref: float = 0.0,
) -> np.ndarray:
    """(K, 4, 4) camera-to-world poses at ``times`` (s); ``t_ref``: the time at which the
    constant-rate parts (pan, forward motion) are zero, e.g. the middle of a sequence."""
    times = np.asarray(times, dtype=np.float64)
    rad = math.radians
    sway = [
        Oscillation(
            rng, rad(motion.sway) * w, motion.sway_frequency, velocity=True, max_value_rms=rad(cap)
        )
        for w, cap in zip(AXIS_WEIGHTS, AXIS_ANGLE_RMS)
    ]
    tremor = [
        Oscillation(rng, rad(motion.tremor) * w, motion.tremor_frequency, velocity=True)
        for w in AXIS_WEIGHTS
    ]
    drift = [Oscillation(rng, motion.drift, (0.2, 1.0), velocity=True) for _ in range(3)]
    rel = times - t_ref
    angles = [sway[a](times) + tremor[a](times) for a in range(3)]
    yaw = rad(motion.yaw) + rad(motion.pan_rate) * rel + angles[0]
    pitch = rad(motion.pitch) + angles[1]
    roll = angles[2]
    pos = np.stack([d(times) for d in drift], -1)
    pos[:, 2] += motion.speed * rel
    if motion.bob > 0:
        step = max(motion.speed, 0.5) / STEP_LENGTH  # steps per second
        pos[:, 1] += motion.bob * np.abs(np.sin(math.pi * step * times))
        pos[:, 0] += 0.5 * motion.bob * np.sin(math.pi * step * times)
    out = np.empty((len(times), 4, 4))
    for i in range(len(times)):
        local = np.eye(4)
        local[:3, :3] = rotation_y(yaw[i]) @ rotation_x(pitch[i]) @ rotation_z(roll[i])
        local[:3, 3] = pos[i]
        out[i] = base @ local
    return out


def summary(motion: EgoMotion) -> dict:
    """The motion's parameters for meta.json (rounded)."""
    return {
        k: (
            round(v, 4)
            if isinstance(v, float)
            else [round(x, 4) for x in v]
            if isinstance(v, tuple)
            else v
        )
        for k, v in dataclasses.asdict(motion).items()
    }
