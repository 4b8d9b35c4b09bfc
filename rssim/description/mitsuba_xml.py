"""Mitsuba 3 XML elements as rssim reads them (no drjit): parsing with file and line
numbers, transforms, typed parameters, finite numbers.

Every message names ``file:line: <element>`` (`describe`).  Whole scenes -- includes,
search paths, defaults, versions -- are `rssim.description.scene_source`.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.parsers import expat

import numpy as np
import trimesh.transformations as tf

from ..errors import RssimError

#: the largest XML file read (Mitsuba's public scenes are under 1 MiB; meshes live in files of their own)
MAX_XML_BYTES = 64 << 20


def parse_xml(path: Path) -> ET.Element:
    """Parse XML with ElementTree's builder fed by expat, which knows line numbers.

    Each element's (file, line) goes to ``_WHERE`` (keyed by ``id(el)``) for messages, so
    elements of included files keep pointing at their own file.
    """
    builder = ET.TreeBuilder()
    parser = expat.ParserCreate()
    where: dict[int, tuple[Path, int]] = {}

    def start(tag, attrs):
        el = builder.start(tag, attrs)
        where[id(el)] = (path, parser.CurrentLineNumber)

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    try:
        if not path.is_file():  # /dev/zero, a FIFO or a folder would be read without end
            raise RssimError(f"{path}: cannot read scene: not a regular file")
        with open(path, "rb") as f:
            data = f.read(MAX_XML_BYTES + 1)
    except OSError as e:
        raise RssimError(f"{path}: cannot read scene: {e.strerror}")
    if len(data) > MAX_XML_BYTES:
        raise RssimError(f"{path}: larger than {MAX_XML_BYTES >> 20} MiB: not a scene file")
    try:
        parser.Parse(data, True)
    except expat.ExpatError as e:
        raise RssimError(f"{path}:{e.lineno}: malformed XML: {expat.ErrorString(e.code)}")
    root = builder.close()
    _WHERE.update(where)
    return root


_WHERE: dict[int, tuple[Path, int]] = {}


def source_of(el: ET.Element) -> Path | None:
    """The file an element was read from (None for elements rssim made)."""
    return _WHERE[id(el)][0] if id(el) in _WHERE else None


def describe(path: Path, el: ET.Element) -> str:
    """``scene.xml:12: <float name="fov">`` for error messages (the element's own file
    when it came from an included one, else ``path``)."""
    attrs = " ".join(f'{k}="{el.attrib[k]}"' for k in ("type", "name", "id") if k in el.attrib)
    file, line = _WHERE.get(id(el), (path, None))
    loc = f"{file}:{line}" if line else str(file)
    return f"{loc}: <{el.tag}{' ' + attrs if attrs else ''}>"


def _floats(text: str, n: int | None, path: Path, el: ET.Element, what: str) -> np.ndarray:
    parts = [p for p in re.split(r"[,\s]+", text.strip()) if p]
    try:
        vals = np.array([float(p) for p in parts])
    except ValueError:
        raise RssimError(f"{describe(path, el)}: {what} {text!r} is not a list of numbers")
    if n is not None and len(vals) != n:
        raise RssimError(f"{describe(path, el)}: {what} needs {n} numbers, got {text!r}")
    return vals


def _vec3(el: ET.Element, path: Path, default: float) -> np.ndarray:
    if "value" in el.attrib:
        v = _floats(el.attrib["value"], None, path, el, "value")
        if len(v) == 1:
            return np.repeat(v, 3)
        if len(v) != 3:
            raise RssimError(f"{describe(path, el)}: value needs 1 or 3 numbers")
        return v
    return np.array([float(number(el, k, path, default)) for k in "xyz"])


def number(el: ET.Element, key: str, path: Path, default: float | None = None) -> float:
    if key not in el.attrib:
        if default is None:
            raise RssimError(f"{describe(path, el)}: missing attribute {key!r}")
        return default
    try:
        return float(el.attrib[key])
    except ValueError:
        raise RssimError(f"{describe(path, el)}: {key}={el.attrib[key]!r} is not a number")


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula on the axis as given, as Mitsuba/drjit compute it (Mitsuba does
    not normalise a ``<rotate>`` axis, so neither do we: same XML, same matrix)."""
    x, y, z = axis
    s, c = np.sin(angle), np.cos(angle)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    m = np.eye(4)
    m[:3, :3] = c * np.eye(3) + s * k + (1 - c) * np.outer(axis, axis)
    return m


