"""Plain-Mitsuba references: the same scene through a built-in ``perspective`` sensor.

Used by tests (a rolling shutter with no line time and a tiny exposure must equal it)
and by benchmarks (rssim's cost against ``mi.render`` of the same samples).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mitsuba as mi
import numpy as np

from ..description.scene import SceneDesc
from .loading import enough_threads_to_load


def perspective_xml(desc: SceneDesc, time: float) -> str:
    """The scene's XML with its sensor replaced by ``perspective`` at the pose of ``time``.

    Moving objects stay at their first keyframe (released Mitsuba cannot move them), so
    Mitsuba may merge meshes as for any still scene.
    """
    root = ET.fromstring(desc.xml)
    old = root.find("sensor")
    assert old is not None  # a loaded description has a sensor
    m = desc.sensor.camera.matrix_at(time)
    film = desc.sensor.film
    sensor = ET.fromstring(f"""
      <sensor type="perspective">
        <float name="fov" value="{desc.sensor.fov!r}"/>
        <string name="fov_axis" value="x"/>
        <float name="principal_point_offset_x" value="{desc.sensor.optics.principal_point[0]!r}"/>
        <float name="principal_point_offset_y" value="{desc.sensor.optics.principal_point[1]!r}"/>
        <float name="near_clip" value="{desc.sensor.near_clip!r}"/>
        <float name="far_clip" value="{desc.sensor.far_clip!r}"/>
        <transform name="to_world"><matrix value="{" ".join(repr(float(v)) for v in m.ravel())}"/></transform>
        <sampler type="independent"/>
        <film type="hdrfilm"><integer name="width" value="{film.width}"/>
          <integer name="height" value="{film.height}"/><rfilter type="box"/></film>
      </sensor>""")
    root.insert(list(root).index(old), sensor)
    root.remove(old)
    return ET.tostring(root, encoding="unicode")


def perspective_scene(desc: SceneDesc, time: float) -> mi.Scene:
    with enough_threads_to_load():
        return mi.load_string(perspective_xml(desc, time), optimize=True)


def render_perspective(scene: mi.Scene, spp: int, seed: int = 0) -> np.ndarray:
    """(H, W, 3) float32 linear RGB from ``mi.render``."""
    return np.array(mi.render(scene, spp=spp, seed=seed), dtype=np.float32)[..., :3]
