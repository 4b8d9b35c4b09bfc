"""`rssim render` / `rssim check` end to end: layout, meta.json, determinism, resume."""

import json

import numpy as np
import pytest

from rssim.cli import main
from rssim_testing import EDGE, ROOT, VARIANT

ARGS = [
    "--frames",
    "2",
    "--start-frame",
    "1",
    "--spp",
    "4",
    "--no-progress",
    "--variant",
    VARIANT,
    "-D",
    "width=48",
    "-D",
    "height=32",
]


def run(tmp, name="out", extra=(), scene=EDGE):
    out = tmp / name
    rc = main(["render", str(scene), "--out", str(out), *ARGS, *extra])
    return rc, out


def files(out):
    return {
        p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()
    }


def test_layout_and_meta(variant, tmp_path):
    rc, out = run(tmp_path, extra=["--streams", "rs_blur,gs_sharp,gs_sharp_last"])
    assert rc == 0
    names = {n for n in files(out) if not n.startswith(".")}
    expected = {
        f"{s}/{k:05d}.{e}"
        for s in ("rs_blur", "gs_sharp", "gs_sharp_last")
        for k in (1, 2)
        for e in ("exr", "png")
    } | {"meta.json"}
    assert names == expected
    meta = json.loads((out / "meta.json").read_text())
    for key in ("versions", "command", "variant", "seed", "spp", "timing", "K", "per_frame"):
        assert key in meta
    assert meta["spp"] == {"rs_blur": 4, "gs_sharp": 4, "gs_sharp_last": 4}
    assert meta["sampler"] == "independent"  # Mitsuba's default, the scene's own
    t = meta["timing"]
    assert t["num_lines"] == 32 and t["readout_direction"] == "top_to_bottom"
    K = np.array(meta["K"])
    assert K.shape == (3, 3) and np.allclose(K[:2, 2], [24, 16])
    for fr in meta["per_frame"]:
        k = fr["frame"]
        assert fr["time"] == pytest.approx(k / 15)
        i = np.arange(32)
        c = k / 15 + (i - 15.5) * t["line_time"]
        w = fr["line_windows"]
        np.testing.assert_allclose(w["rs_blur"]["start"], c - 0.008, atol=1e-12)
        np.testing.assert_allclose(w["rs_blur"]["end"], c + 0.008, atol=1e-12)
        np.testing.assert_allclose(w["gs_sharp"]["start"], k / 15 - 0.001, atol=1e-12)
        np.testing.assert_allclose(w["gs_sharp_last"]["start"], c[-1] - 0.001, atol=1e-12)
        pose = np.array(fr["camera_to_world"])
        # OpenCV axes: z forward (+z world), y down, x right (-x world for this lookat)
        assert np.allclose(pose[:3, 2], [0, 0, 1]) and np.allclose(pose[:3, 1], [0, -1, 0])
        assert pose[0, 3] == pytest.approx(-1 + 2 * (k / 15) / 0.2)
    from rssim.io import read_exr

    img = read_exr(out / "rs_blur" / "00001.exr")
    assert img.shape == (32, 48, 3) and img.dtype == np.float32


def test_same_seed_same_bytes_and_seed_matters(variant, tmp_path):
    # the plane moves, the camera stands: a blurred edge, whose noise the seed draws (plane
    # and camera moving together, as once here, give an exact, noise-free still image)
    moving = ["-D", "plane_x1=1", "-D", "plane_x0=-1", "-D", "cam_x0=0", "-D", "cam_x1=0"]
    _, a = run(tmp_path, "a", moving)
    _, b = run(tmp_path, "b", moving)
    _, c = run(tmp_path, "c", [*moving, "--seed", "5"])
    fa, fb, fc = files(a), files(b), files(c)
    fa.pop("meta.json"), fb.pop("meta.json"), fc.pop("meta.json")  # command lines differ
    assert fa == fb
    assert fa["rs_blur/00001.exr"] != fc["rs_blur/00001.exr"]


