"""`rssim calibrate` and the calibrated motion (issue #11): the instrument recovers rssim's
exact ground truth, the fit lands on its target, the default config moves like real RS
street footage, bad pairs folders are one-line errors."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from rssim.cli import main
from rssim.dataset.camera_pipeline import AUTO_EXPOSURE_TARGET
from rssim.dataset.config import GenerateConfig, load_config
from rssim.dataset.measure.fit import (
    MIN_EXPOSURE,
    config_toml,
    fit_motion_scale,
    fit_timing,
    fit_tone,
    probe_figures,
    probe_motion,
    scaled_config,
    tone_of,
    with_timing,
    with_tone,
)
from rssim.dataset.measure.instrument import readout_terms, summarize
from rssim.description.ego_motion import Oscillation
from rssim_testing import ROOT

CALIBRATE_DATA = ROOT / "tests" / "data" / "calibrate_generate.toml"


@pytest.mark.slow
def test_calibrate_recovers_the_ground_truth_displacement(variant, tmp_path):
    data = tmp_path / "data"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "rssim",
            "generate",
            str(data),
            "--config",
            str(CALIBRATE_DATA),
            "--sequences",
            "2",
            "--gt",
            "rs_to_gs",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    out = tmp_path / "cal"
    assert main(["calibrate", str(data), "--rssim", str(data), "--out", str(out)]) == 0
    report = json.loads((out / "calibration.json").read_text())
    assert report["instrument"]["width"] == 640
    for name in ("pairs", "rssim"):
        measured, truth = report[name]["measured"], report[name]["ground_truth"]
        assert measured["frames"] == truth["frames"] == 8
        image = report[name]["image"]  # the picture figures, set beside real pairs'
        assert set(image) == {
            "edge_density",
            "spectrum_slope",
            "sharpness_ratio",
            "brightness",
            "colourfulness",
        }
        assert 0 < image["sharpness_ratio"]["q50"] < 1.5
        assert set(measured["per_frame_p95"]) == {"q5", "q25", "q50", "q75", "q95"}
        assert truth["per_frame_p95"]["q50"] > 8  # clear motion: a pan
        # a smoke test of the pipeline on 160x120, 4-spp frames: DIS reads 0.79 of the truth
        # here on an AVX-512 Xeon (above 0.8 on the EPYC it was written on); the instrument's
        # accuracy at real sizes is benchmarks/calibration_instrument.py's figure
        assert measured["per_frame_p95"]["q50"] == pytest.approx(
            truth["per_frame_p95"]["q50"], rel=0.3
        )
    assert report["rssim"]["blur_ground_truth"]["frames"] == 8
    # the unroll figures, on every pair with a previous RS frame (3 of 4 per sequence)
    unroll = report["pairs"]["unroll"]
    assert unroll["pairs"] == 6 and len(unroll["readout_ratio"]) == 1  # from meta.json
    assert unroll["unroll_gain_db"] > 0 and unroll == report["rssim"]["unroll"]
    assert (out / "calibration.png").stat().st_size > 10_000


def _light(config: GenerateConfig) -> GenerateConfig:
    """Few shapes, so that probing is quick; the motion ranges are the config's."""
    sc = dataclasses.replace(
        config.scenery,
        trees=(0, 0),
        railings=(0, 0),
        fences=(0, 0),
        bollard_rows=(0, 0),
        cross_wires=(0, 0),
        parked_cars=(0, 1),
        clutter=(0, 1),
        poles=(1, 2),
    )
    return dataclasses.replace(config, scenery=sc)


@pytest.mark.slow
def test_fit_lands_on_a_fixed_target(variant):
    config = _light(GenerateConfig())
    seeds = [0, 1, 2]
    target = 40.0
    scale, probes = fit_motion_scale(config, target, seeds, size=(48, 36), frames=2)
    assert scale > 1.2  # the defaults move less than that
    assert float(np.median([p["p95"] for p in probes])) == pytest.approx(target, rel=0.2)
    # and the probes at that scale are what the scaled config does: the fit is reproducible
    again = probe_motion(scaled_config(config, scale), seeds, (48, 36), 2)
    assert again == probes


