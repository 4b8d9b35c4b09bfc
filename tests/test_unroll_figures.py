"""The unroll figures of `rssim calibrate` (`rssim.dataset.measure.unroll_figures`), on
rolling-shutter pairs made in closed form: a textured plane panned past a camera whose
line y is read at tm(y) frame periods from the middle line (r = 1)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rssim.cli import main
from rssim.dataset.measure.unroll_figures import pair_psnrs, summarize_unroll

H, W = 160, 640  # the instrument's width: no resampling


def texture(seed: int = 0) -> np.ndarray:
    """A smooth random RGB texture wider than the frame, values in [0, 1]."""
    import cv2

    coarse = np.random.default_rng(seed).random((H // 8, (W + 256) // 8, 3)).astype(np.float32)
    return np.clip(cv2.resize(coarse, (W + 256, H), interpolation=cv2.INTER_CUBIC), 0, 1)


def seen(tex: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """The texture at x + shift(y, x) + 128: (H, W, 3)."""
    import cv2

    ys, xs = np.mgrid[:H, :W].astype(np.float32)
    return cv2.remap(tex, xs + 128 + shift.astype(np.float32), ys, cv2.INTER_CUBIC)


def rs_pair(position, local=None):
    """(previous RS, RS, GS) frames for a camera at ``position(t)`` px (t in frame
    periods, 0 the middle line's instant); ``local(t)`` moves a block on its own."""
    tex = texture()
    tm = np.repeat((np.arange(H) / (H - 1) - 0.5)[:, None], W, 1)
    block = np.zeros((H, W), bool)
    block[40:120, 200:440] = True

    def at(t):
        shift = position(t)
        return np.where(block, local(t), shift) if local is not None else shift

    return seen(tex, at(tm - 1.0)), seen(tex, at(tm)), seen(tex, at(np.zeros_like(tm)))


def figures(position, local=None) -> dict:
    return summarize_unroll([pair_psnrs(*rs_pair(position, local), 1.0, W)], {1.0}, W)


def test_constant_velocity_is_what_the_unroll_undoes():
    f = figures(lambda t: 12.0 * t)
    assert f["unroll_gain_db"] > 8  # the skew of a 12 px pan, undone
    assert f["oracle_gain_db"] < 2.5  # little is left to an oracle


def test_shake_inside_the_frame_is_a_line_wise_error():
    """The rotation rate changes within the frame: constant velocity misplaces every line
    by its own amount, which a correction constant along each line removes."""
    f = figures(lambda t: 12.0 * t + 4.0 * np.sin(2 * math.pi * 0.8 * t))
    assert f["oracle_gain_db"] > 10
    assert f["per_line_share"] > 0.8  # 0.96 measured


def test_a_block_moving_on_its_own_is_a_local_error():
    """The background pans at constant velocity and a block shakes: the unroll's error sits
    in the block, which the line's median (the background's) cannot see."""
    f = figures(lambda t: 12.0 * t, local=lambda t: 12.0 * t + 4.0 * np.sin(2 * math.pi * 0.8 * t))
    assert f["oracle_gain_db"] > 5
    assert f["per_line_share"] < 0.1  # 0.01 measured


def test_a_bad_readout_ratio_is_a_one_line_error(tmp_path, capsys):
    pairs = tmp_path / "pairs"
    assert (
        main(["calibrate", str(pairs), "--readout-ratio", "3", "--out", str(tmp_path / "o")]) == 2
    )
    err = capsys.readouterr().err.strip()
    assert "--readout-ratio 3.0: must be in [0, 2]" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("ratio", [0.0])
def test_a_zero_readout_ratio_unrolls_nothing(ratio):
    prev, rs, gs = rs_pair(lambda t: 12.0 * t)
    p = pair_psnrs(prev, rs, gs, ratio, W)
    assert p["unroll"] == pytest.approx(p["identity"], abs=1e-6)


def test_the_shake_fit_finds_the_factor_that_reads_the_pairs_share():
    """On a probe whose share grows with the shake (a stand-in for rendering), the fit
    lands within its tolerance; where no factor reaches the target it stops at the bound
    and keeps the closest round."""
    from rssim.dataset.config import GenerateConfig
    from rssim.dataset.measure.shake_fit import SHAKE_FIELDS, SHARE_TOLERANCE, fit_shake

    base = GenerateConfig()

    def probe(share_of):
        def read(cfg):
            factor = cfg.ego.tremor[1] / base.ego.tremor[1]
            assert cfg.ego.vibration[1] == pytest.approx(base.ego.vibration[1] * factor, rel=1e-3)
            return {"per_line_share": share_of(factor), "oracle_gain_db": 3.0}

        return read

    fitted, rounds = fit_shake(base, 0.16, probe(lambda f: 0.05 + 0.4 * f / (1 + f)))
    assert abs(rounds[-1]["per_line_share"] - 0.16) <= SHARE_TOLERANCE
    factor = rounds[-1]["shake_factor"]
    assert 0.2 < factor < 1.0
    for f in SHAKE_FIELDS:
        assert getattr(fitted.ego, f)[1] == pytest.approx(
            getattr(base.ego, f)[1] * factor, rel=1e-3
        )
    assert fitted.ego.sway == base.ego.sway  # only the shake moves
    _, rounds = fit_shake(base, 0.05, probe(lambda f: 0.3 + 0.1 * f))
    assert rounds[-1]["shake_factor"] == 0.0 and len(rounds) <= 5


def test_where_no_shake_reaches_the_share_the_swings_go_with_the_motion_kept():
    """#38 lever 1: a probe whose share stays above the pairs' at no shake at all; the
    stage then scales the swings (sway, suspension) by a second factor in [0, 1], each
    round through ``keep_motion``, and lands within the tolerance; a probe the shake
    alone satisfies never reaches the swings."""
    from rssim.dataset.config import GenerateConfig
    from rssim.dataset.measure.shake_fit import SHARE_TOLERANCE, SWING_FIELDS, shake_stage

    base = GenerateConfig()
    kept = []

    def keep_motion(cfg):  # stands for rescaling every speed to the motion before
        kept.append(cfg.ego.sway[1] / base.ego.sway[1])
        return dataclasses.replace(
            cfg, ego=dataclasses.replace(cfg.ego, pan_rate=tuple(2 * v for v in cfg.ego.pan_rate))
        )

    def probe(cfg):
        shake = cfg.ego.tremor[1] / base.ego.tremor[1]
        swing = cfg.ego.sway[1] / base.ego.sway[1]
        if swing < 1:  # every swing round's config went through keep_motion
            assert cfg.ego.pan_rate[1] == 2 * base.ego.pan_rate[1]
        return {"per_line_share": 0.02 + 0.2 * swing + 0.1 * shake, "oracle_gain_db": 3.0}

    fitted, entry = shake_stage(base, 0.10, probe, keep_motion)
    assert entry["rounds"][-1]["shake_factor"] == 0.0
    last = entry["swing_rounds"][-1]
    assert abs(last["per_line_share"] - 0.10) <= SHARE_TOLERANCE
    assert 0 < last["swing_factor"] < 1
    assert len(kept) == len(entry["swing_rounds"]) - 1  # each factor's motion rescaled once
    for f in SWING_FIELDS:
        assert getattr(fitted.ego, f)[1] == pytest.approx(
            getattr(base.ego, f)[1] * last["swing_factor"], rel=1e-3
        )
    assert fitted.ego.pan_rate[1] == 2 * base.ego.pan_rate[1]  # the motion kept
    assert entry["fields"]["sway"] == list(fitted.ego.sway)
    # the shake alone reaches 0.2: the swings are not touched
    fitted, entry = shake_stage(base, 0.2, probe, keep_motion)
    assert "swing_rounds" not in entry and fitted.ego.sway == base.ego.sway
