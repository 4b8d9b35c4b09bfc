"""The line-profile corrector (`jcd.line_profile`), the mirrored windows it trains on and
the flow cache it reads."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_correctors import add_ground_truth, inputs, smooth_pan

from jcd import checkpoint
from jcd.cli import main
from jcd.correctors import CorrectorConfig, build_model
from jcd.data import RSCDWindows, scan
from jcd.line_profile import LineProfileUnroll
from jcd.model import JCDConfig
from jcd.unroll import dis_flow, flow_batch, unroll_batch
from jcd_fixtures import TINY_CONFIG, make_bsrscd


def line_profile(single_warp: bool = True) -> LineProfileUnroll:
    model = build_model(
        JCDConfig(width=0.25, single_warp=single_warp), CorrectorConfig(base="line_profile")
    )
    assert isinstance(model, LineProfileUnroll)
    return model


def test_a_fresh_line_profile_corrector_is_the_classical_unroll():
    frames = smooth_pan(2, 48, 64, 3)
    _, tm = inputs(2, 48, 64)
    ratio = torch.tensor([1.0, 0.5])
    with torch.no_grad():
        out = line_profile()(frames, tm, ratio)
    field = flow_batch(frames[:, 1], frames[:, 0]) * tm * ratio.view(-1, 1, 1, 1)
    assert torch.allclose(out["displacements"][0], field, atol=1e-5)
    assert float(out["line_correction"].abs().max()) == 0
    classical = unroll_batch(frames[:, 0], frames[:, 1], tm, ratio)
    assert float((out["images"][0] - classical).abs().mean()) < 1.0 / 255


@pytest.mark.parametrize("scan_order", ["bottom_to_top", "left_to_right"])
def test_other_scans_are_read_in_scan_order(scan_order):
    """A bottom-to-top or column scan is the row scan of the flipped or transposed frame:
    the same field there, mapped back (dy negated up-down; dx, dy swapped by transposing)."""
    frames = smooth_pan(1, 48, 48, 2)
    _, tm = inputs(1, 48, 48)
    model = line_profile()
    torch.manual_seed(0)
    torch.nn.init.normal_(model.head.weight, std=1.0)  # a correction that is not zero
    with torch.no_grad():
        rows = model(frames, tm, torch.ones(1))
        if scan_order == "bottom_to_top":
            other = model(frames.flip(-2), tm.flip(-2), torch.ones(1))
            field, line = other["displacements"][0].flip(-2), other["line_correction"].flip(-1)
            field[:, 1], line[:, 1] = -field[:, 1], -line[:, 1]
        else:
            t = frames.transpose(-1, -2)
            other = model(t, tm.transpose(-1, -2), torch.ones(1))
            field, line = (
                other["displacements"][0].transpose(-1, -2).flip(1),
                other["line_correction"].flip(1),
            )
    assert float(rows["line_correction"].abs().max()) > 0.01
    assert torch.allclose(line, rows["line_correction"], atol=1e-4)
    # the correction is the same along each line: the fields differ only by their flows
    # (DIS is not exactly equivariant under flips), not by the learned part
    corr = rows["displacements"][0] - flow_batch(frames[:, 1], frames[:, 0]) * tm
    assert torch.allclose(corr, corr[..., :1].expand_as(corr), atol=1e-5)
    assert float((field - rows["displacements"][0]).abs().mean()) < 0.2


def test_the_profile_is_read_at_any_frame_size():
    """The same weights correct a 240-line and a 480-line frame: the profile is resampled
    to a fixed count of lines and measured in hundredths of the width."""
    model = line_profile()
    torch.manual_seed(0)
    torch.nn.init.normal_(model.head.weight, std=1.0)
    small = smooth_pan(1, 48, 64, 2)
    big = torch.nn.functional.interpolate(small[0], scale_factor=2, mode="bilinear")[None]
    _, tm_small = inputs(1, 48, 64)
    _, tm_big = inputs(1, 96, 128)
    with torch.no_grad():
        a = model(small, tm_small)["line_correction"]
        b = model(big, tm_big)["line_correction"]
    # twice the pixels for the same motion in the picture, line for line
    b_at_a = torch.nn.functional.interpolate(b, size=48, mode="linear", align_corners=True)
    assert float((b_at_a - 2 * a).abs().mean()) < 0.25 * float(2 * a.abs().mean()) + 0.05


def test_a_line_profile_corrector_trains_and_lowers_its_loss(tmp_path):
    """jcd train on a tiny rssim-like dataset with rs_to_gs: the loss falls and the
    checkpoint loads as the same corrector; three-frame windows train too."""
    root = add_ground_truth(make_bsrscd(tmp_path / "d", splits=("train",), h=32, w=32))
    for single_warp in ("true", "false"):
        config = tmp_path / f"c{single_warp}.toml"
        config.write_text(
            TINY_CONFIG.format(root=root)
            .replace("[model]\n", f"[model]\nsingle_warp = {single_warp}\n")
            .replace("crop = [16, 16]", "crop = [32, 32]\ncache = true")
            .replace("lr = 1e-3", "lr = 1e-2")
            .replace("epochs = 2", "epochs = 12")
            # the field's loss alone: the fixture's pictures are noise that no warp matches
            .replace("perceptual_weight = 0.0", "perceptual_weight = 0.0\ncharbonnier_weight = 0.0")
            + '\n[corrector]\nbase = "line_profile"\ndisplacement_weight = 1.0\n'
        )
        out = tmp_path / f"r{single_warp}"
        assert main(["train", "--config", str(config), "--out", str(out), "--no-progress"]) == 0
        losses = [
            float(r.split(",")[3]) for r in (out / "scalars.csv").read_text().splitlines()[1:]
        ]
        assert np.mean(losses[-3:]) < 0.8 * np.mean(losses[:3])
        model = checkpoint.model_from(checkpoint.load(out / "checkpoint.pt"))
        assert isinstance(model, LineProfileUnroll)
        assert model.frames_needed == (2 if single_warp == "true" else 3)


def test_a_mirrored_window_is_the_flipped_window_with_its_field_negated(tmp_path):
    root = add_ground_truth(make_bsrscd(tmp_path / "d", splits=("train",), h=32, w=32))
    seqs = scan(root, "train")
    plain = RSCDWindows(seqs, frames=2)
    mirrored = RSCDWindows(seqs, frames=2, mirror=True, seed=3)
    flips = set()
    for n in range(len(plain)):
        a, b = plain[n], mirrored[n]
        for lr in (False, True):
            for ud in (False, True):
                f = a["frames"]
                tm, d = a["time_map"], a["rs_to_gs"].clone()
                if lr:
                    f, tm, d = f.flip(-1), tm.flip(-1), d.flip(-1)
                    d[0] = -d[0]
                if ud:
                    f, tm, d = f.flip(-2), tm.flip(-2), d.flip(-2)
                    d[1] = -d[1]
                if torch.equal(f, b["frames"]) and torch.equal(tm, b["time_map"]):
                    assert torch.equal(d, b["rs_to_gs"])
                    flips.add((lr, ud))
                    break
            else:
                continue
            break
        assert torch.equal(mirrored[n]["frames"], b["frames"])  # a function of (seed, epoch, item)
    assert len(flips) >= 2  # the draws vary
    assert torch.equal(RSCDWindows(seqs, frames=2, cache=True)[0]["frames"], plain[0]["frames"])


def test_the_flow_cache_gives_the_flow_of_the_images_it_is_asked_for():
    a = (np.random.default_rng(0).random((24, 32, 3)) * 255).astype(np.uint8)
    b = np.roll(a, 2, axis=1)
    first = dis_flow(a, b)
    again = dis_flow(a.copy(), b.copy())
    assert again is first and not first.flags.writeable
    other = dis_flow(b, a)
    assert other is not first and float(np.median(other[..., 0])) < 0 < float(
        np.median(first[..., 0])
    )


def test_the_learning_curve_reports_the_spread_of_its_seeds(tmp_path):
    """benchmarks/learning_curve.py --quick over two seeds: the seeds train different
    weights, and the report gives the mean and the spread at every scored step."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = add_ground_truth(make_bsrscd(tmp_path / "d", splits=("train", "test"), h=32, w=32))
    root = add_ground_truth(root, split="test")
    config = tmp_path / "c.toml"
    config.write_text(
        TINY_CONFIG.format(root=root)
        .replace("[model]\n", "[model]\nsingle_warp = true\n")
        .replace("crop = [16, 16]", "crop = [32, 32]\nmirror = true")
        .replace("epochs = 2", "epochs = 4")
        + '\n[corrector]\nbase = "line_profile"\ndisplacement_weight = 1.0\n'
    )
    script = Path(__file__).resolve().parents[2] / "benchmarks" / "learning_curve.py"
    out = tmp_path / "curve"
    argv = [sys.executable, str(script), "--config", str(config), "--out", str(out)]
    argv += ["--test", f"tiny={root}:test", "--seeds", "1,2", "--quick"]
    p = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    result = json.loads(p.stdout.strip().splitlines()[-1])
    assert result["seeds"] == [1, 2] and result["steps"][0] == 0 and len(result["steps"]) == 3
    tiny = result["sets"]["tiny"]
    assert len(tiny["psnr_mean"]) == len(tiny["psnr_spread"]) == 3
    assert tiny["psnr_spread"][0] == 0  # a fresh model is the unroll, whatever the seed
    a, b = (checkpoint.load(out / f"seed_{s}" / "run" / "checkpoint.pt")["model"] for s in (1, 2))
    assert any(not torch.equal(a[k], b[k]) for k in a)
    assert (out / "curve.png").stat().st_size > 5000 and (out / "curve.csv").is_file()


