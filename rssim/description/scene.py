"""Scene description: parse an rssim scene (Mitsuba 3 XML + keyframed motion).

No drjit here.  `load_scene_description` reads the scene with Mitsuba's file semantics
(`rssim.description.scene_source`: includes, search paths, defaults, versions), validates
the sensor, collects ``<animation name="to_world">`` keyframes on the sensor, shapes and
instances, and returns the XML that Mitsuba will load: one self-contained string,
animations stripped (each replaced by its first keyframe as a static ``to_world``), file
names absolute, and the camera -- ``perspective``, ``thinlens`` or ``rolling_shutter`` --
converted to ``rolling_shutter`` with its resolved parameters (a still perspective camera
renders as a rolling-shutter camera with default timing: for a static scene every stream
agrees).
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import RssimError, note, warn
from .mitsuba_xml import (
    check_finite,
    describe,
    number,
    param_children,
    param_value,
    parse_transform,
)
from .motion import Track
from .scene_source import read_scene_tree
from .sensor_params import (
    IGNORED_PARAMS,
    PARAMS_BY_NAME,
    TIMING_KEYS,
    ResolvedSensor,
    resolve_sensor,
)
from .timing import SensorTiming

SENSOR_TYPES = ("rolling_shutter", "perspective", "thinlens")
#: the film's pixel formats rssim writes (EXR channels), and its component formats
PIXEL_FORMATS = {
    "rgb": ("R", "G", "B"),
    "rgba": ("R", "G", "B", "A"),
    "luminance": ("Y",),
    "luminance_alpha": ("Y", "A"),
}
COMPONENT_FORMATS = ("float32", "float16")
_XML_KIND = {float: "float", str: "string", int: "integer"}


@dataclass(frozen=True)
class FilmDesc:
    """Full film size, crop window (pixels) and what the EXRs hold.

    rfilter: the filter type the XML asked for, None if none; rssim always uses a box.
    pixel_format / component_format: hdrfilm's (``rgb`` float32 unless the scene says).
    """

    width: int
    height: int
    crop_offset: tuple[int, int]
    crop_size: tuple[int, int]
    rfilter: str | None
    pixel_format: str = "rgb"
    component_format: str = "float32"


#: Mitsuba samplers rssim draws a pixel's samples with: ``independent`` (Mitsuba's default)
#: or ``multijitter`` (correlated multi-jittered: each pixel's samples stratified in every
#: dimension, any count; `benchmarks/denoise_quality.py --grid` measures what it buys)
SAMPLERS = ("independent", "multijitter")


@dataclass
class SensorDesc:
    """The camera: optics and timing (resolved), film, keyframed camera-to-world motion."""

    source_type: str
    optics: ResolvedSensor
    film: FilmDesc
    camera: Track
    spp: int | None
    #: how each pixel's samples are drawn, one of `SAMPLERS` (the scene's <sampler> type)
    sampler: str = "independent"

    @property
    def timing(self) -> SensorTiming:
        return self.optics.timing

    @property
    def K(self) -> np.ndarray:
        return self.optics.K

    @property
    def fov(self) -> float:
        return self.optics.fov

    @property
    def near_clip(self) -> float:
        return self.optics.near_clip

    @property
    def far_clip(self) -> float:
        return self.optics.far_clip

    @property
    def distortion(self) -> tuple[float, float]:
        """radial lens distortion (k1, k2), OpenCV convention (rssim.description.camera)"""
        return self.optics.distortion


#: how moving objects are rendered (`rssim.backend.renderer`): ``auto`` is exact when any
#: object moves and the scene allows it, else Mitsuba's own integrator
OBJECT_MOTION = ("auto", "exact", "slices")


def check_object_motion(value: str, where: str = "--object-motion") -> str:
    """``value`` if it is one of OBJECT_MOTION, else a one-line error naming ``where``."""
    if value not in OBJECT_MOTION:
        raise RssimError(f"{where} must be one of {', '.join(OBJECT_MOTION)}, got {value!r}")
    return value


@dataclass(frozen=True)
class IntegratorDesc:
    """The scene's ``<integrator>`` (Mitsuba's default, ``path``, when it names none).

    max_depth, rr_depth, hide_emitters: the ``path`` parameters, with Mitsuba's defaults
    (-1 is unbounded).  ``where`` names the element for messages.
    """

    type: str = "path"
    max_depth: int = -1
    rr_depth: int = 5
    hide_emitters: bool = False
    where: str = "the default integrator"


@dataclass
class SceneDesc:
    """Everything rssim knows about a scene before any backend sees it.

    objects: animated shapes/instances by id, each a Track of to_world matrices.
    xml: the Mitsuba XML (animations stripped, paths absolute, sensor rolling_shutter).
    """

    path: Path
    sensor: SensorDesc
    objects: dict[str, Track] = field(default_factory=dict)
    xml: str = ""
    #: the files ``path`` includes, in reading order (not ``path`` itself)
    included: tuple[Path, ...] = ()
    integrator: IntegratorDesc = IntegratorDesc()

    @property
    def has_moving_objects(self) -> bool:
        return any(not t.is_static for t in self.objects.values())


def _parse_film(sensor: ET.Element, path: Path) -> FilmDesc:
    """Read the film and give it a box pixel filter (a wider one would mix line times)."""
    films = [c for c in sensor if c.tag == "film"]
    if not films:
        film = ET.SubElement(sensor, "film", {"type": "hdrfilm"})
        ET.SubElement(film, "rfilter", {"type": "box"})
        return FilmDesc(768, 576, (0, 0), (768, 576), None)
    film = films[0]
    p = param_children(film)
    w = param_value(p, "width", int, 768, path)
    h = param_value(p, "height", int, 576, path)
    if w <= 0 or h <= 0:
        raise RssimError(f"{describe(path, film)}: film size must be positive, got {w}x{h}")
    ox = param_value(p, "crop_offset_x", int, 0, path)
    oy = param_value(p, "crop_offset_y", int, 0, path)
    cw = param_value(p, "crop_width", int, w - ox, path)
    ch = param_value(p, "crop_height", int, h - oy, path)
    if ox < 0 or oy < 0 or cw <= 0 or ch <= 0 or ox + cw > w or oy + ch > h:
        raise RssimError(
            f"{describe(path, film)}: crop window {ox},{oy} {cw}x{ch} is outside the {w}x{h} film"
        )
    pixel_format = param_value(p, "pixel_format", str, "rgb", path).lower()
    component = param_value(p, "component_format", str, "float32", path).lower()
    if pixel_format not in PIXEL_FORMATS:
        note(
            f"{describe(path, p['pixel_format'])}: rssim renders RGB radiance; pixel_format {pixel_format!r} "
            f"is written as rgb"
        )
        pixel_format = "rgb"
    if component not in COMPONENT_FORMATS:
        note(
            f"{describe(path, p['component_format'])}: component_format {component!r} is written as float32"
        )
        component = "float32"
    for name, value in (("pixel_format", pixel_format), ("component_format", component)):
        if name in p:  # what rssim writes (rssim.io), so a written scene.xml keeps it
            p[name].attrib["value"] = value
    filters = [c for c in film if c.tag == "rfilter"]
    rfilter = filters[0].attrib.get("type") if filters else None
    for f in filters:
        film.remove(f)
    ET.SubElement(film, "rfilter", {"type": "box"})
    return FilmDesc(w, h, (ox, oy), (cw, ch), rfilter, pixel_format, component)


def _animation_track(anim: ET.Element, path: Path, name: str) -> Track:
    if anim.attrib.get("name") != "to_world":
        raise RssimError(f'{describe(path, anim)}: only name="to_world" can be animated')
    times, mats = [], []
    for key in anim:
        if key.tag != "transform":
            raise RssimError(
                f"{describe(path, key)}: <animation> holds <transform time=...> elements only"
            )
        times.append(number(key, "time", path))
        mats.append(parse_transform(key, path))
    if not times:
        raise RssimError(f"{describe(path, anim)}: animation has no keyframes")
    try:
        return Track(np.array(times), np.array(mats), name=describe(path, anim))
    except RssimError as e:
        raise RssimError(str(e))


def _strip_animation(owner: ET.Element, path: Path, name: str) -> Track | None:
    anims = [c for c in owner if c.tag == "animation"]
    if not anims:
        return None
    if len(anims) > 1:
        raise RssimError(f"{describe(path, anims[1])}: more than one <animation> on one element")
    anim = anims[0]
    if any(c.tag == "transform" and c.attrib.get("name") == "to_world" for c in owner):
        raise RssimError(f"{describe(path, owner)}: has both a static to_world and an animated one")
    track = _animation_track(anim, path, name)
    static = ET.Element("transform", {"name": "to_world"})
    static.extend(copy.deepcopy(list(anim[0])))
    idx = list(owner).index(anim)
    owner.remove(anim)
    owner.insert(idx, static)
    return track


def _read_sensor(root: ET.Element, path: Path) -> tuple[ET.Element, SensorDesc]:
    """The first sensor, validated and converted to ``rolling_shutter`` in place."""
    sensors = [c for c in root if c.tag == "sensor"]
    if not sensors:
        raise RssimError(f"{path}: the scene has no <sensor>")
    if len(sensors) > 1:
        warn(f"{describe(path, sensors[1])}: only the first sensor is rendered")
    sensor = sensors[0]
    stype = sensor.attrib.get("type", "")
    if stype not in SENSOR_TYPES:
        raise RssimError(
            f"{describe(path, sensor)}: unsupported sensor type {stype!r} "
            f"(use one of {', '.join(SENSOR_TYPES)})"
        )
    params = param_children(sensor)
    if stype != "rolling_shutter":
        extra = [k for k in TIMING_KEYS if k in params]
        if extra:
            raise RssimError(
                f'{describe(path, params[extra[0]])}: timing parameters need type="rolling_shutter"'
            )
    if stype == "thinlens" and "aperture_radius" not in params:
        raise RssimError(f"{describe(path, sensor)}: a thinlens camera needs aperture_radius")
    film = _parse_film(sensor, path)
    where = describe(path, sensor)
    kinds = {"float": float, "string": str}
    values = {
        name: param_value(params, name, kinds[PARAMS_BY_NAME[name].kind], None, path)
        for name in PARAMS_BY_NAME
        if name in params
    }
    if (
        stype == "perspective"
        and values.get("aperture_radius", 0.0) == 0.0
        and "focus_distance" in values
    ):
        note(
            f"{describe(path, params['focus_distance'])}: a pinhole camera is in focus everywhere; "
            f"focus_distance does not change the image"
        )
    for name, why in IGNORED_PARAMS.items():
        if name in params:
            note(f"{describe(path, params[name])}: accepted and not used ({why})")
    optics = resolve_sensor(values, film.width, film.height, where)
    if film.rfilter not in (None, "box"):
        warn(
            f"{where}: the rolling_shutter sensor uses a box pixel filter; "
            f"rfilter {film.rfilter!r} is ignored (a wider filter would mix line times)"
        )
    samplers = [c for c in sensor if c.tag == "sampler"]
    spp = (
        param_value(param_children(samplers[0]), "sample_count", int, None, path)
        if samplers
        else None
    )
    if spp is not None and spp < 1:
        raise RssimError(f"{describe(path, samplers[0])}: sample_count must be >= 1, got {spp}")
    kind = samplers[0].attrib.get("type", "independent") if samplers else "independent"
    if kind not in SAMPLERS:
        note(
            f"{describe(path, samplers[0])}: sampler {kind!r} is replaced by multijitter "
            f"(rssim takes {' and '.join(SAMPLERS)}, which stratify any sample_count; "
            f"the sample_count is kept)"
        )
        kind = "multijitter"
    camera = _strip_animation(sensor, path, "sensor")
    if camera is None:
        statics = [c for c in sensor if c.tag == "transform" and c.attrib.get("name") == "to_world"]
        camera = Track.static(
            parse_transform(statics[0], path) if statics else np.eye(4), name=where
        )
    if not camera.stretch_is_identity():
        raise RssimError(f"{where}: the camera's to_world must be rigid (no scale)")
    _canonical_sensor(sensor, optics)
    return sensor, SensorDesc(stype, optics, film, camera, spp, kind)


def _canonical_sensor(sensor: ET.Element, optics: ResolvedSensor) -> None:
    """The sensor as the rolling_shutter plugin receives it: its camera parameters
    replaced by the resolved set (so the plugin and rssim cannot disagree)."""
    for c in list(param_children(sensor).values()):
        if c.attrib["name"] in PARAMS_BY_NAME or c.attrib["name"] in IGNORED_PARAMS:
            sensor.remove(c)
    for k, (name, value) in enumerate(optics.plugin_values().items()):
        sensor.insert(
            k,
            ET.Element(
                _XML_KIND[type(value)],
                {"name": name, "value": repr(value) if isinstance(value, float) else str(value)},
            ),
        )
    sensor.attrib["type"] = "rolling_shutter"


def _read_objects(root: ET.Element, sensor: ET.Element, path: Path) -> dict[str, Track]:
    """Animated shapes and instances by id (animations replaced by static to_world)."""
    objects: dict[str, Track] = {}
    in_group: set[int] = set()
    for el in root.iter("shape"):
        if el.attrib.get("type") == "shapegroup":
            in_group.update(id(c) for c in el.iter() if c is not el)
    for n, owner in enumerate([p for p in root.iter() if any(c.tag == "animation" for c in p)]):
        if owner is sensor:
            continue
        if owner.tag != "shape":
            raise RssimError(
                f"{describe(path, owner)}: only the sensor, shapes and instances can be animated"
            )
        if id(owner) in in_group:
            raise RssimError(
                f"{describe(path, owner)}: shapes inside a shapegroup cannot be "
                f"animated; animate the instance instead"
            )
        oid = owner.attrib.setdefault("id", f"__rssim_animated_{n}")
        track = _strip_animation(owner, path, oid)
        if track is not None and not track.is_static:
            objects[oid] = track
    return objects


def _read_integrator(root: ET.Element, path: Path) -> IntegratorDesc:
    """The first top-level ``<integrator>``; its path parameters validated as Mitsuba does."""
    found = [c for c in root if c.tag == "integrator"]
    if not found:
        return IntegratorDesc()
    el = found[0]
    p = param_children(el)
    where = describe(path, el)
    if el.attrib.get("type") == "aov":
        aovs = param_value(p, "aovs", str, "", path)
        raise RssimError(
            f"{where}: the aov integrator's channels ({aovs or 'none named'}) are not rendered "
            f"by rssim, which writes colour and its own ground truth: render its inner "
            f"integrator for the colour, and use --gt (depth, rs_to_gs, flow_fwd, flow_bwd, "
            f"line_time, object_id) for ground truth"
        )
    depths = {
        name: param_value(p, name, int, default, path)
        for name, default in (("max_depth", -1), ("rr_depth", 5))
    }
    if depths["max_depth"] < -1:
        raise RssimError(
            f"{describe(path, p['max_depth'])}: max_depth must be -1 (unbounded) or >= 0"
        )
    if depths["rr_depth"] <= 0:
        raise RssimError(f"{describe(path, p['rr_depth'])}: rr_depth must be positive")
    hide = param_value(p, "hide_emitters", str, "false", path).strip().lower()
    if hide not in ("true", "false"):
        raise RssimError(
            f"{describe(path, p['hide_emitters'])}: hide_emitters must be true or false, got {hide!r}"
        )
    return IntegratorDesc(
        el.attrib.get("type", ""), depths["max_depth"], depths["rr_depth"], hide == "true", where
    )


def load_scene_description(path: str | Path, defines: dict[str, str] | None = None) -> SceneDesc:
    """Parse and validate ``path``; raise RssimError with a one-line message on bad input.

    ``defines`` override the scene's ``<default>`` parameters (like Mitsuba's ``-D``).
    """
    path = Path(path)
    root, files = read_scene_tree(path, defines)
    check_finite(root, path)
    sensor, sensor_desc = _read_sensor(root, path)
    objects = _read_objects(root, sensor, path)
    return SceneDesc(
        path,
        sensor_desc,
        objects,
        ET.tostring(root, encoding="unicode"),
        tuple(files[1:]),
        _read_integrator(root, path),
    )
