"""Row-copy baseline layout, striping index formula, `rssim stats` and `rssim preview`."""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import numpy as np
import pytest

from rssim_testing import ROOT, edge_profile_stats

TINY = ROOT / "tests" / "data" / "tiny_generate.toml"


def run(*args, check=True):
    p = subprocess.run([sys.executable, "-m", "rssim", *args], capture_output=True, text=True, cwd=ROOT)
    if check:
        assert p.returncode == 0, p.stderr
    return p


def test_striping_index_formula():
    from rssim.metrics import striping_index

    rng = np.random.default_rng(0)
    ref = rng.random((120, 160, 3))
    noisy = ref + rng.normal(0, 0.05, ref.shape)
    assert striping_index(noisy, ref) == pytest.approx(1.0, abs=0.3)       # white noise: 1
    stripes = noisy * (1 + 0.05 * rng.standard_normal((120, 1, 1)))        # per-line gain
    assert striping_index(stripes, ref) > 5
    assert striping_index(np.swapaxes(stripes, 0, 1), np.swapaxes(ref, 0, 1), axis=1) > 5


@pytest.fixture(scope="module")
def datasets(tmp_path_factory, variant):
    root = tmp_path_factory.mktemp("recipes")
    common = ["--sequences", "1", "--config", str(TINY), "--no-progress", "--gt", "depth,rs_to_gs,object_id"]
    run("generate", str(root / "rssim"), *common)
    run("synth-rowcopy", str(root / "rowcopy"), *common, "--rowcopy-fps", "480")
    return root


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

    from rssim.backend.render import Renderer
    from rssim.rowcopy import rowcopy_frame
    from rssim.scene import load_scene_description
    from rssim.sensor_model import default_profiles

    desc = load_scene_description(ROOT / "scenes" / "analytic" / "edge.xml", {"width": "64", "height": "48"})
    r = Renderer(desc)
    cam = default_profiles()["rs"].noiseless()
    fps = 1 / (4 * desc.sensor.timing.line_time)  # one sub-frame per 4 lines
    v, info = rowcopy_frame(r, 1, 64, 0, dataclasses.replace(cam, shot_noise=False), np.random.default_rng(0),
                            fps=fps, gain_jitter=0.0, average=1)
    centre, _ = edge_profile_stats(v)
    step = np.abs(np.diff(centre))  # the edge moves u t_r = 0.1 px per line when continuous
    jumps = step > 0.25              # u * 4 t_r = 0.4 px at block boundaries
    assert 0.15 < jumps.mean() < 0.35 and np.median(step[~jumps]) < 0.06, step


def test_stats_reports_per_split(datasets):
    rep = json.loads(run("stats", str(datasets / "rowcopy")).stdout)
    (split, s), = rep.items()
    assert s["recipe"] == "rowcopy" and s["frames"] == 3
    assert s["striping_index_rolling"] > 0 and s["blur_px_p95"]["max"] >= s["blur_px_p95"]["median"]


def test_preview_sheet_and_gif(datasets, tmp_path):
    seq = next((datasets / "rssim").glob("*/rssim/0000"))
    p = run("preview", str(seq), "--out", str(tmp_path))
    from PIL import Image
    sheet = Image.open(tmp_path / "preview.png")
    h, w = 32, 48
    assert sheet.size == (w * 6, 18 + 3 * h)  # rolling, global, diff, depth, rs_to_gs, object_id
    gif = Image.open(tmp_path / "preview.gif")
    assert gif.n_frames == 3 and gif.size == (2 * w, h)


def test_preview_and_stats_bad_input(tmp_path):
    for cmd in (["preview", str(tmp_path)], ["stats", str(tmp_path)]):
        p = run(*cmd, check=False)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and str(tmp_path) in p.stderr