def test_detrended_lines_do_not_see_a_linear_change_down_the_frame():
    from jcd.line_profile import _detrended

    tm = (torch.arange(48) / 47 - 0.5).expand(2, 48)
    linear = torch.stack([3 + 5 * tm, -2 + 20 * tm], 1)  # (2, 2, 48): an expansion's dy
    assert float(_detrended(linear, tm).abs().max()) < 1e-5
    curved = linear + torch.stack([tm**2, torch.sin(6 * tm)], 1)
    assert float(_detrended(curved, tm).abs().max()) > 0.05
    model = build_model(
        JCDConfig(width=0.25, single_warp=True),
        CorrectorConfig(base="line_profile", detrend_lines=True),
    )
    frames = smooth_pan(1, 48, 64, 3)
    _, tm4 = inputs(1, 48, 64)
    with torch.no_grad():
        out = model(frames, tm4, torch.ones(1))
    classical = unroll_batch(frames[:, 0], frames[:, 1], tm4, torch.ones(1))
    assert float((out["images"][0] - classical).abs().mean()) < 1.0 / 255
    with pytest.raises(ValueError, match="detrend_lines is read by"):
        build_model(JCDConfig(width=0.25), CorrectorConfig(base="unroll", detrend_lines=True))


def test_a_batch_of_mixed_scan_directions_is_each_read_in_its_own_order():
    """A mirrored window scans upwards: in a batch with an unmirrored one, each sample is
    corrected as it would be alone."""
    frames = smooth_pan(2, 48, 48, 2)
    _, tm = inputs(2, 48, 48)
    tm = torch.stack([tm[0], tm[1].flip(-2)])  # the second scans bottom to top
    model = line_profile()
    torch.manual_seed(0)
    torch.nn.init.normal_(model.head.weight, std=1.0)
    with torch.no_grad():
        both = model(frames, tm, torch.ones(2))
        alone = [model(frames[i : i + 1], tm[i : i + 1], torch.ones(1)) for i in range(2)]
    for i in range(2):
        for key in ("line_correction", "displacements"):
            got = both[key][0][i] if key == "displacements" else both[key][i]
            want = alone[i][key][0][0] if key == "displacements" else alone[i][key][0]
            assert torch.allclose(got, want, atol=1e-5), (i, key)


