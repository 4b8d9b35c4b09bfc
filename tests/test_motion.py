"""Keyframe interpolation and the transform parser (pure description layer)."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import trimesh.transformations as tf

from rssim.description.motion import Track
from rssim.description.scene import parse_transform
from rssim.errors import RssimError


def rigid(angle_deg, axis, t, scale=1.0):
    m = tf.rotation_matrix(np.radians(angle_deg), axis) @ np.diag([scale, scale, scale, 1.0])
    m[:3, 3] = t
    return m


def test_endpoints_and_hold():
    a, b = rigid(0, [0, 1, 0], [0, 0, 0]), rigid(90, [0, 1, 0], [2, 0, 0], 2.0)
    tr = Track([1.0, 3.0], [a, b])
    assert np.allclose(tr.matrix_at(1.0), a) and np.allclose(tr.matrix_at(3.0), b)
    assert np.allclose(tr.matrix_at(-5.0), a) and np.allclose(tr.matrix_at(9.0), b)
    assert tr.covers(1.5, 2.5) and not tr.covers(0.5, 2.0)


def test_midpoint_is_slerp_lerp():
    a, b = rigid(0, [0, 0, 1], [0, 0, 0], 1.0), rigid(80, [0, 0, 1], [4, 2, 0], 3.0)
    m = Track([0.0, 1.0], [a, b]).matrix_at(0.25)
    assert np.allclose(m[:3, 3], [1.0, 0.5, 0.0])
    expected = rigid(20, [0, 0, 1], [1, 0.5, 0], 1.5)
    assert np.allclose(m, expected, atol=1e-12)


def test_uneven_spacing_and_shortest_path():
    keys = [rigid(a, [1, 0, 0], [0, 0, 0]) for a in (0, 170, 190)]
    tr = Track([0.0, 0.1, 1.0], keys)
    # 170 -> 190 degrees is a 20 degree step, not 340
    assert np.allclose(tr.matrix_at(0.55), rigid(180, [1, 0, 0], [0, 0, 0]), atol=1e-9)


def test_non_monotonic_times_rejected():
    with pytest.raises(RssimError, match="strictly increasing"):
        Track([0.0, 0.2, 0.1], [np.eye(4)] * 3)


def xml_transform(body: str) -> np.ndarray:
    return parse_transform(ET.fromstring(f"<transform>{body}</transform>"), Path("t.xml"))


def test_transform_order_is_mitsubas():
    # translate then rotate: the rotation applies to the translated point
    m = xml_transform('<translate x="1"/><rotate z="1" angle="90"/>')
    assert np.allclose(m @ [0, 0, 0, 1], [0, 1, 0, 1])
    m = xml_transform('<scale value="2"/><translate value="1 2 3"/>')
    assert np.allclose(m @ [1, 1, 1, 1], [3, 4, 5, 1])


def test_lookat_columns():
    m = xml_transform('<lookat origin="1, 2, 3" target="1, 2, 4" up="0, 1, 0"/>')
    assert np.allclose(m[:3, 2], [0, 0, 1]) and np.allclose(m[:3, 1], [0, 1, 0])
    assert np.allclose(m[:3, 0], [1, 0, 0]) and np.allclose(m[:3, 3], [1, 2, 3])


def test_bad_transform_ops():
    with pytest.raises(RssimError, match="unknown transform operation <shear>"):
        xml_transform('<shear value="1"/>')
    with pytest.raises(RssimError, match="not a number"):
        xml_transform('<translate x="abc"/>')
