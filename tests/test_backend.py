"""The Mitsuba side: the sensor plugin's per-ray camera, the XML transform parser against
Mitsuba's own, and the plugin inside plain ``mi.render``."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import trimesh.transformations as tf

from rssim_testing import EDGE, edge_profile_stats


def test_transform_parser_matches_mitsuba(variant):
    import mitsuba as mi

    from rssim.description.scene import parse_transform

    body = (
        '<translate x="1" y="-2" z="0.5"/><rotate x="0.3" y="1" z="0.2" angle="37"/>'
        '<scale x="2" y="1" z="0.5"/><lookat origin="1, 2, 3" target="0, 1, -1" up="0, 0, 1"/>'
        '<matrix value="1 0 0 0.5  0 1 0 0  0 0 1 -1  0 0 0 1"/>'
    )
    scene = mi.load_string(
        f'<scene version="3.0.0"><shape type="sphere" id="s">'
        f'<transform name="to_world">{body}</transform></shape></scene>'
    )
    theirs = np.array(mi.traverse(scene)["s.to_world"].matrix, dtype=np.float64).reshape(4, 4)
    ours = parse_transform(ET.fromstring(f"<transform>{body}</transform>"), Path("x.xml"))
    np.testing.assert_allclose(ours, theirs, atol=1e-5)


def test_sensor_camera_matches_track(variant):
    import mitsuba as mi

    from rssim.backend.renderer import Renderer
    from rssim.description.motion import Track
    from rssim.description.scene import load_scene_description

    r = Renderer(load_scene_description(EDGE))
    keys = [
        tf.rotation_matrix(np.radians(a), [0.2, 1, 0.1]) @ tf.translation_matrix(t)
        for a, t in ((0, [0, 0, 0]), (50, [1, 2, 3]), (65, [1, 0, 3]))
    ]
    track = Track([0.0, 0.1, 0.5], keys)
    r.sensor.set_motion(track)
    times = np.array([-0.1, 0.0, 0.03, 0.1, 0.2, 0.45, 0.7])
    rot, pos = r.sensor.camera_at(mi.Float(times.astype(np.float32)))
    rot = np.array(rot)  # (3, 3, n)
    pos = np.array(pos)  # (3, n)
    for i, t in enumerate(times):
        m = track.matrix_at(t)
        np.testing.assert_allclose(rot[:, :, i], m[:3, :3], atol=2e-5)
        np.testing.assert_allclose(pos[:, i], m[:3, 3], atol=2e-5)


def test_plugin_in_plain_mi_render_has_rs_skew(variant):
    """Used by plain mi.render, the plugin maps each ray's time sample into its line window."""
    import mitsuba as mi

    from rssim.backend.loading import load_mitsuba_scene
    from rssim.description.scene import load_scene_description
    from rssim.description.timing import STREAMS

    desc = load_scene_description(EDGE)
    scene = load_mitsuba_scene(desc)
    sensor = scene.sensors()[0]
    sensor.set_motion(desc.sensor.camera)
    sensor.set_stream(STREAMS["rs_blur"], 1)
    img = np.array(mi.render(scene, spp=64))
    pos, _ = edge_profile_stats(img)
    slope = np.polyfit(np.arange(len(pos)), pos, 1)[0]
    u = desc.sensor.K[0, 0] * 10 / 2
    assert slope == pytest.approx(u * 4e-4, rel=0.02)


@pytest.mark.slow
def test_scalar_variant_renders_the_same_skew(variant, tmp_path):
    """The scalar_rgb fallback (mi.render per time slice) agrees with the wavefront path."""
    import subprocess
    import sys

    from rssim.io import read_exr
    from rssim_testing import ROOT, render

    # the plane (10 m/s) is centred in view at t_1 = 1/15 s
    defines = dict(width=16, height=48, fov=20, plane_x0=-2 / 3, plane_x1=4 / 3, cam_x0=0, cam_x1=0)
    args = [f"-D{k}={v}" for k, v in defines.items()]
    out = tmp_path / "scalar"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "rssim",
            "render",
            str(EDGE),
            "--out",
            str(out),
            "--variant",
            "scalar_rgb",
            "--start-frame",
            "1",
            "--spp",
            "4",
            "--streams",
            "rs_blur",
            "--no-progress",
            *args,
        ],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    scalar = read_exr(out / "rs_blur" / "00001.exr")
    llvm = render(tmp_path / "llvm", EDGE, ["rs_blur"], frame=1, spp=64, **defines)["rs_blur"]
    ps, _ = edge_profile_stats(scalar)
    pl, _ = edge_profile_stats(llvm)
    rows = np.arange(len(ps))
    # at 4 spp a 16 px row's edge is noisy: the slope's standard deviation is ~2.7 % (measured
    # over 12 seeds), so 8 % is three of them; the 64-spp wavefront render is the reference
    assert np.polyfit(rows, ps, 1)[0] == pytest.approx(np.polyfit(rows, pl, 1)[0], rel=0.08)
    assert abs(np.mean(ps - pl)) < 0.1


