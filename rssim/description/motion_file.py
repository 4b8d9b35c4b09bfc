"""``rssim render scene.xml --motion MOTION.toml``: set a still scene in motion from outside.

The motion file (TOML; unknown keys are errors, named with the file and line)::

    [camera]                      # either a preset of rssim.description.ego_motion ...
    preset = "walking"            # handheld | walking | panning | driving
    seed = 0                      # its random oscillations
    speed = 1.2                   # any EgoMotion field overrides the preset
    # ... or keyframes, relative to the scene's camera (translate in its axes, metres;
    # rotate = [axis x, y, z, degrees] about its own origin) or absolute (lookat, matrix):
    # keyframes = [{time = 0.0, translate = [0, 0, 0]}, {time = 1.0, translate = [0, 0, 2]}]

    [[objects]]                   # shapes (or instances) by id
    id = "car"
    velocity = [3, 0, 0]          # world units per second, from the shape's own pose at t = 0
    spin = [0, 1, 0, 90]          # axis (the shape's own axes) and degrees per second
    # or keyframes as for the camera (relative: translate in world axes, rotate about the
    # shape's origin in its own axes; absolute: lookat or matrix = the shape's to_world)

Camera axes are Mitsuba's (+z forward, +y up, +x left).  A preset's track is keyframed
every `KEY_DT` over the frames rendered (the render job gives the span).  The resolved
motion replaces the scene's own, is recorded in meta.json, and `scene_xml_with_motion`
writes a scene that reproduces it without the motion file.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import RssimError
from .ego_motion import EgoMotion, ego_poses, preset
from .mitsuba_xml import parse_transform
from .motion import Track, keyframe_times

KEY_DT = 1 / 240
_TABLE_KEYS = {"camera", "objects"}
_KEYFRAME_KEYS = {"time", "translate", "rotate", "lookat", "matrix"}
_OBJECT_KEYS = {"id", "velocity", "spin", "keyframes"}


@dataclass(frozen=True)
class Keyframe:
    time: float
    matrix: np.ndarray  # (4, 4): relative offset or absolute to_world
    relative: bool


@dataclass(frozen=True)
class CameraMotion:
    ego: EgoMotion | None
    seed: int
    keyframes: tuple[Keyframe, ...]


@dataclass(frozen=True)
class ObjectTrack:
    id: str
    velocity: tuple[float, float, float]
    spin: tuple[float, float, float, float]
    keyframes: tuple[Keyframe, ...]
    line: int


@dataclass(frozen=True)
class MotionSpec:
    path: Path
    text: str
    camera: CameraMotion | None
    objects: tuple[ObjectTrack, ...]


# --------------------------------------------------------------------------- reading
class _File:
    """Error messages with the line a key is on (tomllib keeps no positions)."""

    def __init__(self, path: Path, text: str):
        self.path, self.lines = path, text.splitlines()

    def find(self, key: str, after: int = 0) -> int | None:
        """The first line (1-based) after line ``after`` that sets ``key``, or None."""
        pattern = re.compile(rf"(^|[\s{{,\[])\"?{re.escape(key)}\"?\s*(=|\])")
        for i, line in enumerate(self.lines[after:], after + 1):
            if pattern.search(line.split("#")[0]):
                return i
        return None

    def line_of(self, key: str, after: int = 0) -> int:
        return self.find(key, after) or (after + 1 if after else 1)

    def error(self, key: str, message: str, after: int = 0) -> RssimError:
        return RssimError(f"{self.path}:{self.line_of(key, after)}: {message}")


def _vector(f: _File, value, n: int, key: str, after: int) -> np.ndarray:
    ok = (
        isinstance(value, (list, tuple))
        and len(value) == n
        and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        )
    )
    if not ok:
        raise f.error(key, f"{key} must be {n} finite numbers, got {value!r}", after)
    return np.asarray(value, dtype=np.float64)


def _rotation(axis_angle: np.ndarray) -> np.ndarray:
    axis, angle = axis_angle[:3], math.radians(axis_angle[3])
    norm = np.linalg.norm(axis)
    m = np.eye(4)
    if norm == 0:
        return m
    x, y, z = axis / norm
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    m[:3, :3] = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
    return m


def _keyframes(f: _File, frames, after: int, what: str) -> tuple[Keyframe, ...]:
    if not isinstance(frames, list) or not frames:
        raise f.error("keyframes", f"{what} keyframes must be a non-empty list of tables", after)
    out: list[Keyframe] = []
    lines: list[int] = []
    listed = after
    for k in frames:
        # each keyframe's errors name its own line, found by its time key (#37: they all
        # named the first keyframe's); keyframes sharing a line share it
        found = f.find("time", lines[-1] if lines else listed)
        lines.append(found or (lines[-1] if lines else listed + 1))
        after = lines[-1] - 1
        if not isinstance(k, dict):
            raise f.error("keyframes", f"{what} keyframes must be tables", after)
        unknown = sorted(set(k) - _KEYFRAME_KEYS)
        if unknown:
            raise f.error(
                unknown[0],
                f"unknown keyframe key {unknown[0]!r} (expected {', '.join(sorted(_KEYFRAME_KEYS))})",
                after,
            )
        if not isinstance(k.get("time"), (int, float)) or not math.isfinite(k["time"]):
            raise f.error("time", f"every {what} keyframe needs a finite time (seconds)", after)
        absolute = [n for n in ("lookat", "matrix") if n in k]
        relative = [n for n in ("translate", "rotate") if n in k]
        if absolute and relative or len(absolute) > 1:
            raise f.error(
                (absolute + relative)[0],
                "a keyframe is either relative (translate, rotate) or absolute "
                "(one of lookat, matrix)",
                after,
            )
        m = np.eye(4)
        if "matrix" in k:
            m = _vector(f, k["matrix"], 16, "matrix", after).reshape(4, 4)
            if not np.array_equal(m[3], [0, 0, 0, 1]) or abs(np.linalg.det(m[:3, :3])) < 1e-12:
                raise f.error(
                    "matrix", "matrix must be an invertible affine 4x4 (last row 0 0 0 1)", after
                )
        elif "lookat" in k:
            la = k["lookat"]
            if (
                not isinstance(la, dict)
                or set(la) - {"origin", "target", "up"}
                or not {"origin", "target"} <= set(la)
            ):
                raise f.error(
                    "lookat", "lookat must be {origin = [..], target = [..], up = [..]}", after
                )
            origin, target = (
                _vector(f, la["origin"], 3, "origin", after),
                _vector(f, la["target"], 3, "target", after),
            )
            up = _vector(f, la.get("up", [0, 1, 0]), 3, "up", after)
            m = _lookat(f, origin, target, up, after)
        else:
            if "rotate" in k:
                m = _rotation(_vector(f, k["rotate"], 4, "rotate", after))
            if "translate" in k:
                m[:3, 3] = _vector(f, k["translate"], 3, "translate", after)
        out.append(Keyframe(float(k["time"]), m, not absolute))
    if len({kf.relative for kf in out}) > 1:
        raise f.error("keyframes", f"{what} keyframes mix relative and absolute ones", listed)
    back = next((i for i in range(1, len(out)) if out[i].time <= out[i - 1].time), None)
    if back is not None:  # as the XML reader: keyframe times strictly increase
        raise RssimError(
            f"{f.path}:{lines[back]}: {what} keyframe times must increase "
            f"(time = {out[back].time:g} comes after a later one)"
        )
    return tuple(out)


def _lookat(f: _File, origin, target, up, after) -> np.ndarray:
    d = target - origin
    left = np.cross(up, d)
    if np.linalg.norm(d) == 0 or np.linalg.norm(left) == 0:
        raise f.error("lookat", "lookat needs origin != target and up not along the view", after)
    d, left = d / np.linalg.norm(d), left / np.linalg.norm(left)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = left, np.cross(d, left), d, origin
    return m


def load_motion(path: str | Path) -> MotionSpec:
    """Read and validate a motion file; one-line errors naming file and line."""
    import tomllib

    path = Path(path)
    try:
        text = path.read_text()
        data = tomllib.loads(text)
    except OSError as e:
        raise RssimError(f"{path}: cannot read motion file: {e.strerror}")
    except UnicodeDecodeError:
        raise RssimError(f"{path}: not a text file (a motion file is UTF-8 TOML)")
    except tomllib.TOMLDecodeError as e:
        raise RssimError(f"{path}: not valid TOML: {e}")
    f = _File(path, text)
    unknown = sorted(set(data) - _TABLE_KEYS)
    if unknown:
        raise f.error(unknown[0], f"unknown table {unknown[0]!r} (expected camera, objects)")
    camera = _camera(f, data["camera"]) if "camera" in data else None
    objects = data.get("objects", [])
    if not isinstance(objects, list) or not all(isinstance(o, dict) for o in objects):
        raise f.error("objects", "objects must be [[objects]] tables")
    moving = tuple(_object(f, o, i) for i, o in enumerate(objects))
    ids = [o.id for o in moving]
    twice = next((o for i, o in enumerate(moving) if o.id in ids[:i]), None)
    if twice is not None:
        raise RssimError(f"{path}:{twice.line}: a second [[objects]] table for id={twice.id!r}")
    return MotionSpec(path, text, camera, moving)


def _camera(f: _File, table) -> CameraMotion:
    after = f.line_of("camera") - 1
    if not isinstance(table, dict):
        raise f.error("camera", "camera must be a table")
    if ("preset" in table) == ("keyframes" in table):
        raise f.error("camera", "camera needs either preset or keyframes", after)
    if "keyframes" in table:
        extra = sorted(set(table) - {"keyframes"})
        if extra:
            raise f.error(extra[0], f"unknown camera key {extra[0]!r} beside keyframes", after)
        return CameraMotion(None, 0, _keyframes(f, table["keyframes"], after, "camera"))
    options = {k: v for k, v in table.items() if k not in ("preset", "seed")}
    seed = table.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**32:
        raise f.error("seed", f"seed must be an integer in [0, 2^32), got {seed!r}", after)
    try:
        ego = preset(str(table["preset"]), str(f.path), **options)
    except RssimError as e:
        quoted = re.findall(r"'([^']+)'", str(e))
        bad = next((k for k in quoted if k in table), None) or next(
            (k for k in table if k in str(e)), "preset"
        )
        raise f.error(bad, str(e).split(": ", 1)[-1], after)
    return CameraMotion(ego, seed, ())


def _object(f: _File, table: dict, index: int) -> ObjectTrack:
    after = 0
    for _ in range(index + 1):
        after = f.line_of("[objects]", after)
    unknown = sorted(set(table) - _OBJECT_KEYS)
    if unknown:
        raise f.error(
            unknown[0],
            f"unknown objects key {unknown[0]!r} (expected {', '.join(sorted(_OBJECT_KEYS))})",
            after - 1,
        )
    if not isinstance(table.get("id"), str) or not table["id"]:
        raise f.error(
            "objects", "every [[objects]] table needs an id (a shape's id in the scene)", after - 1
        )
    if "keyframes" in table and ("velocity" in table or "spin" in table):
        raise f.error("keyframes", "give keyframes or velocity/spin, not both", after - 1)
    velocity = tuple(_vector(f, table.get("velocity", [0, 0, 0]), 3, "velocity", after - 1))
    spin = tuple(_vector(f, table.get("spin", [0, 1, 0, 0]), 4, "spin", after - 1))
    if spin[3] != 0 and not any(spin[:3]):
        raise f.error("spin", "spin = [x, y, z, deg/s] needs a non-zero axis", after - 1)
    keys = (
        _keyframes(f, table["keyframes"], after - 1, f"object {table['id']!r}")
        if "keyframes" in table
        else ()
    )
    return ObjectTrack(table["id"], velocity, spin, keys, f.line_of("id", after - 1))


# --------------------------------------------------------------------------- applying
def _track(keys: tuple[Keyframe, ...], base: np.ndarray, name: str, camera: bool) -> Track:
    if keys[0].relative:
        mats = [base @ k.matrix if camera else _object_pose(base, k.matrix) for k in keys]
    else:
        mats = [k.matrix for k in keys]
    return Track(np.array([k.time for k in keys]), np.array(mats), name=name)


def _object_pose(base: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """A relative object keyframe: translate in world axes, rotate about its own origin."""
    m = base @ np.block([[offset[:3, :3], np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]])
    m[:3, 3] += offset[:3, 3]
    return m


def apply_motion(desc, spec: MotionSpec, span: tuple[float, float]):
    """``desc`` (a SceneDesc) with its camera and the named objects moving as ``spec``
    says over ``span`` (seconds: the exposure windows to cover)."""
    root = ET.fromstring(desc.xml)
    sensor, objects = desc.sensor, dict(desc.objects)
    f = _File(spec.path, spec.text)
    times = keyframe_times(span[0], span[1], KEY_DT)
    if spec.camera is not None:
        base = sensor.camera.matrix_at(0.0)
        if spec.camera.ego is not None:
            rng = np.random.default_rng(np.random.SeedSequence([spec.camera.seed, 0xE60]))
            mats = ego_poses(spec.camera.ego, base, times, rng, t_ref=0.0)
            track = Track(times, mats, name=f"{spec.path} [camera]")
        else:
            track = _track(spec.camera.keyframes, base, f"{spec.path} [camera]", camera=True)
        if not track.stretch_is_identity():
            raise f.error("camera", "the camera's motion must be rigid (no scale)")
        sensor = dataclasses.replace(sensor, camera=track)
    shapes = {el.attrib["id"]: el for el in root.iter("shape") if "id" in el.attrib}
    grouped = {
        id(c)
        for g in root.iter("shape")
        if g.attrib.get("type") == "shapegroup"
        for c in g.iter()
        if c is not g
    }
    for obj in spec.objects:
        el = shapes.get(obj.id)
        if el is None or id(el) in grouped or el.attrib.get("type") == "shapegroup":
            raise RssimError(
                f"{spec.path}:{obj.line}: no shape or instance id={obj.id!r} in {desc.path}"
                + (
                    " (shapes inside a shapegroup cannot move: move the instance)"
                    if el is not None
                    else ""
                )
            )
        statics = [c for c in el if c.tag == "transform" and c.attrib.get("name") == "to_world"]
        base = parse_transform(statics[0], desc.path) if statics else np.eye(4)
        if obj.keyframes:
            track = _track(obj.keyframes, base, f"{spec.path}:{obj.line}", camera=False)
        else:
            axis = np.asarray(obj.spin[:3])
            sub = keyframe_times(span[0], span[1], KEY_DT if obj.spin[3] else math.inf)
            poses = [
                _object_pose(
                    base,
                    _translation(np.asarray(obj.velocity) * t)
                    @ _rotation(np.array([*axis, obj.spin[3] * t])),
                )
                for t in sub
            ]
            track = Track(sub, np.array(poses), name=f"{spec.path}:{obj.line}")
        objects[obj.id] = track
        _set_static(el, track.matrices[0])
    xml = ET.tostring(root, encoding="unicode")
    return dataclasses.replace(desc, sensor=sensor, objects=objects, xml=xml)


def _translation(v: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = v
    return m


def _matrix_element(m: np.ndarray, tag_attrs: dict) -> ET.Element:
    el = ET.Element("transform", tag_attrs)
    ET.SubElement(el, "matrix", {"value": " ".join(repr(float(v)) for v in np.asarray(m).ravel())})
    return el


def _set_static(owner: ET.Element, m: np.ndarray) -> None:
    """Replace ``owner``'s to_world by the matrix ``m`` (the track's first pose)."""
    old = [c for c in owner if c.tag == "transform" and c.attrib.get("name") == "to_world"]
    at = list(owner).index(old[0]) if old else 0
    for c in old:
        owner.remove(c)
    owner.insert(at, _matrix_element(m, {"name": "to_world"}))


def scene_xml_with_motion(desc) -> str:
    """The description's scene as rssim XML with its tracks as ``<animation>`` elements:
    rendering it reproduces the motion without the motion file."""
    root = ET.fromstring(desc.xml)
    sensor = root.find("sensor")
    assert sensor is not None  # a loaded description has a sensor
    targets = [(sensor, desc.sensor.camera)]
    shapes = {el.attrib.get("id"): el for el in root.iter("shape")}
    targets += [
        (shapes[oid], track) for oid, track in sorted(desc.objects.items()) if oid in shapes
    ]
    for owner, track in targets:
        old = [c for c in owner if c.tag == "transform" and c.attrib.get("name") == "to_world"]
        at = list(owner).index(old[0]) if old else 0
        for c in old:
            owner.remove(c)
        anim = ET.Element("animation", {"name": "to_world"})
        for t, m in zip(track.times, track.matrices):
            key = _matrix_element(m, {"time": repr(float(t))})
            anim.append(key)
        owner.insert(at, anim)
    return (
        "<!-- written by rssim render with a motion file: the scene as it moved; render it as is -->\n"
        + ET.tostring(copy.deepcopy(root), encoding="unicode")
        + "\n"
    )


def motion_record(spec: MotionSpec, desc) -> dict:
    """meta.json's ``motion``: the file, what it set moving and how."""
    import hashlib

    from .ego_motion import summary

    cam = spec.camera
    camera = (
        None
        if cam is None
        else (
            {"preset": summary(cam.ego), "seed": cam.seed}
            if cam.ego is not None
            else {"keyframes": len(cam.keyframes), "relative": cam.keyframes[0].relative}
        )
    )
    return {
        "file": str(spec.path.resolve()),
        "sha256": hashlib.sha256(spec.text.encode()).hexdigest(),
        "camera": camera,
        "objects": {
            o.id: {
                "velocity": list(o.velocity),
                "spin": list(o.spin),
                "keyframes": len(o.keyframes),
            }
            for o in spec.objects
        },
        "note": "scene.xml in this folder holds the resolved keyframes and reproduces the render",
    }