@pytest.mark.slow
def test_default_motion_is_calibrated_to_real_street_pairs(variant):
    """Issue #11 item 2, at 640 px wide: median per-frame p95 |rs_to_gs| 12-20 px, its p95
    over frames 25-40 px, median per-frame median 5-10 px (ground truth, 12 streets)."""
    stats = summarize(probe_motion(GenerateConfig(), list(range(12)), (48, 36), 2))
    assert 12 <= stats["per_frame_p95"]["q50"] <= 20, stats
    assert 25 <= stats["per_frame_p95"]["q95"] <= 40, stats
    assert 5 <= stats["per_frame_p50"]["q50"] <= 10, stats


def test_a_fast_swing_stays_a_small_angle():
    """Sway is an rms angular velocity (what the shutter sees); capping its angle raises its
    frequencies and keeps the velocity."""
    rng = np.random.default_rng(0)
    rms = math.radians(200)
    free = Oscillation(np.random.default_rng(0), rms, (0.3, 2.0), velocity=True)
    capped = Oscillation(rng, rms, (0.3, 2.0), velocity=True, max_value_rms=math.radians(6))
    t = np.linspace(0, 200, 400_001)
    for osc in (free, capped):
        v = np.gradient(osc(t), t)
        assert np.sqrt(np.mean(v**2)) == pytest.approx(rms, rel=0.05)
    assert free.value_rms() > math.radians(20)
    assert np.sqrt(np.mean(capped(t) ** 2)) == pytest.approx(math.radians(6), rel=0.05)


def test_motion_ranges_round_trip_through_the_fitted_toml(tmp_path):
    fitted = scaled_config(GenerateConfig(), 1.5)
    path = tmp_path / "calibrated.toml"
    path.write_text(config_toml(fitted))
    loaded = load_config(path)
    assert loaded.ego == fitted.ego and loaded.objects == fitted.objects
    assert loaded.ego.pan_rate == tuple(1.5 * v for v in GenerateConfig().ego.pan_rate)


def test_the_fitted_timing_round_trips_through_the_fitted_toml(tmp_path):
    fitted = scaled_config(with_timing(GenerateConfig(), 0.5, 0.0042), 0.8)
    path = tmp_path / "calibrated.toml"
    path.write_text(config_toml(fitted, timing=True))
    loaded = load_config(path)
    assert loaded.render.exposure_time == 0.0042 and loaded.ego == fitted.ego
    assert loaded.render.readout_time * loaded.render.frame_rate == pytest.approx(0.5)
    assert loaded.render.gs_exposure_time == fitted.render.gs_exposure_time


def test_the_fitted_tone_round_trips_through_the_fitted_toml(tmp_path):
    fitted = with_tone(with_timing(GenerateConfig(), 0.5, 0.0042), 0.37, 0.62)
    path = tmp_path / "calibrated.toml"
    path.write_text(config_toml(fitted, timing=True, tone=True))
    loaded = load_config(path)
    assert tone_of(loaded) == pytest.approx((0.37, 0.62))
    assert loaded.render.exposure_time == 0.0042


def _synthetic_tone(config) -> dict:
    """Tone figures of a synthetic camera: encoded brightness as a gamma-2.2 curve of the
    metering target that clips, colourfulness proportional to saturation."""
    target, saturation = tone_of(config)
    return {
        "brightness": 255 * min(1.0, 0.15 * target) ** (1 / 2.4),
        "colourfulness": 31 * saturation,
    }


