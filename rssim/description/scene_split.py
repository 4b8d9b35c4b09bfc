"""A scene's XML cut into its static part and one part per moving object (no drjit).

Exact object motion (`rssim.backend.object_scenes`) loads each part as its own Mitsuba
scene.  The static part keeps everything but the moving shapes; an object's part holds
its shapes and only the top-level definitions they refer to (``<ref id>``, transitively),
so no texture is loaded twice unless two parts use it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from .scene import SceneDesc

#: top-level elements that only a full scene needs
_SCENE_ONLY = ("sensor", "integrator", "emitter")


def object_groups(desc: SceneDesc) -> list[list[str]]:
    """Animated ids grouped by identical tracks (one rigid object each), in id order."""
    groups: dict[bytes, list[str]] = {}
    for oid in sorted(desc.objects):
        track = desc.objects[oid]
        groups.setdefault(track.times.tobytes() + track.matrices.tobytes(), []).append(oid)
    return list(groups.values())


def _top_shapes(root: ET.Element, ids) -> list[ET.Element]:
    return [el for el in root if el.tag == "shape" and el.attrib.get("id") in ids]


def moving_emitters(desc: SceneDesc) -> list[str]:
    """Ids of moving shapes that carry an area emitter (exact motion moves no light)."""
    root = ET.fromstring(desc.xml)
    return [
        el.attrib["id"] for el in _top_shapes(root, desc.objects) if el.find("emitter") is not None
    ]


def static_xml(desc: SceneDesc) -> str:
    """The scene without its moving shapes (sensor, integrator and emitters kept)."""
    root = ET.fromstring(desc.xml)
    for el in _top_shapes(root, desc.objects):
        root.remove(el)
    return ET.tostring(root, encoding="unicode")


def object_xml(desc: SceneDesc, ids) -> str:
    """A scene of the shapes ``ids`` and the definitions they refer to, nothing else."""
    root = ET.fromstring(desc.xml)
    defs = {el.attrib["id"]: el for el in root if "id" in el.attrib and el.tag not in _SCENE_ONLY}
    keep = {id(el) for el in _top_shapes(root, ids)}
    todo = [el for el in root if id(el) in keep]
    while todo:
        for ref in todo.pop().iter("ref"):
            target = defs.get(ref.attrib.get("id", ""))
            if target is not None and id(target) not in keep:
                keep.add(id(target))
                todo.append(target)
    for el in list(root):
        if id(el) not in keep:
            root.remove(el)
    return ET.tostring(root, encoding="unicode")
