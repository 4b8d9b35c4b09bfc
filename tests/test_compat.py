"""Any scene Mitsuba renders, rssim renders (issue #16): the compatibility corpus.

tests/data/compat/ holds scenes written for the project: nested includes, a <path>
search folder, refs across includes, defaults overridden with -D, a perspective camera
with every parameter set, a thin-lens camera and an old (0.6.0) scene.  Each loads in
plain Mitsuba and renders through `rssim render`; `rssim check` must report the camera,
film and shapes Mitsuba builds from the original file.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from rssim.cli import main
from rssim_testing import EDGE, ROOT, edge_profile_stats, one_line_error

COMPAT = ROOT / "tests" / "data" / "compat"
CORPUS = {"main.xml": {"res": "24"}, "thinlens.xml": {}, "old/legacy.xml": {}}


def _mitsuba_facts(path, defines):
    import mitsuba as mi

    scene = mi.load_file(str(path), **defines)
    sensor = scene.sensors()[0]
    film = sensor.film()
    shapes = sorted(
        [sh.id(), [float(v) for v in sh.bbox().min], [float(v) for v in sh.bbox().max]]
        for sh in scene.shapes()
    )
    return (
        scene,
        sensor,
        {
            "size": list(film.size()),
            "crop_offset": list(film.crop_offset()),
            "crop_size": list(film.crop_size()),
        },
        shapes,
    )


@pytest.mark.parametrize("name", sorted(CORPUS))
def test_rssim_sees_what_mitsuba_loads(variant, name):
    import mitsuba as mi

    from rssim.backend.loading import load_mitsuba_scene
    from rssim.commands.check import scene_facts
    from rssim.description.camera import MITSUBA_TO_OPENCV
    from rssim.description.scene import load_scene_description

    path, defines = COMPAT / name, CORPUS[name]
    scene, sensor, film, shapes = _mitsuba_facts(path, defines)
    desc = load_scene_description(path, defines)
    ours = scene_facts(desc, load_mitsuba_scene(desc))
    assert {k: ours["film"][k] for k in film} == film
    assert [s[0] for s in ours["shapes"]] == [s[0] for s in shapes]
    np.testing.assert_allclose([s[1:] for s in ours["shapes"]], [s[1:] for s in shapes], atol=1e-5)
    assert ours["emitters"] == len(scene.emitters())
    # the camera: ray directions through a grid of film positions (the crop window is
    # Mitsuba's sample space) against rssim's K and pose
    (ox, oy), (cw, ch) = film["crop_offset"], film["crop_size"]
    u, v = np.meshgrid(np.linspace(0.05, 0.95, 5), np.linspace(0.05, 0.95, 4))
    u, v = u.ravel(), v.ravel()
    ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(u, v), mi.Point2f(0.5, 0.5))
    theirs = np.array(ray.d).T
    K = np.array(ours["sensor"]["K"])
    x, y = ox + u * cw, oy + v * ch
    local = np.stack([(x - K[0, 2]) / K[0, 0], (y - K[1, 2]) / K[1, 1], np.ones_like(x)], 1)
    c2w = np.array(ours["sensor"]["camera_to_world_t0"]) @ MITSUBA_TO_OPENCV  # OpenCV camera axes
    d = local @ c2w[:3, :3].T
    np.testing.assert_allclose(d / np.linalg.norm(d, axis=1, keepdims=True), theirs, atol=2e-5)


@pytest.mark.parametrize(
    "name, extra",
    [
        ("main.xml", ["-D", "res=32"]),
        ("thinlens.xml", []),
        ("old/legacy.xml", ["--streams", "rs_blur,gs_sharp,rs_sharp"]),
    ],
)
def test_corpus_renders(variant, tmp_path, name, extra):
    from rssim.io import read_exr

    out = tmp_path / "o"
    assert (
        main(
            ["render", str(COMPAT / name), "--out", str(out), "--spp", "2", "--no-progress", *extra]
        )
        == 0
    )
    img = read_exr(out / "rs_blur" / "00000.exr")
    assert np.isfinite(img).all() and img.mean() > 0


def test_film_formats_are_written(variant, tmp_path):
    import OpenEXR

    out = tmp_path / "o"
    assert (
        main(["render", str(COMPAT / "main.xml"), "--out", str(out), "--spp", "1", "--no-progress"])
        == 0
    )
    with OpenEXR.File(str(out / "rs_blur" / "00000.exr")) as f:
        channels = f.channels()
        assert list(channels) == ["RGB"] and channels["RGB"].pixels.dtype == np.float16
        assert channels["RGB"].pixels.shape == (16, 20, 3)  # the crop window


THIN_EDGE = """<scene version="3.0.0">
  <default name="depth" value="2"/>
  <integrator type="path"><integer name="max_depth" value="1"/></integrator>
  <sensor type="thinlens">
    <float name="fov" value="40"/>
    <float name="aperture_radius" value="0.1"/>
    <float name="focus_distance" value="2"/>
    <transform name="to_world"><lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="128"/></sampler>
    <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="24"/>
      <rfilter type="box"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><rotate y="1" angle="180"/><scale value="10"/><translate z="$depth"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
    <emitter type="area"><texture type="bitmap" name="radiance">
      <string name="filename" value="EDGE_PNG"/><string name="filter_type" value="nearest"/>
      <boolean name="raw" value="true"/></texture></emitter>
  </shape>
