"""Scene description: parse an rssim scene (Mitsuba 3 XML + keyframed motion).

No drjit here.  `load_scene_description` reads the XML, validates the sensor timing,
collects ``<animation name="to_world">`` keyframes on the sensor, shapes and instances,
and returns the XML that Mitsuba will load: animations stripped (each replaced by its
first keyframe as a static ``to_world``), relative file names made absolute, and the
sensor converted to ``rolling_shutter`` (a plain ``perspective`` sensor renders as a
rolling-shutter camera with default timing: for a static scene every stream agrees).
"""
from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import RssimError, warn
from .camera import intrinsics
from .mitsuba_xml import (check_finite, describe, number, param_children, param_value, parse_transform, parse_xml,
                          resolve_files, substitute_defaults)
from .motion import Track
from .sensor_params import PARAMS_BY_NAME, TIMING_KEYS, resolve_sensor
from .timing import SensorTiming

SENSOR_TYPES = ("rolling_shutter", "perspective")


@dataclass(frozen=True)
class FilmDesc:
    """Full film size and crop window (pixels).

    rfilter: the filter type the XML asked for, None if none; rssim always uses a box.
    """

    width: int
    height: int
    crop_offset: tuple[int, int]
    crop_size: tuple[int, int]
    rfilter: str | None


@dataclass
class SensorDesc:
    """The camera: intrinsics, timing, film and keyframed camera-to-world motion."""

    source_type: str
    fov: float
    fov_axis: str
    near_clip: float
    far_clip: float
    timing: SensorTiming
    film: FilmDesc
    camera: Track
    spp: int | None
    #: radial lens distortion (k1, k2), OpenCV convention (rssim.description.camera)
    distortion: tuple[float, float] = (0.0, 0.0)

    @property
    def K(self) -> np.ndarray:
        return intrinsics(self.fov, self.fov_axis, self.film.width, self.film.height)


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
        raise RssimError(f"{describe(path, film)}: crop window {ox},{oy} {cw}x{ch} is outside the {w}x{h} film")
    filters = [c for c in film if c.tag == "rfilter"]
    rfilter = filters[0].attrib.get("type") if filters else None
    for f in filters:
        film.remove(f)
    ET.SubElement(film, "rfilter", {"type": "box"})
    return FilmDesc(w, h, (ox, oy), (cw, ch), rfilter)


def _animation_track(anim: ET.Element, path: Path, name: str) -> Track:
    if anim.attrib.get("name") != "to_world":
        raise RssimError(f"{describe(path, anim)}: only name=\"to_world\" can be animated")
    times, mats = [], []
    for key in anim:
        if key.tag != "transform":
            raise RssimError(f"{describe(path, key)}: <animation> holds <transform time=...> elements only")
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
        raise RssimError(f"{describe(path, sensor)}: unsupported sensor type {stype!r} "
                         f"(use one of {', '.join(SENSOR_TYPES)})")
    params = param_children(sensor)
    if stype == "perspective":
        extra = [k for k in TIMING_KEYS if k in params]
        if extra:
            raise RssimError(f"{describe(path, params[extra[0]])}: timing parameters need "
                             f"type=\"rolling_shutter\"")
    film = _parse_film(sensor, path)
    where = describe(path, sensor)
    kinds = {"float": float, "string": str}
    values = {name: param_value(params, name, kinds[PARAMS_BY_NAME[name].kind], None, path)
              for name in PARAMS_BY_NAME if name in params}
    resolved = resolve_sensor(values, film.width, film.height, where)
    if film.rfilter not in (None, "box"):
        warn(f"{where}: the rolling_shutter sensor uses a box pixel filter; "
             f"rfilter {film.rfilter!r} is ignored (a wider filter would mix line times)")
    samplers = [c for c in sensor if c.tag == "sampler"]
    spp = param_value(param_children(samplers[0]), "sample_count", int, None, path) if samplers else None
    if spp is not None and spp < 1:
        raise RssimError(f"{describe(path, samplers[0])}: sample_count must be >= 1, got {spp}")
    camera = _strip_animation(sensor, path, "sensor")
    if camera is None:
        statics = [c for c in sensor if c.tag == "transform" and c.attrib.get("name") == "to_world"]
        camera = Track.static(parse_transform(statics[0], path) if statics else np.eye(4), name=where)
    if not camera.stretch_is_identity():
        raise RssimError(f"{where}: the camera's to_world must be rigid (no scale)")
    sensor.attrib["type"] = "rolling_shutter"
    return sensor, SensorDesc(stype, resolved.fov, resolved.fov_axis, resolved.near_clip, resolved.far_clip,
                              resolved.timing, film, camera, spp, resolved.distortion)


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
            raise RssimError(f"{describe(path, owner)}: only the sensor, shapes and instances can be animated")
        if id(owner) in in_group:
            raise RssimError(f"{describe(path, owner)}: shapes inside a shapegroup cannot be "
                             f"animated; animate the instance instead")
        oid = owner.attrib.setdefault("id", f"__rssim_animated_{n}")
        track = _strip_animation(owner, path, oid)
        if track is not None and not track.is_static:
            objects[oid] = track
    return objects


def load_scene_description(path: str | Path, defines: dict[str, str] | None = None) -> SceneDesc:
    """Parse and validate ``path``; raise RssimError with a one-line message on bad input.

    ``defines`` override the scene's ``<default>`` parameters (like Mitsuba's ``-D``).
    """
    path = Path(path)
    root = parse_xml(path)
    if root.tag != "scene":
        raise RssimError(f"{describe(path, root)}: the root element must be <scene>")
    substitute_defaults(root, path, defines or {})
    check_finite(root, path)
    resolve_files(root, path)
    sensor, sensor_desc = _read_sensor(root, path)
    objects = _read_objects(root, sensor, path)
    return SceneDesc(path, sensor_desc, objects, ET.tostring(root, encoding="unicode"))