@pytest.mark.parametrize("truth", [(0.35, 0.6), (2.0, 1.3), (0.8, 1.0)])
def test_the_tone_fit_recovers_the_metering_and_saturation(truth):
    target = _synthetic_tone(with_tone(GenerateConfig(), *truth))
    fitted, rounds = fit_tone(GenerateConfig(), target, probe=_synthetic_tone)
    assert len(rounds) <= 5
    assert rounds[-1]["brightness"] == pytest.approx(target["brightness"], abs=3.0), rounds
    assert tone_of(fitted) == pytest.approx(truth, rel=0.08), rounds
    grey = dict(target, colourfulness=None)  # pairs without colour: brightness only
    fitted, _ = fit_tone(GenerateConfig(), grey, probe=_synthetic_tone)
    assert tone_of(fitted)[1] == tone_of(GenerateConfig())[1]


def test_the_readout_estimate_is_the_constant_velocity_ratio():
    """d = r F (y/(H-1) - 1/2) exactly: readout_terms gives back r, whatever F (here a pan
    and a zoom), and ignores what a validity mask drops."""
    h, w = 24, 32
    y, x = np.mgrid[:h, :w].astype(np.float64)
    f = np.stack([3.0 + 0.1 * (x - w / 2), 0.05 * (y - h / 2)], -1)
    t = (y / (h - 1) - 0.5)[..., None]
    valid = np.ones((h, w), bool)
    for r in (0.24, 1.0):
        d = r * f * t
        d_bad = d.copy()
        d_bad[:4] = 99.0  # dropped by the mask
        mask = valid.copy()
        mask[:4] = False
        a, b = readout_terms(d_bad, mask, f, valid)
        assert a / b == pytest.approx(r)


def _synthetic_instrument(config) -> dict:
    """Figures of a synthetic camera + instrument: displacement ~ speed x readout ratio,
    blur ~ speed x exposure, and an instrument that under-reads blurred frames."""
    speed = config.ego.pan_rate[1] / GenerateConfig().ego.pan_rate[1]
    r = config.render.readout_time * config.render.frame_rate
    k = 120.0 * speed
    sharp = math.sqrt(1 + (k * config.render.gs_exposure_time) ** 2)
    sharp /= math.sqrt(1 + (k * config.render.exposure_time) ** 2)
    bias = 0.5 + 0.5 * min(sharp, 1.0)
    return {"p95": 30.0 * speed * r * bias, "readout_ratio": r * bias, "sharpness_ratio": sharp}


@pytest.mark.parametrize(
    "truth",
    [(1.3, 0.24, 0.016), (0.8, 1.0, 0.0005), (2.0, 0.6, 0.04)],  # speed, readout ratio, exposure
)
def test_the_timing_fit_recovers_speed_readout_and_exposure(truth):
    """fit_timing matches the three figures with the instrument's bias in both the target
    and the probes, and so recovers the camera that made the target."""
    speed, r, e = truth
    camera = scaled_config(with_timing(GenerateConfig(), r, e), speed)
    target = _synthetic_instrument(camera)
    for start in (GenerateConfig(), with_timing(GenerateConfig(), 1.0, 0.0005)):
        fitted, rounds = fit_timing(start, target, probe=_synthetic_instrument)
        assert len(rounds) <= 5
        got = rounds[-1]
        assert got["p95"] == pytest.approx(target["p95"], rel=0.05), rounds
        assert got["sharpness_ratio"] == pytest.approx(target["sharpness_ratio"], abs=0.02)
        assert fitted.render.readout_time * fitted.render.frame_rate == pytest.approx(r, rel=0.06)
        assert fitted.render.exposure_time == pytest.approx(e, rel=0.2), rounds
        assert fitted.render.frame_rate == start.render.frame_rate