</scene>"""


@pytest.mark.parametrize("depth", [2.0, 4.0])
def test_thin_lens_circle_of_confusion(variant, tmp_path, depth):
    """An edge at the focus distance stays sharp; one at depth d blurs into the image of the
    aperture disk, radius R = f a |1/d - 1/s| px, whose edge profile has variance R^2/4
    (+ 2/12 from box pixels and differencing) -- in rolling and global streams alike."""
    from rssim.description.camera import intrinsics
    from rssim_testing import render

    scene = tmp_path / "thin.xml"
    scene.write_text(THIN_EDGE.replace("EDGE_PNG", str(EDGE.parent / "edge.png")))
    imgs = render(tmp_path / "o", scene, ["rs_blur", "gs_sharp"], frame=0, depth=depth)
    f = intrinsics(40, "x", 64, 24)[0, 0]
    radius = f * 0.1 * abs(1 / depth - 1 / 2.0)
    for stream, img in imgs.items():
        _, var = edge_profile_stats(img)
        measured = np.sqrt(max(4 * (np.mean(var) - 2 / 12), 0.0))
        assert measured == pytest.approx(radius, abs=0.15 + 0.05 * radius), (
            stream,
            measured,
            radius,
        )


def test_thin_lens_matches_mitsubas_thinlens(variant, tmp_path):
    """The same thin-lens scene through Mitsuba's thinlens camera and rssim's rs_blur of a
    still camera: equal expected images (per-pixel mean difference within noise)."""
    import mitsuba as mi

    from rssim_testing import render

    scene = tmp_path / "thin.xml"
    scene.write_text(THIN_EDGE.replace("EDGE_PNG", str(EDGE.parent / "edge.png")))
    ours = render(tmp_path / "o", scene, ["rs_blur"], frame=0, spp=256, depth=3.0)["rs_blur"]
    ref = np.array(mi.render(mi.load_file(str(scene), depth="3.0"), spp=256), dtype=np.float64)[
        ..., :3
    ]
    p = np.clip(ref.mean(2), 0, 1)
    var = 2 * p * (1 - p) / 256  # two independent 256-sample estimates of a 0/1 radiance
    col_diff = (ours - ref).mean(2).mean(0)
    col_se = np.sqrt(var.sum(0)) / var.shape[0]
    assert np.all(np.abs(col_diff) < 4 * col_se + 1e-3), (col_diff, col_se)  # column profiles agree
    assert abs(col_diff.mean()) < 4 * np.sqrt((col_se**2).sum()) / len(col_se) + 1e-3


# --------------------------------------------------------------------------- bad input
def _error(capsys, argv, *words):
    one_line_error(capsys, argv, *words)


SCENE = (
    '<scene version="3.0.0">{body}<sensor type="perspective"><film type="hdrfilm">'
    '<integer name="width" value="8"/><integer name="height" value="6"/></film></sensor></scene>'
)


@pytest.mark.parametrize(
    "files, words",
    [
        (
            {
                "s.xml": SCENE.format(body='<include filename="a.xml"/>'),
                "a.xml": '<scene version="3.0.0"><include filename="s.xml"/></scene>',
            },
            ["a.xml:1", "include cycle"],
        ),
        (
            {"s.xml": SCENE.format(body='\n<include filename="parts/none.xml"/>')},
            ["s.xml:2", "none.xml", "not found"],
        ),
        (
            {"s.xml": SCENE.format(body='\n\n<path value="no_such_folder"/>')},
            ["s.xml:3", "<path", "no_such_folder"],
        ),
        (
            {
                "s.xml": SCENE.format(body='<include filename="a.xml"/>'),
                "a.xml": '<scene version="3.0.0">\n<shape type="obj">'
                '<string name="filename" value="gone.obj"/></shape></scene>',
            },
            ["a.xml:2", "gone.obj"],
        ),
        (
            {
                "s.xml": SCENE.format(
                    body='<bsdf type="diffuse" id="x"/><include filename="a.xml"/>'
                ),
                "a.xml": '<scene version="3.0.0">\n<bsdf type="diffuse" id="x"/></scene>',
            },
            ["a.xml:2", "duplicate id 'x'"],
        ),
        # issue #24 item 4: read without a size cap until MemoryError
        (
            {"s.xml": SCENE.format(body='<include filename="/dev/zero"/>')},
            ["/dev/zero", "not a regular file"],
        ),
    ],
)
def test_bad_includes_and_paths(variant, tmp_path, capsys, files, words):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    out = tmp_path / "out"
    _error(capsys, ["render", str(tmp_path / "s.xml"), "--out", str(out), "--no-progress"], *words)
    assert not out.exists()


def test_include_resolves_against_the_including_file_not_the_working_directory(
    variant, tmp_path, monkeypatch
):
    """A decoy inc.xml in the working directory must not be rendered (#14 item 7)."""
    from rssim.description.scene import load_scene_description

    scenes, cwd = tmp_path / "scenes", tmp_path / "cwd"
    scenes.mkdir()
    cwd.mkdir()
    (scenes / "s.xml").write_text(SCENE.format(body='<include filename="inc.xml"/>'))
    (scenes / "inc.xml").write_text(
        '<scene version="3.0.0"><shape type="sphere" id="right"/></scene>'
    )
    (cwd / "inc.xml").write_text('<scene version="3.0.0"><shape type="sphere" id="decoy"/></scene>')
    monkeypatch.chdir(cwd)
    desc = load_scene_description(scenes / "s.xml")
    assert 'id="right"' in desc.xml and "decoy" not in desc.xml
    os.chdir(ROOT)


# --------------------------------------------------------------------------- --motion
STATIC = ROOT / "scenes" / "analytic" / "static_textured.xml"
SMALL = ["-D", "width=32", "-D", "height=24", "--spp", "2", "--no-progress"]


def test_motion_preset_moves_a_still_scene_and_scene_xml_reproduces_it(variant, tmp_path):
    import json

    motion = tmp_path / "m.toml"
    motion.write_text('[camera]\npreset = "panning"\npan_rate = 120\nseed = 4\n')
    out, again = tmp_path / "o", tmp_path / "again"
    assert (
        main(
            [
                "render",
                str(STATIC),
                "--out",
                str(out),
                "--motion",
                str(motion),
                "--frames",
                "2",
                *SMALL,
            ]
        )
        == 0
    )
    meta = json.loads((out / "meta.json").read_text())
    assert meta["scene"] == "scene.xml" and meta["motion"]["camera"]["preset"]["pan_rate"] == 120
    poses = [np.array(f["camera_to_world"]) for f in meta["per_frame"]]
    yaw = np.degrees(
        np.arctan2(poses[1][0, 2], poses[1][2, 2]) - np.arctan2(poses[0][0, 2], poses[0][2, 2])
    )
    assert abs(abs(yaw) - 120 / 15) < 2.0  # one frame period of the pan (plus shake)
    assert (
        main(
            [
                "render",
                str(out / "scene.xml"),
                "--out",
                str(again),
                "--frames",
                "2",
                "--spp",
                "2",
                "--no-progress",
            ]
        )
        == 0
    )
    for f in ("rs_blur/00000.exr", "gs_sharp/00001.exr"):
        assert (out / f).read_bytes() == (again / f).read_bytes(), f


def test_motion_object_velocity_and_relative_camera_keyframes(variant, tmp_path):
    import json

    scene = tmp_path / "s.xml"
    scene.write_text(
        SCENE.format(
            body='<shape type="sphere" id="ball"><transform name="to_world">'
            '<translate x="1" z="5"/></transform></shape>'
            '<emitter type="constant"/>'
        )
    )
    motion = tmp_path / "m.toml"
    motion.write_text(
        "[camera]\nkeyframes = [{time = 0, translate = [0, 0, 0]},\n"
        "             {time = 1, translate = [0, 0, 2]}]\n\n"
        '[[objects]]\nid = "ball"\nvelocity = [3, 0, 0]\n'
    )
    out = tmp_path / "o"
    assert (
        main(
            [
                "render",
                str(scene),
                "--out",
                str(out),
                "--motion",
                str(motion),
                "--start-frame",
                "3",
                "--spp",
                "1",
                "--no-progress",
            ]
        )
        == 0
    )
    frame = json.loads((out / "meta.json").read_text())["per_frame"][0]
    t = 3 / 15
    assert np.allclose(np.array(frame["objects_to_world"]["ball"])[:3, 3], [1 + 3 * t, 0, 5])
    assert np.allclose(np.array(frame["camera_to_world"])[:3, 3], [0, 0, 2 * t])  # forward along +z


@pytest.mark.parametrize(
    "text, words",
    [
        ('[camera]\npreset = "handheld"\nsped = 2\n', ["m.toml:3", "'sped'"]),
        ('[camera]\npreset = "flying"\n', ["m.toml:2", "'flying'"]),
        ('[camra]\npreset = "handheld"\n', ["m.toml:1", "'camra'"]),
        ('\n[[objects]]\nid = "nosuch"\nvelocity = [1, 0, 0]\n', ["m.toml:3", "'nosuch'"]),
        ('[[objects]]\nid = "ball"\nvelocity = [1, 0]\n', ["m.toml:3", "velocity must be 3"]),
        (
            "[camera]\nkeyframes = [{time = 0, translate = [0, 0, 0], "
            "lookat = {origin = [0,0,0], target = [0,0,1]}}]\n",
            ["m.toml:2", "relative"],
        ),
        ("[camera\n", ["m.toml", "not valid TOML"]),
        # issue #24 item 5: each was a traceback or silently changed
        (b"\xff\xfe\x00[camera]", ["m.toml", "not a text file"]),
        (
            "[camera]\nkeyframes = [{time = 0, matrix = [1,0,0,0, 0,0,0,0, 0,0,1,0, 0,0,0,1]}]\n",
            ["m.toml:2", "invertible"],
        ),
        (
            "[camera]\nkeyframes = [{time = 0.1, translate = [0, 0, 0]}, "
            "{time = 0.0, translate = [1, 0, 0]}]\n",
            ["m.toml:2", "must increase"],
        ),
        ('[[objects]]\nid = "ball"\nspin = [0, 0, 0, 90]\n', ["m.toml:3", "non-zero axis"]),
        # #37: a bad keyframe's error named the first keyframe's line
        (
            "[camera]\nkeyframes = [\n  {time = 0.0, translate = [0, 0, 0]},\n"
            "  {time = 1.0, translate = [0, 0]},\n]\n",
            ["m.toml:4", "translate must be 3"],
        ),
        (
            "[[camera.keyframes]]\ntime = 0.0\ntranslate = [0, 0, 0]\n\n"
            "[[camera.keyframes]]\ntime = 1.0\nrotate = [0, 1, 0]\n",
            ["m.toml:7", "rotate must be 4"],
        ),
        (
            '[[objects]]\nid = "ball"\nvelocity = [1, 0, 0]\n[[objects]]\nid = "ball"\n'
            "velocity = [2, 0, 0]\n",
            ["m.toml:5", "a second [[objects]] table for id='ball'"],
        ),
    ],
)
def test_bad_motion_files(variant, tmp_path, capsys, text, words):
    scene = tmp_path / "s.xml"
    scene.write_text(SCENE.format(body='<shape type="sphere" id="ball"/>'))
    motion = tmp_path / "m.toml"
    motion.write_bytes(text if isinstance(text, bytes) else text.encode())
    out = tmp_path / "out"
    _error(
        capsys,
        ["render", str(scene), "--out", str(out), "--motion", str(motion), "--no-progress"],
        *words,
    )
    assert not out.exists()
