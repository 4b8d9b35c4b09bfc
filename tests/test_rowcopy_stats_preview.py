"""Row-copy baseline layout, striping index formula, `rssim stats` and `rssim preview`."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from rssim_testing import ROOT, edge_profile_stats

TINY = ROOT / "tests" / "data" / "tiny_generate.toml"


def run(*args, check=True):
    p = subprocess.run(
        [sys.executable, "-m", "rssim", *args], capture_output=True, text=True, cwd=ROOT
    )
    if check:
        assert p.returncode == 0, p.stderr
    return p


def test_striping_index_formula():
    from rssim.dataset.measure.image_figures import striping_index

    rng = np.random.default_rng(0)
    ref = rng.random((120, 160, 3))
    noisy = ref + rng.normal(0, 0.05, ref.shape)
    assert striping_index(noisy, ref) == pytest.approx(1.0, abs=0.3)  # white noise: 1
    stripes = noisy * (1 + 0.05 * rng.standard_normal((120, 1, 1)))  # per-line gain
    assert striping_index(stripes, ref) > 5
    assert striping_index(np.swapaxes(stripes, 0, 1), np.swapaxes(ref, 0, 1), axis=1) > 5


LINE_TIME = 0.0004


@pytest.fixture(scope="module")
def photo_plane(variant, tmp_path_factory):
    """Renderer factory for the analytic emissive plane (max_depth 1: little render noise)
    carrying a photograph (skimage's astronaut, radiance 0.1..0.9), the camera panning at
    10 m/s 2 m away (375 px/s at 128 px) unless ``still``.  Exposure = line time = 0.4 ms,
    so a Fastec-RS row copy from a video at 1 / line time (one sub-frame per line, each
    exposed over its interval) delivers the physical RS image and differs from it only by
    what the recipe adds.  Auto-exposure as a rig sets it: radiance 1 -> RS full well."""
    import skimage.data

    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description
    from rssim.io import write_png8

    photo = tmp_path_factory.mktemp("photo") / "astronaut.png"
    write_png8(photo, np.round(25.5 + 0.8 * skimage.data.astronaut()).astype(np.uint8))

    def make(still: bool = False):
        lt = LINE_TIME
        defines = {
            "width": "128",
            "height": "96",
            "texture": str(photo),
            "filter": "bilinear",
            "exposure": str(lt),
            "gs_exposure": str(lt),
        }
        if still:
            defines["cam_x1"] = "-1"
        return Renderer(load_scene_description(ROOT / "scenes" / "analytic" / "edge.xml", defines))

    return make, LINE_TIME, 0.016 / LINE_TIME


@pytest.mark.slow
def test_striping_index_rowcopy_vs_rssim(photo_plane):
    """rssim's RS and GS PNGs carry no line structure beyond their physics (index ~1, equal
    within noise: 1.1 +- 0.3 per frame at this size, for both and for two independent rssim
    renders alike); Fastec-RS lines copied from sub-frames with 3% exposure jitter band
    clearly (about 60-90); without the jitter the same copy does not."""
    from rssim.dataset.camera_pipeline import default_profiles, develop, response_curve
    from rssim.dataset.measure.image_figures import noise_free_reference, striping_index
    from rssim.dataset.rowcopy import DEFAULT_GAIN_JITTER, rowcopy_frame
    from rssim.io import to_uint8

    make, lt, gain = photo_plane
    r = make()
    cams = default_profiles()
    gains = {"rs": gain, "gs": gain / 8}  # same 0.4 ms for both; the GS camera has no ND 1/8

    def camera(cam, stream, seed):
        linear = r.render(stream, 1, 16, seed).image
        png = develop(linear, cams[cam], lt, np.random.default_rng(seed), gains[cam])
        return striping_index(png, noise_free_reference(linear, cams[cam], lt, gains[cam]))

    def fastec(jitter, seed):
        reference = noise_free_reference(
            r.render("rs_blur", 1, 16, seed).image, cams["rs"], lt, gain
        )
        copy = rowcopy_frame(
            r,
            1,
            16,
            seed,
            cams["rs"],
            np.random.default_rng(seed),
            fps=1 / lt,
            gain_jitter=jitter,
            exposure_gain=gain,
            average=1,
        )
        assert copy.info["subframes_per_line"] == 1 and copy.info["subframes"] == 96
        return striping_index(to_uint8(response_curve(copy.sensor, cams["rs"])), reference)

    # medians over three seeds, as `rssim stats` takes over frames
    index = {
        "rs": np.median([camera("rs", "rs_blur", s) for s in range(3)]),
        "gs": np.median([camera("gs", "gs_sharp", s) for s in range(3)]),
        "fastec_no_jitter": np.median([fastec(0.0, s) for s in range(3)]),
        "fastec": fastec(DEFAULT_GAIN_JITTER, 0),
    }
    assert (
        0.5 < index["rs"] < 2 and 0.5 < index["gs"] < 2 and abs(index["rs"] - index["gs"]) < 0.6
    ), index
    assert 0.5 < index["fastec_no_jitter"] < 2, index
    assert index["fastec"] > 5 * max(index["rs"], index["gs"]), index


@pytest.mark.slow
def test_rowcopy_static_scene_matches_rs_camera(photo_plane):
    """Static scene (all shutters agree): the row copy, Fastec or GOPRO-averaged, delivers
    the RS camera's own image: the high-speed camera gets the electrons of the RS camera's
    t_e whatever its analog gain (a gain mismatch would show as x2.5 here)."""
    import dataclasses

    from rssim.dataset.camera_pipeline import default_profiles, expose
    from rssim.dataset.rowcopy import rowcopy_frame

    make, lt, gain = photo_plane
    r = make(still=True)
    cam = dataclasses.replace(default_profiles()["rs"].noiseless(), gain=2.5)
    rs = expose(r.render("rs_blur", 1, 16, 0).image, cam, lt, np.random.default_rng(0), gain)
    for average, fps in ((1, 1 / lt), (4, 4 / lt)):
        copy = rowcopy_frame(
            r,
            1,
            16,
            0,
            cam,
            np.random.default_rng(0),
            fps=fps,
            gain_jitter=0.0,
            exposure_gain=gain,
            average=average,
        )
        assert copy.info["subframes_per_line"] == average
        for v in (copy.sensor, expose(copy.radiance, cam, lt, np.random.default_rng(0), gain)):
            assert (
                v.mean() == pytest.approx(rs.mean(), rel=0.01)
                and np.abs(v - rs).mean() < 0.03 * rs.mean()
            )


def test_an_instant_renders_a_strip_of_lines_as_the_whole_frame_does(photo_plane):
    """A row copy renders only the rows it copies: those rows of a strip render equal the
    whole frame's within Monte Carlo noise, in the strip's own shape."""
    make, _, _ = photo_plane
    r = make()
    whole = r.render_instant(0.004, 16, 0).image
    strip = r.render_instant(0.004, 16, 0, (40, 62)).image
    assert strip.shape == (22, 128, 3)
    same = np.abs(strip - whole[40:62]).mean()
    assert same < 0.02 * whole[40:62].mean()
    assert np.abs(strip - whole[44:66]).mean() > 2 * same  # and they are the right rows


@pytest.fixture(scope="module")
def datasets(tmp_path_factory, variant):
    root = tmp_path_factory.mktemp("recipes")
    common = [
        "--sequences",
        "1",
        "--config",
        str(TINY),
        "--no-progress",
        "--gt",
        "depth,rs_to_gs,object_id",
    ]
    run("generate", str(root / "rssim"), *common)
    run("synth-rowcopy", str(root / "rowcopy"), *common, "--rowcopy-fps", "480")
    return root


@pytest.mark.slow
def test_rowcopy_same_layout_and_same_gs_targets(datasets):
    a, b = datasets / "rssim", datasets / "rowcopy"
    ma, mb = (json.loads((d / "manifest.json").read_text()) for d in (a, b))
    assert ma["sequences"][0]["seed"] == mb["sequences"][0]["seed"] and mb["recipe"] == "rowcopy"
    s = ma["sequences"][0]
    for k in range(3):
        ga = (a / s["split"] / "global" / s["name"] / f"{k:05d}.png").read_bytes()
        gb = (b / s["split"] / "global" / s["name"] / f"{k:05d}.png").read_bytes()
        assert ga == gb  # identical scenes and GS targets: only the RS recipe differs
        assert (b / s["split"] / "rolling" / s["name"] / f"{k:05d}.png").is_file()
    meta = json.loads((b / s["split"] / "rssim" / s["name"] / "meta.json").read_text())
    rc = meta["generator"]["rowcopy"]
    assert rc["fps"] == 480 and rc["subframes_per_line"] == round(0.016 * 480)


def test_rowcopy_line_times_are_quantised(variant):
    """Lines in one block of 1/fps come from the same sub-frames (no noise, no jitter)."""
    import dataclasses

    from rssim.backend.renderer import Renderer
    from rssim.dataset.camera_pipeline import default_profiles
    from rssim.dataset.rowcopy import rowcopy_frame
    from rssim.description.scene import load_scene_description

    desc = load_scene_description(
        ROOT / "scenes" / "analytic" / "edge.xml", {"width": "64", "height": "48"}
    )
    r = Renderer(desc)
    cam = default_profiles()["rs"].noiseless()
    fps = 1 / (4 * desc.sensor.timing.line_time)  # one sub-frame per 4 lines
    copy = rowcopy_frame(
        r,
        1,
        64,
        0,
        dataclasses.replace(cam, shot_noise=False),
        np.random.default_rng(0),
        fps=fps,
        gain_jitter=0.0,
        average=1,
    )
    centre, _ = edge_profile_stats(copy.radiance)
    step = np.abs(np.diff(centre))  # the edge moves u t_r = 0.1 px per line when continuous
    jumps = step > 0.25  # u * 4 t_r = 0.4 px at block boundaries
    assert 0.15 < jumps.mean() < 0.35 and np.median(step[~jumps]) < 0.06, step


@pytest.mark.slow
def test_stats_reports_per_split(datasets):
    rep = json.loads(run("stats", str(datasets / "rowcopy")).stdout)
    ((split, s),) = rep.items()
    assert s["recipe"] == "rowcopy" and s["frames"] == 3
    assert s["striping_index_rolling"] > 0 and s["blur_px_p95"]["max"] >= s["blur_px_p95"]["median"]
    assert set(s["image_at_320px"]) == {
        "edge_density",
        "spectrum_slope",
        "sharpness_ratio",
        "brightness",
        "colourfulness",
    }


@pytest.mark.slow
def test_preview_sheet_and_gif(datasets, tmp_path):
    seq = next((datasets / "rssim").glob("*/rssim/0000"))
    run("preview", str(seq), "--out", str(tmp_path))
    from PIL import Image

    sheet = Image.open(tmp_path / "preview.png")
    h, w = 32, 48
    assert sheet.size == (w * 6, 18 + 3 * h)  # rolling, global, diff, depth, rs_to_gs, object_id
    gif = Image.open(tmp_path / "preview.gif")
    assert gif.n_frames == 3 and gif.size == (2 * w, h)


@pytest.mark.slow
def test_preview_of_a_dataset_is_a_sheet_of_sequences(datasets, tmp_path):
    run("preview", str(datasets / "rssim"), "--out", str(tmp_path))
    from PIL import Image

    sheet = np.asarray(Image.open(tmp_path / "preview.png").convert("RGB"))
    assert sheet.shape == (32, 2 * 48, 3)  # one sequence: its rolling | global middle frame
    s = json.loads((datasets / "rssim" / "manifest.json").read_text())["sequences"][0]
    gs = np.asarray(
        Image.open(datasets / "rssim" / s["split"] / "global" / s["name"] / "00001.png").convert(
            "RGB"
        )
    )
    assert np.array_equal(sheet[16:, 48:], gs[16:])  # below the label: the GS frame itself


def test_preview_and_stats_bad_input(tmp_path):
    for cmd in (["preview", str(tmp_path)], ["stats", str(tmp_path)]):
        p = run(*cmd, check=False)
        assert (
            p.returncode == 2
            and len(p.stderr.strip().splitlines()) == 1
            and str(tmp_path) in p.stderr
        )


def test_preview_seed_is_a_count(capsys):
    """#37: `rssim preview ds --seed=-1` raised a traceback; now argparse's one line."""
    from rssim.cli import main

    with pytest.raises(SystemExit) as e:
        main(["preview", "ds", "--seed=-1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and "--seed" in err[0], err