def test_the_timing_fit_stays_within_what_the_camera_can_do(tmp_path):
    config = GenerateConfig()  # 15 fps
    unblurred = dict(_synthetic_instrument(config), sharpness_ratio=1.5)
    fitted, _ = fit_timing(config, unblurred, probe=_synthetic_instrument)
    assert fitted.render.exposure_time == MIN_EXPOSURE
    smeared = dict(_synthetic_instrument(config), sharpness_ratio=0.01)
    fitted, _ = fit_timing(config, smeared, probe=_synthetic_instrument)
    assert fitted.render.exposure_time == pytest.approx(1 / 15, rel=1e-4)
    path = tmp_path / "calibrated.toml"  # a frame-long exposure and readout still load
    path.write_text(config_toml(with_timing(fitted, 1.0, 1 / 15), timing=True))
    assert load_config(path).render.exposure_time == pytest.approx(1 / 15)
    no_readout = dict(_synthetic_instrument(config), readout_ratio=None)  # pairs without rs_0
    fitted, _ = fit_timing(config, no_readout, probe=_synthetic_instrument)
    assert fitted.render.readout_time == config.render.readout_time


@pytest.mark.slow
def test_rendered_probes_blur_with_the_exposure_and_read_their_readout(variant):
    """#25 item 4, rendered through the camera pipeline and read by the instrument: a short
    RS exposure measures a sharpness ratio near 1 (equal intensities; the GS frame's own
    2 ms of blur), a long one clearly less; a full-frame readout reads as a larger readout
    ratio than BS-RSCD's 0.24; a lower metering target reads darker, a grey ISP grey."""
    config = _light(GenerateConfig())
    # the short probe also meters at half the default target through a grey ISP (the tone fit's settings)
    half = AUTO_EXPOSURE_TARGET / 2
    short = probe_figures(with_tone(with_timing(config, 1.0, 0.0005), half, 0.0), 1, (96, 72), 3)
    long_ = probe_figures(with_timing(config, 0.24, 0.04), 1, (96, 72), 3)
    assert 0.95 <= short["sharpness_ratio"] <= 1.15, short
    assert long_["sharpness_ratio"] < short["sharpness_ratio"] - 0.15, (short, long_)
    assert short["readout_ratio"] > 2 * long_["readout_ratio"], (short, long_)
    assert short["colourfulness"] < 0.5 < 3 < long_["colourfulness"], (short, long_)
    assert short["brightness"] < 0.85 * long_["brightness"], (short, long_)


def _pairs(root, names, sizes=((32, 24), (32, 24))):
    from rssim.io import write_png8

    rng = np.random.default_rng(0)
    for name in names:
        for frame, (w, h) in zip(("rs_1", "gs_1"), sizes):
            write_png8(
                root / name / f"{frame}.png", rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
            )