def test_killed_run_resumes_identically(variant, tmp_path):
    _, full = run(tmp_path, "full")
    _, part = run(tmp_path, "part")
    # simulate a kill during frame 2: its files and the meta are missing
    for s in ("rs_blur", "gs_sharp"):
        (part / s / "00002.exr").unlink()
        (part / ".rssim-progress" / f"{s}_00002.json").unlink()
    (part / "meta.json").unlink()
    # #37: the kill's half-written temp file was left behind by the resumed run
    (part / "rs_blur" / ".00002.k1ll3d.tmp.exr").write_bytes(b"half")
    stale = part / "gs_sharp" / "00001.png"
    before = stale.stat().st_mtime_ns
    rc, _ = run(tmp_path, "part")
    assert rc == 0 and stale.stat().st_mtime_ns == before  # finished work was kept
    fa, fb = files(full), files(part)
    assert {k: v for k, v in fa.items() if k != "meta.json"} == {
        k: v for k, v in fb.items() if k != "meta.json"
    }
    ma, mb = json.loads(fa["meta.json"]), json.loads(fb["meta.json"])
    ma.pop("command"), mb.pop("command")
    assert ma == mb


def test_png_is_srgb_of_exr(variant, tmp_path):
    from PIL import Image

    from rssim.io import read_exr, srgb_encode

    _, out = run(tmp_path)
    exr = read_exr(out / "gs_sharp" / "00001.exr")
    png = np.asarray(Image.open(out / "gs_sharp" / "00001.png"))
    assert np.abs(png.astype(int) - np.round(srgb_encode(exr) * 255)).max() <= 1


def test_check_prints_timing_and_draws(variant, tmp_path, capsys):
    diagram = tmp_path / "timing.png"
    rc = main(["check", str(EDGE), "--diagram", str(diagram), "-D", "line_time=0.0005"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "frame period     66.667 ms" in out and "readout span     48.000 ms" in out
    assert "line time 500.000 us" in out
    from PIL import Image

    assert Image.open(diagram).size[0] > 300


def test_plain_perspective_scene_renders_static(variant, tmp_path):
    scene = tmp_path / "plain.xml"
    scene.write_text("""<scene version="3.0.0">
      <sensor type="perspective"><float name="fov" value="45"/>
        <transform name="to_world"><lookat origin="0,0,-4" target="0,0,0" up="0,1,0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="24"/></film>
      </sensor>
      <shape type="sphere"><bsdf type="diffuse"/></shape>
      <emitter type="constant"/></scene>""")
    out = tmp_path / "o"
    rc = main(
        [
            "render",
            str(scene),
            "--out",
            str(out),
            "--spp",
            "4",
            "--no-progress",
            "--streams",
            "rs_blur,gs_sharp",
        ]
    )
    assert rc == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["timing"]["readout_time"] == pytest.approx(0.016)


def test_annotated_example_renders_every_stream(variant, tmp_path):
    """The documented example (sensor, sphere, mesh and instance motion) stays valid."""
    from rssim.description.timing import STREAMS

    out = tmp_path / "ex"
    rc = main(
        [
            "render",
            str(ROOT / "scenes" / "example_annotated.xml"),
            "--out",
            str(out),
            "--spp",
            "2",
            "--frames",
            "2",
            "--no-progress",
            "--streams",
            ",".join(STREAMS),
            "-D",
            "width=40",
            "-D",
            "height=30",
            "--gt",
            "object_id",
        ]
    )
    assert rc == 0
    meta = json.loads((out / "meta.json").read_text())
    assert set(meta["per_frame"][0]["objects_to_world"]) == {"ball", "crate", "walker"}
    from rssim.io import read_gt

    ids = read_gt(out / "gt" / "object_id" / "00000.exr", "object_id")
    # every object is seen and named, the animated instance too (its hits name the inner shape)
    assert set(np.unique(ids)) == {0, *meta["gt"]["object_ids"].values()}
    assert not meta["warnings"]
    assert meta["pose_sampling"]["object_motion"] == "exact"
    assert meta["pose_sampling"]["passes"]["rs_blur"] == [1, 1]