def test_image_order_lines_reads_a_mirrored_window_backwards_in_time():
    """Read in scan order, an up-down mirrored window is corrected as the mirror of the
    original's correction; with ``image_order_lines`` it is read top to bottom as it lies
    (its profile runs backwards in time), so not; a downward scan reads the same."""
    from jcd.line_profile import _flip_y

    frames = smooth_pan(1, 48, 48, 2)
    _, tm = inputs(1, 48, 48)
    mirrored, tm_up = frames.flip(-2), tm.flip(-2)
    fields = {}
    for image_order in (False, True):
        model = build_model(
            JCDConfig(width=0.25, single_warp=True),
            CorrectorConfig(base="line_profile", image_order_lines=image_order),
        )
        torch.manual_seed(0)
        torch.nn.init.normal_(model.head.weight, std=1.0)
        with torch.no_grad():
            down = model(frames, tm, torch.ones(1))["line_correction"]
            up = model(mirrored, tm_up, torch.ones(1))["line_correction"]
        fields[image_order] = (down, _flip_y(up.flip(-1)))
    assert torch.allclose(*fields[False], atol=1e-5)  # the mirror of the original's
    assert not torch.allclose(*fields[True], atol=1e-3)  # read backwards: another one
    assert torch.allclose(fields[False][0], fields[True][0], atol=1e-6)  # downward: same