SIDE_CUBE = """<scene version="3.0.0">
  <sensor type="rolling_shutter"><float name="fov" value="60"/>
    <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/></film>
  </sensor>
  <shape type="cube" id="box"><bsdf type="diffuse"/>
    <animation name="to_world">
      <transform time="0"><translate x="{x}" z="{z0}"/></transform>
      <transform time="1"><translate x="{x}" z="{z1}"/></transform>
    </animation>
  </shape>
</scene>"""


@pytest.mark.parametrize("x, z0, expect", [(15, 0, "small"), (0, 4, "real")])
def test_object_speed_bound_uses_visible_depth(variant, tmp_path, x, z0, expect):
    """A box beside the camera that straddles its plane (never in view: 15 m aside) must
    not be bounded as if it touched the lens (it was: z clamped to the near clip, 512
    slices); a box in front still gets at least its true image speed f v / z."""
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    path = tmp_path / "s.xml"
    path.write_text(SIDE_CUBE.format(x=x, z0=z0, z1=z0 + 10))  # 10 m/s along the axis
    r = Renderer(load_scene_description(path, {}), object_motion="slices")  # the bound sizes slices
    f = r.desc.sensor.K[0, 0]
    bound = r.motion.image_speed_bound(0.0, 0.05)
    if expect == "small":  # nearest box point 14 m away, seen within the frustum's 40 deg
        assert bound < f * 10 / (14 * np.cos(np.radians(40))) * 1.01, bound
    else:  # corners at depth 3, 1 m off axis: |dx/dt| = f X v / z^2
        assert bound >= f * 1 * 10 / 3**2, bound


def test_street_textures_stand_upright(variant, tmp_path):
    """A wall built like the street's facades, signs and posters (`snippets.textured` on a
    rectangle turned to face the street) shows its image's first row at the top, unmirrored,
    from either side of the street."""
    import mitsuba as mi

    from rssim.dataset.procedural.snippets import pose, shape, static, textured
    from rssim.description.ego_motion import rotation_y
    from rssim.io import write_png8

    (tmp_path / "assets").mkdir()
    img = np.zeros((8, 8, 3), np.uint8)
    img[:4, :4] = 255  # white only in the image's top-left quarter
    write_png8(tmp_path / "assets" / "quad.png", img)
    for side in (-1, 1):  # the facade helpers' convention: a wall at x = side*4 faces the street
        wall = shape(
            "rectangle",
            static(pose(rotation_y(-side * np.pi / 2), [side * 4, 0, 0], [1, 1, 1])),
            textured("quad.png"),
        )
        xml = (
            f'<scene version="3.0.0"><integrator type="direct"/><emitter type="constant"/>'
            f'<sensor type="perspective"><float name="fov" value="20"/><transform name="to_world">'
            f'<lookat origin="0, 0, 0" target="{side}, 0, 0" up="0, 1, 0"/></transform>'
            f'<film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/>'
            f"</film></sensor>{wall}</scene>"
        )
        (tmp_path / "s.xml").write_text(xml)
        out = np.array(mi.render(mi.load_file(str(tmp_path / "s.xml")), spp=4))[..., 0]
        quads = [
            out[:12, :12].mean(),
            out[:12, -12:].mean(),
            out[-12:, :12].mean(),
            out[-12:, -12:].mean(),
        ]
        assert quads[0] > 0.5 > max(quads[1:]), (side, quads)


def test_multijitter_counts_are_kept_by_mitsuba(variant):
    """Each pixel's spp samples come from a multijitter pattern Mitsuba does not round."""
    import mitsuba as mi

    from rssim.backend.sampling import multijitter_count

    for spp in range(1, 50):
        count = multijitter_count(spp)
        assert count % spp == 0
        assert mi.load_dict({"type": "multijitter", "sample_count": count}).sample_count() == count
    assert multijitter_count(16) == 16 and multijitter_count(32) == 64


@pytest.mark.parametrize("n,chunk", [(76800, 262144), (307200, 262144), (10, 3), (1, 5), (9, 3)])
def test_wavefronts_cover_once_in_the_fewest_launches_of_one_size(n, chunk):
    from rssim.backend.sampling import wavefronts

    parts = wavefronts(n, chunk)
    assert len(parts) == -(-n // chunk)
    assert len({size for _, _, size in parts}) == 1 and parts[0][2] <= chunk
    assert [p0 for p0, _, _ in parts[1:]] == [p1 for _, p1, _ in parts[:-1]]
    assert parts[0][0] == 0 and parts[-1][1] == n
    assert all(0 < p1 - p0 <= size for p0, p1, size in parts)
