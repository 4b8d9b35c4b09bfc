"""Typed configuration of `rssim generate` (TOML, YAML or JSON; unknown keys rejected).

Sections and their defaults (ranges are ``[low, high]``, drawn uniformly per sequence):

    [render]   frames 50, width 640, height 480, frame_rate 15 (fps), exposure_time 0.016,
               gs_exposure_time 0.002, readout_time 0.016 (s), spp 16 (then denoised), sampler
               "multijitter" (each pixel's samples stratified; or "independent"), max_depth 4,
               rr_depth 2 (Russian roulette from the second bounce: unbiased, 5-28 % off
               a pair), fov [60, 80] (degrees, horizontal), lens_k1 [0, 0], lens_k2 [0, 0]
               (radial lens distortion, OpenCV k1 k2, shared by both cameras; e.g. [-0.1, 0] barrel),
               denoise "oidn" (Monte Carlo denoising, rssim.denoise; or "none"),
               object_motion "auto" (moving objects exact per ray; or "exact", "slices")
    [ego]      modes {handheld 1, walking 1, panning 1, driving 1} (weights),
               height [1.2, 1.7] m, driving_speed [8, 20] m/s, walking_speed [1, 2] m/s,
               pan_rate [150, 450] deg/s; rotation as rms angular velocity per axis
               (rssim.description.ego_motion): the swings of a hand-held or walking camera,
               sway [110, 220] deg/s over sway_frequency [0.3, 2] Hz (a third of it while
               panning), a car's suspension [35, 70] deg/s, hand tremor [8, 22] deg/s over
               tremor_frequency [6, 12] Hz, a vehicle's vibration [30, 80] deg/s over
               vibration_frequency [8, 20] Hz; walking bob [0.02, 0.04] m
    [objects]  vehicles [1, 4], pedestrians [1, 5], cyclists [0, 3], spinners [0, 2] (counts),
               vehicle_speed [5, 20] m/s, pedestrian_speed [0.6, 1.8] m/s, cyclist_speed
               [4, 9] m/s,
               turn_rate [0, 20] deg/s, spin_rate [30, 240] deg/s, articulated false
               (true: pedestrians' legs and arms swing with the gait and cyclists' spoked
               wheels roll, each part a moving object of its own, exact; false: they are
               posed once and move with their body, as one object)
    [scenery]  lanes [1, 2] per direction (plus a parking strip), building_width [6, 16] m,
               building_height [6, 30] m, trees [4, 12] (alpha-cut leaf cards), poles
               [3, 8], signs [1, 4], clutter [2, 10], railings [1, 4], fences [0, 3],
               bollard_rows [1, 3], cross_wires [1, 4] (plus cables between poles),
               parked_cars [2, 8], shop_probability 0.5 (a lettered fascia per building),
               leafless_probability 0.3 (of streets whose trees are bare, forking into
               twigs), swaying_trees 0 (how many of the trees nearest ahead of the camera sway
               in the wind, each crown a rigid moving object, exact), wind_sway [0.5, 2]
               deg (their sway about the crown's base; [0, 0]: calm), sway_frequency
               [0.3, 1] Hz
    [lighting] sun_elevation [8, 70] deg, turbidity [2, 6], overcast_probability 0.2,
               cloud_cover [0, 0] (of the sky, a cloud deck 400 m up; opt-in),
               night_probability 0 (night: dim sky, street lamps on AC mains that flicker at
               twice mains_frequency [50, 60] Hz (one drawn), flicker_depth [0.1, 0.8],
               lamp_radiance [20, 60]), hdri_files [] (equirectangular EXR/HDR skies or
               folders of them; Debian's blender-data ships eight CC0 ones), hdri_probability
               0 (of daylight sequences), hdri_scale [1, 1]
    [camera]   the camera pipeline (rssim.dataset.camera_pipeline): ``rs`` and ``gs`` profiles
               (saturation 0.68 each), ``random`` ranges, auto_exposure 0.47 (the rig's
               metering; both fitted to real Fastec-RS pairs' brightness and colourfulness)

The default camera imitates BS-RSCD's beam-splitter rig (15 fps, RS exposure and readout
16 ms, GS exposure 2 ms: readout ratio 0.24, long-exposure blur); a Fastec-RS-like camera
(readout over the whole frame period, no visible blur) is ``configs/generate/
fastec_like.toml``.  `rssim calibrate` reports the RS/GS sharpness ratio that tells the
two apart (real Fastec-RS and Carla-RS pairs: 1.00).

The motion defaults are calibrated to real RS/GS street pairs (docs/calibration.md,
`rssim calibrate`): at 640x480 with the 16 ms readout, the per-frame p95 of the ground
truth |rs_to_gs| has a median of about 17 px and a 95th percentile over frames of about
32 px, the per-frame median displacement a median of about 7 px (48 probe streets;
tests/test_calibrate.py checks the ranges).  Real pairs measure 11-22 px (median 16) and
3-11 px (median 8).  Each dataset's distribution: ``OUT/motion_histogram.png``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from strictconf import ConfigError, build, check_finite, read_mapping

from ..description.ego_motion import EGO_MODES
from ..description.scene import SAMPLERS, check_object_motion
from ..description.timing import (
    DEFAULT_EXPOSURE_TIME,
    DEFAULT_FRAME_RATE,
    DEFAULT_GS_EXPOSURE_TIME,
    DEFAULT_READOUT_TIME,
)
from ..errors import RssimError

Range = tuple[float, float]
#: [render] integers and their bounds (a width of 4 px fails after rendering; an rr_depth of
#: 1e20 fails in Mitsuba after the assets are written)
RENDER_INTS = (
    ("frames", 1, 100_000),
    ("width", 16, 16_384),
    ("height", 16, 16_384),
    ("spp", 1, 1 << 16),
    ("max_depth", 1, 1024),
    ("rr_depth", 1, 1024),
)
#: the most of any one kind of thing in a street (10^8 trees ran with no output)
MAX_COUNT = 200
COUNTS = {
    "objects": ("vehicles", "pedestrians", "cyclists", "spinners"),
    "scenery": (
        "lanes",
        "trees",
        "poles",
        "signs",
        "clutter",
        "railings",
        "fences",
        "bollard_rows",
        "cross_wires",
        "parked_cars",
        "swaying_trees",
    ),
}
SignedRange = tuple[float, float]  # a range that may be negative (not checked as Range)


@dataclass(frozen=True)
class RenderConfig:
    frames: int = 50
    width: int = 640
    height: int = 480
    frame_rate: float = DEFAULT_FRAME_RATE
    exposure_time: float = DEFAULT_EXPOSURE_TIME
    gs_exposure_time: float = DEFAULT_GS_EXPOSURE_TIME
    readout_time: float = DEFAULT_READOUT_TIME
    #: 16 stratified samples denoise better than 24 independent (denoise_quality.py --grid)
    spp: int = 16
    sampler: str = "multijitter"
    max_depth: int = 4
    #: Russian roulette from this path vertex on (Mitsuba's rr_depth; its default 5 never
    #: applies at max_depth 4).  2 keeps the denoised quality above the 24-spp default of
    #: #22 and takes 14-40 % off the kernel (benchmarks/HISTORY.md, denoise_quality.py --grid).
    rr_depth: int = 2
    fov: Range = (60.0, 80.0)
    lens_k1: SignedRange = (0.0, 0.0)
    lens_k2: SignedRange = (0.0, 0.0)
    #: Monte Carlo denoising of every rendered image (rssim.denoise): "oidn" or "none"
    denoise: str = "oidn"
    #: moving objects: "auto" (exact per ray), "exact" or "slices" (rssim.backend.renderer)
    object_motion: str = "auto"


@dataclass(frozen=True)
class EgoConfig:
    modes: dict = field(
        default_factory=lambda: {"handheld": 1.0, "walking": 1.0, "panning": 1.0, "driving": 1.0}
    )
    height: Range = (1.2, 1.7)
    driving_speed: Range = (8.0, 20.0)
    walking_speed: Range = (1.0, 2.0)
    pan_rate: Range = (150.0, 450.0)
    sway: Range = (110.0, 220.0)
    sway_frequency: Range = (0.3, 2.0)
    suspension: Range = (35.0, 70.0)
    tremor: Range = (8.0, 22.0)
    tremor_frequency: Range = (6.0, 12.0)
    vibration: Range = (30.0, 80.0)
    vibration_frequency: Range = (8.0, 20.0)
    bob: Range = (0.02, 0.04)


@dataclass(frozen=True)
class ObjectsConfig:
    vehicles: Range = (1, 4)
    pedestrians: Range = (1, 5)
    cyclists: Range = (0, 3)
    spinners: Range = (0, 2)
    vehicle_speed: Range = (5.0, 20.0)
    pedestrian_speed: Range = (0.6, 1.8)
    cyclist_speed: Range = (4.0, 9.0)
    turn_rate: Range = (0.0, 20.0)
    spin_rate: Range = (30.0, 240.0)
    #: limbs and wheels on tracks of their own: about 1.8x the cost per pair at the
    #: default counts (benchmarks/HISTORY.md), so off by default
    articulated: bool = False


@dataclass(frozen=True)
class SceneryConfig:
    lanes: Range = (1, 2)
    building_width: Range = (6.0, 16.0)
    building_height: Range = (6.0, 30.0)
    trees: Range = (4, 12)
    poles: Range = (3, 8)
    signs: Range = (1, 4)
    clutter: Range = (2, 10)
    railings: Range = (1, 4)
    fences: Range = (0, 3)
    bollard_rows: Range = (1, 3)
    cross_wires: Range = (1, 4)
    parked_cars: Range = (2, 8)
    shop_probability: float = 0.5
    #: the share of streets whose trees stand leafless, forking into twigs (winter): rssim's
    #: estimate of a temperate year, deciduous street trees bare from November to March
    leafless_probability: float = 0.3
    #: how many trees sway in the wind: those nearest the camera ahead of it, each crown a
    #: rigid moving object (exact).  0 by default: two cost 1.21x a pair
    #: (benchmarks/HISTORY.md) for sub-pixel motion within a frame
    swaying_trees: int = 0
    #: their crowns' sway (degrees of amplitude about the crown's base; one strength a
    #: street, each tree 0.6-1.2x it); [0, 0] is calm
    wind_sway: Range = (0.5, 2.0)
    #: a crown's first sway mode (Hz); its second, across the wind, 1.2-1.6x faster
    sway_frequency: Range = (0.3, 1.0)


@dataclass(frozen=True)
class LightingConfig:
    sun_elevation: Range = (8.0, 70.0)
    turbidity: Range = (2.0, 6.0)
    overcast_probability: float = 0.2
    #: fraction of the sky a cloud deck 400 m up covers (0: none).  Off by default: Mitsuba 3's
    #: path integrator treats the deck's alpha cut-out as opaque for shadow rays, so under a
    #: deck the sun is reached by BSDF sampling alone and a 16-spp frame had 10x the black
    #: pixels and a third of the median brightness of the same street without it
    cloud_cover: Range = (0.0, 0.0)
    #: night: a dim sky and the street lamps on AC mains (``flicker`` lights)
    night_probability: float = 0.0
    mains_frequency: tuple = (50.0, 60.0)  # one drawn per night sequence; lamps flicker at twice it
    flicker_depth: Range = (0.1, 0.8)
    lamp_radiance: Range = (20.0, 60.0)
    #: image-based skies: equirectangular EXR/HDR files (or folders of them), one drawn per
    #: daylight sequence with probability ``hdri_probability`` (own random stream), turned
    #: about the vertical by a random angle and scaled by ``hdri_scale``; copied into the
    #: sequence's assets/ so that its scene.xml stands alone (relative paths: from the
    #: current directory; Ray workers read them on their own machines)
    hdri_files: tuple = ()
    hdri_probability: float = 0.0
    hdri_scale: Range = (1.0, 1.0)

    def hdris(self) -> list[Path]:
        """``hdri_files`` with each folder replaced by its .exr/.hdr files, sorted."""
        out: list[Path] = []
        for f in map(Path, self.hdri_files):
            out += (
                sorted(q for q in f.iterdir() if q.suffix.lower() in HDRI_SUFFIXES)
                if f.is_dir()
                else [f]
            )
        return out


#: the strongest crown sway a config may ask for (degrees): a rigid crown bends no branch
MAX_SWAY_DEG = 10.0

#: file kinds `hdri_files` may name (Mitsuba's envmap reads both)
HDRI_SUFFIXES = (".exr", ".hdr")


@dataclass(frozen=True)
class GenerateConfig:
    render: RenderConfig = field(default_factory=RenderConfig)
    ego: EgoConfig = field(default_factory=EgoConfig)
    objects: ObjectsConfig = field(default_factory=ObjectsConfig)
    scenery: SceneryConfig = field(default_factory=SceneryConfig)
    lighting: LightingConfig = field(default_factory=LightingConfig)
    camera: dict = field(default_factory=dict)

    def validate(self) -> GenerateConfig:
        """Every rule, before anything is written: types and ranges, and the sensor rules
        of `rssim check` (exposures and readout within the frame period, fov, lens)."""
        try:
            check_finite(self.to_dict(), "config")
        except ConfigError as e:
            raise RssimError(str(e)) from None
        r = self.render
        for name, low, high in RENDER_INTS:
            if not low <= int(getattr(r, name)) <= high:
                raise RssimError(
                    f"config [render] {name} must be in [{low}, {high}], got {getattr(r, name)}"
                )
        for section, names in COUNTS.items():
            for name in names:
                v = getattr(getattr(self, section), name)
                if max(v if isinstance(v, tuple) else (v,)) > MAX_COUNT:
                    raise RssimError(
                        f"config [{section}] {name}: at most {MAX_COUNT} a street, got {v}"
                    )
        for name in ("frame_rate", "exposure_time", "gs_exposure_time"):
            if not getattr(r, name) > 0:
                raise RssimError(f"config [render] {name} must be positive, got {getattr(r, name)}")
        if r.readout_time < 0:
            raise RssimError(f"config [render] readout_time must be >= 0, got {r.readout_time}")
        from ..description.timing import SensorTiming

        SensorTiming.from_params(
            r.width,
            r.height,
            frame_rate=r.frame_rate,
            exposure_time=r.exposure_time,
            gs_exposure_time=r.gs_exposure_time,
            readout_time=r.readout_time,
            where="config [render]",
        )
        for section in ("render", "ego", "objects", "scenery", "lighting"):
            for f in dataclasses.fields(getattr(self, section)):
                v = getattr(getattr(self, section), f.name)
                if f.type in ("Range", "SignedRange") or f.type is Range:
                    _check_range(section, f.name, v, signed=f.type == "SignedRange")
        if not 0 < self.render.fov[0] <= self.render.fov[1] < 180:
            raise RssimError(
                f"config [render] fov must be within (0, 180) degrees, got {list(self.render.fov)}"
            )
        _check_lens_ranges(self.render)
        if self.render.denoise not in ("oidn", "none"):
            raise RssimError(
                f"config [render] denoise must be oidn or none, got {self.render.denoise!r}"
            )
        check_object_motion(self.render.object_motion, "config [render] object_motion")
        if self.render.sampler not in SAMPLERS:
            raise RssimError(
                f"config [render] sampler must be {' or '.join(SAMPLERS)}, got {self.render.sampler!r}"
            )
        modes = self.ego.modes
        unknown = set(modes) - set(EGO_MODES)
        if unknown:
            raise RssimError(
                f"config [ego] modes: unknown mode {sorted(unknown)[0]!r} "
                f"(expected {', '.join(EGO_MODES)})"
            )
        if (
            any(not (isinstance(w, (int, float)) and w >= 0) for w in modes.values())
            or not sum(modes.values()) > 0
        ):
            raise RssimError(
                f"config [ego] modes: weights must be >= 0 with a positive sum, got {modes}"
            )
        li = self.lighting
        if self.scenery.wind_sway[1] > MAX_SWAY_DEG:
            raise RssimError(
                f"config [scenery] wind_sway must lie in [0, {MAX_SWAY_DEG}] degrees (a crown is "
                f"rigid), got {list(self.scenery.wind_sway)}"
            )
        if not (isinstance(self.scenery.swaying_trees, int) and self.scenery.swaying_trees >= 0):
            raise RssimError(
                f"config [scenery] swaying_trees must be a count >= 0, got {self.scenery.swaying_trees!r}"
            )
        if not self.scenery.sway_frequency[0] > 0:
            raise RssimError(
                f"config [scenery] sway_frequency must be positive Hz, got {list(self.scenery.sway_frequency)}"
            )
        if not 0 <= self.scenery.leafless_probability <= 1:
            raise RssimError(
                f"config [scenery] leafless_probability must be in [0, 1], got {self.scenery.leafless_probability}"
            )
        if not 0 <= self.scenery.shop_probability <= 1:
            raise RssimError(
                f"config [scenery] shop_probability must be in [0, 1], got {self.scenery.shop_probability}"
            )
        for name in ("overcast_probability", "night_probability", "hdri_probability"):
            p = getattr(li, name)
            if not (isinstance(p, (int, float)) and 0 <= p <= 1):
                raise RssimError(f"config [lighting] {name} must be in [0, 1], got {p}")
        if not isinstance(li.hdri_files, (list, tuple)) or not all(
            isinstance(f, str) for f in li.hdri_files
        ):
            raise RssimError(
                f"config [lighting] hdri_files must be a list of paths, got {li.hdri_files!r}"
            )
        if li.hdri_probability > 0:
            files = li.hdris()
            if not files:
                raise RssimError(
                    "config [lighting] hdri_probability > 0 needs hdri_files (EXR/HDR skies)"
                )
            for sky in files:
                if sky.suffix.lower() not in HDRI_SUFFIXES or not sky.is_file():
                    raise RssimError(
                        f"config [lighting] hdri_files: {sky} is not an .exr or .hdr file"
                    )
        if li.flicker_depth[1] > 1:
            raise RssimError(
                f"config [lighting] flicker_depth must lie in [0, 1], got {list(li.flicker_depth)}"
            )
        if not (
            isinstance(li.mains_frequency, (list, tuple))
            and li.mains_frequency
            and all(isinstance(f, (int, float)) and f > 0 for f in li.mains_frequency)
        ):
            raise RssimError(
                f"config [lighting] mains_frequency must be a list of positive Hz, "
                f"got {li.mains_frequency!r}"
            )
        from .camera_pipeline import camera_profiles

        camera_profiles(self.camera)  # validates the [camera] section
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _check_lens_ranges(r: RenderConfig) -> None:
    """Every corner of the (k1, k2) ranges must be a lens that does not fold the image."""
    from ..description.camera import check_distortion, intrinsics

    K = intrinsics(r.fov[1], "x", r.width, r.height)  # the widest view reaches furthest out
    for k1 in r.lens_k1:
        for k2 in r.lens_k2:
            check_distortion(k1, k2, K, r.width, r.height, where="config [render] lens_k1/lens_k2")


def _check_range(section: str, name: str, v, signed: bool = False) -> None:
    ok = (
        isinstance(v, (tuple, list))
        and len(v) == 2
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
    )
    if not ok:
        raise RssimError(f"config [{section}] {name} must be [low, high], got {v!r}")
    lo, hi = v
    if lo < 0 and not signed:
        raise RssimError(
            f"config [{section}] {name}: negative values are impossible, got {list(v)}"
        )
    if lo > hi:
        raise RssimError(f"config [{section}] {name}: low {lo} > high {hi} (need low <= high)")


def _build(cls, data: dict, where: str):
    """`strictconf.build`, its errors as RssimError."""
    try:
        return build(cls, data, where)
    except ConfigError as e:
        raise RssimError(str(e)) from None


def config_from_dict(data: dict, where: str = "config") -> GenerateConfig:
    cfg = _build(GenerateConfig, data, where)
    try:
        return cfg.validate()
    except RssimError as e:
        raise RssimError(f"{where}: {e}") if where != "config" else e


def load_config(path: str | Path | None) -> GenerateConfig:
    """Read a TOML/YAML/JSON file (None: defaults) into a validated GenerateConfig."""
    if path is None:
        return GenerateConfig().validate()
    path = Path(path)
    try:
        data = read_mapping(path)
    except ConfigError as e:
        raise RssimError(str(e)) from None
    return config_from_dict(data, str(path))