def parse_transform(el: ET.Element, path: Path) -> np.ndarray:
    """A Mitsuba ``<transform>`` element -> 4x4 matrix (later operations apply last)."""
    m = np.eye(4)
    for op in el:
        if op.tag == "translate":
            step = tf.translation_matrix(_vec3(op, path, 0.0))
        elif op.tag == "scale":
            step = np.diag(np.append(_vec3(op, path, 1.0), 1.0))
        elif op.tag == "rotate":
            axis = _vec3(op, path, 0.0)
            if np.linalg.norm(axis) == 0:
                raise RssimError(f"{describe(path, op)}: rotation axis is zero")
            step = _rotation(axis, np.radians(number(op, "angle", path)))
        elif op.tag == "matrix":
            v = _floats(op.attrib.get("value", ""), None, path, op, "value")
            if len(v) == 16:
                step = v.reshape(4, 4)
            elif len(v) == 9:
                step = np.eye(4)
                step[:3, :3] = v.reshape(3, 3)
            else:
                raise RssimError(f"{describe(path, op)}: matrix needs 9 or 16 numbers")
        elif op.tag == "lookat":
            o = _floats(op.attrib.get("origin", ""), 3, path, op, "origin")
            t = _floats(op.attrib.get("target", ""), 3, path, op, "target")
            up = _floats(op.attrib.get("up", "0 1 0"), 3, path, op, "up")
            d = t - o
            if np.linalg.norm(d) == 0:
                raise RssimError(f"{describe(path, op)}: origin equals target")
            d /= np.linalg.norm(d)
            left = np.cross(up, d)
            if np.linalg.norm(left) == 0:
                raise RssimError(f"{describe(path, op)}: up is parallel to the view direction")
            left /= np.linalg.norm(left)
            step = np.eye(4)
            step[:3, 0], step[:3, 1], step[:3, 2], step[:3, 3] = left, np.cross(d, left), d, o
        else:
            raise RssimError(f"{describe(path, op)}: unknown transform operation <{op.tag}>")
        m = step @ m
    return m


def param_children(el: ET.Element) -> dict[str, ET.Element]:
    return {
        c.attrib["name"]: c
        for c in el
        if c.tag in ("float", "integer", "string", "boolean") and "name" in c.attrib
    }


def param_value(params: dict, name: str, kind: type, default, path: Path):
    if name not in params:
        return default
    el = params[name]
    raw = el.attrib.get("value", "")
    if kind is str:
        return raw
    try:
        v = kind(float(raw)) if kind is int else kind(raw)
    except (ValueError, OverflowError):
        raise RssimError(f"{describe(path, el)}: value {raw!r} is not a number")
    if kind is int and float(raw) != int(float(raw)):
        raise RssimError(f"{describe(path, el)}: value {raw!r} is not an integer")
    return v


#: attributes that hold numbers, by element (Mitsuba 3's XML schema)
NUMERIC_ATTRIBUTES = {
    "float": ("value",),
    "integer": ("value",),
    "rgb": ("value",),
    "spectrum": ("value",),
    "point": ("value", "x", "y", "z"),
    "vector": ("value", "x", "y", "z"),
    "translate": ("value", "x", "y", "z"),
    "scale": ("value", "x", "y", "z"),
    "rotate": ("value", "x", "y", "z", "angle"),
    "matrix": ("value",),
    "lookat": ("origin", "target", "up"),
    "transform": ("time",),
    "blackbody": ("temperature",),
}


#: the largest finite float32: Mitsuba's scene values are single precision
FLOAT32_MAX = float(np.finfo(np.float32).max)


def check_finite(root: ET.Element, path: Path) -> None:
    """Reject NaN and infinity in every numeric attribute (after ``$name`` substitution,
    so ``-D`` values are covered), and values that overflow float32 (Mitsuba's single
    precision: 1e39 becomes infinity there): Mitsuba and numpy would render garbage or
    fail deep inside with a traceback."""
    for el in root.iter():
        for key in NUMERIC_ATTRIBUTES.get(el.tag, ()):
            raw = el.attrib.get(key)
            if raw is None:
                continue
            for token in re.split(r"[,:\s]+", raw.strip()):
                try:
                    bad = not abs(float(token)) <= FLOAT32_MAX
                except ValueError:
                    continue  # not a number (a hex colour, a name): Mitsuba judges it
                if bad:
                    raise RssimError(
                        f"{describe(path, el)}: {key}={raw!r} is not a finite number in float32"
                    )
