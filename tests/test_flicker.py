"""Mains flicker (``flicker`` texture): closed-form RS banding, none for a GS frame, none
for an exposure of one flicker period; the closed form itself; bad parameters."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rssim_testing import ROOT

SCENE = ROOT / "scenes" / "analytic" / "flicker.xml"


def test_window_mean_closed_form():
    from rssim.description.flicker import flicker_factor, window_mean

    t = np.linspace(0.001, 0.004, 200001)
    assert window_mean(0.001, 0.004, 100, 0.7, 30) == pytest.approx(
        flicker_factor(t, 100, 0.7, 30).mean(), abs=1e-5
    )
    assert window_mean(0.0, 0.01, 100, 1.0) == pytest.approx(1.0)  # one period: steady
    assert window_mean(0.002, 0.002, 100, 0.5) == pytest.approx(flicker_factor(0.002, 100, 0.5))


def _row_ratio(variant, stream, **defines):
    """Per line: row sum with the flicker / row sum of the same render with a steady lamp
    (same seed, so the same paths and times): the lamp's factor averaged over the line."""
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    defines = {k: str(v) for k, v in defines.items()}
    images = []
    for depth in (defines.pop("depth"), "0"):
        r = Renderer(load_scene_description(SCENE, {**defines, "depth": depth}))
        images.append(r.render(stream, 1, 64, 3).image.sum((1, 2)))
    return images[0] / images[1], r.desc.sensor.timing


@pytest.mark.parametrize("exposure", [0.004, 0.01])
def test_rs_bands_follow_closed_form(variant, exposure):
    from rssim.description.flicker import window_mean
    from rssim.description.timing import STREAMS

    ratio, timing = _row_ratio(variant, "rs_blur", depth=0.8, exposure=exposure, phase=40)
    t0, t1 = timing.windows(STREAMS["rs_blur"], 1)
    expected = window_mean(t0, t1, 100, 0.8, 40)
    assert np.abs(ratio - expected).max() < 0.03, np.abs(ratio - expected).max()
    if exposure == 0.004:  # 4 ms: amplitude 0.8 |sinc(0.4)| = 0.61 -> strong bands
        assert expected.max() - expected.min() > 1.0
    else:  # one flicker period: no bands (anti-flicker exposure)
        assert np.abs(expected - 1).max() < 1e-9 and np.abs(ratio - 1).max() < 0.03


def test_gs_frame_is_scaled_uniformly(variant):
    from rssim.description.flicker import window_mean
    from rssim.description.timing import STREAMS

    ratio, timing = _row_ratio(variant, "gs_sharp", depth=0.8, phase=40)
    t0, t1 = timing.windows(STREAMS["gs_sharp"], 1)
    assert np.abs(ratio - window_mean(t0[0], t1[0], 100, 0.8, 40)).max() < 0.03


@pytest.mark.parametrize("define, value", [("depth", "1.5"), ("frequency", "-100")])
def test_bad_flicker_parameters(tmp_path, define, value):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "rssim",
            "render",
            str(SCENE),
            "--out",
            str(tmp_path / "o"),
            "--frames",
            "1",
            "-D",
            f"{define}={value}",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert define in p.stderr and value in p.stderr and not (tmp_path / "o").exists()