@pytest.mark.parametrize("case", ["empty", "missing_gs", "sizes", "layout", "tiny", "bomb"])
def test_bad_pairs_are_one_line_errors(tmp_path, capsys, case, monkeypatch):
    """Issue #24 item 10 added 'tiny' (under DIS flow's 12 px) and 'bomb' (PIL's
    decompression-bomb guard, lowered here so that a small file trips it)."""
    root = tmp_path / "pairs"
    root.mkdir()
    args = []
    if case == "missing_gs":
        _pairs(root, ["a"])
        (root / "a" / "gs_1.png").unlink()
    elif case == "sizes":
        _pairs(root, ["a"], sizes=((32, 24), (40, 24)))
    elif case == "layout":
        _pairs(root, ["a"])
        args = ["--layout", "fastec"]
    elif case == "tiny":
        _pairs(root, ["a"], sizes=((8, 6), (8, 6)))
    elif case == "bomb":
        from PIL import Image

        _pairs(root, ["a"])
        monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 100)
    out = tmp_path / "out"
    assert main(["calibrate", str(root), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(root) in err, err
    assert not out.exists()


def test_detail_metrics_measure_known_images():
    """edge_density of a step is its two edge columns; spectrum_slope of 1/f^e noise is -2e."""
    from rssim.dataset.measure.image_figures import edge_density, spectrum_slope

    step = np.zeros((50, 50))
    step[:, 25:] = 100
    assert edge_density(step) == pytest.approx(2 / 48)
    assert edge_density(
        step + np.random.default_rng(0).normal(0, 1.5, step.shape)
    ) == pytest.approx(2 / 48, abs=0.01)
    n = 256
    f = np.fft.fftfreq(n)
    k = np.hypot(f[:, None], f[None, :])
    k[0, 0] = 1
    for e in (0.75, 1.0, 1.25):
        slopes = [
            spectrum_slope(
                np.real(
                    np.fft.ifft2(
                        np.fft.fft2(np.random.default_rng(s).standard_normal((n, n))) * k**-e
                    )
                )
            )
            for s in range(3)
        ]
        assert np.mean(slopes) == pytest.approx(-2 * e, abs=0.15)


def test_brightness_and_colourfulness_measure_known_images():
    """Hasler-Suesstrunk colourfulness: 0 for grey, the closed form for two flat colours
    side by side; brightness is the mean grey level (8-bit) of the GS frame."""
    from rssim.dataset.measure.image_figures import colourfulness, image_figures

    texture = 0.4 + 0.1 * np.random.default_rng(0).standard_normal((240, 320))
    grey = np.repeat(texture[..., None], 3, -1)
    figures = image_figures(texture, grey)
    assert figures["colourfulness"] == pytest.approx(0, abs=1e-9)
    assert figures["brightness"] == pytest.approx(255 * texture.mean())
    two = np.zeros((10, 10, 3))
    two[:, :5] = (200, 100, 50)  # rg 100, yb 100
    two[:, 5:] = (100, 100, 100)  # rg 0, yb 0
    sd, mean = np.hypot(50, 50), np.hypot(50, 50)
    assert colourfulness(two) == pytest.approx(sd + 0.3 * mean)
    assert "colourfulness" not in image_figures(grey[..., 0], grey[..., 0])


def test_the_sharpness_ratio_falls_with_motion_blur_and_is_one_without():
    """#25 4: mean gradient after a 1-px Gaussian, RS over GS, at 320 px width: 1 for the
    same picture, falling monotonically as the RS frame is box-blurred along x."""
    from scipy.ndimage import uniform_filter1d

    from rssim.dataset.measure.image_figures import image_figures

    rng = np.random.default_rng(2)
    y, x = np.mgrid[:240, :320]
    gs = 0.5 + 0.2 * np.sin(x / 3.0) * np.cos(y / 5.0) + 0.05 * rng.standard_normal((240, 320))
    gs = np.clip(gs, 0, 1)
    assert image_figures(gs, gs)["sharpness_ratio"] == pytest.approx(1.0)
    ratios = [
        image_figures(uniform_filter1d(gs, n, axis=1), gs)["sharpness_ratio"] for n in (1, 3, 6, 12)
    ]
    assert ratios[0] == pytest.approx(1.0) and all(a > b for a, b in zip(ratios, ratios[1:]))
    assert ratios[-1] < 0.5
    # the figures are taken at 320 px: a 640-px copy of the same picture measures alike
    import cv2

    big = cv2.resize(gs, (640, 480), interpolation=cv2.INTER_LINEAR)
    small, large = image_figures(gs, gs), image_figures(big, big)
    assert large["edge_density"] == pytest.approx(small["edge_density"], rel=0.15)


def test_flat_pairs_give_valid_json(tmp_path, capsys):
    """#37: `rssim calibrate` on constant-colour pairs wrote NaN (not JSON) for the spectrum
    slope; a flat frame has none: the figure is null, the file strict JSON."""
    from PIL import Image

    for s in range(2):
        q = tmp_path / "pairs" / f"seq{s}"
        q.mkdir(parents=True)
        for name in ("rs_0", "rs_1", "gs_1"):
            Image.new("RGB", (64, 48), (255, 0, 0)).save(q / f"{name}.png")
    assert main(["calibrate", str(tmp_path / "pairs"), "--out", str(tmp_path / "cal")]) == 0

    def refuse(constant):
        raise AssertionError(f"{constant} in the JSON")

    report = json.loads((tmp_path / "cal" / "calibration.json").read_text(), parse_constant=refuse)
    assert report["pairs"]["image"]["spectrum_slope"] == {"q10": None, "q50": None, "q90": None}
