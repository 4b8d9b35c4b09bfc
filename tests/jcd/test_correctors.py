"""rssim's correctors around the published JCD (`jcd.correctors`): the identity, the
classical unroll and the model's own warp as bases, a field that starts at the unroll,
displacement supervision from rssim's rs_to_gs; old configs and checkpoints; the option
list against the docs and the CLI help."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from jcd.cli import main
from jcd.correctors import (
    BASES,
    MOVED_KEYS,
    OPTIONS,
    CorrectorConfig,
    OwnWarpResidual,
    build_model,
    readout_ratio_readers,
)
from jcd.data import RSCDWindows, load_png, scan
from jcd.losses import CHARBONNIER_EPS, JCDLoss, LossConfig, displacement_error
from jcd.model import JCD, JCDConfig
from jcd.ops import backward_warp
from jcd.unroll import unroll_batch
from jcd_fixtures import TINY_CONFIG, make_bsrscd

#: the fixture's RS frames show the GS content 0.7 px further right: rs(x) = gs(x + 0.7)
SHIFT = 0.7


def inputs(b, h, w, n=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    frames = torch.rand(b, n, 3, h, w, generator=g)
    rows = torch.arange(h, dtype=torch.float32) / (h - 1) - 0.5
    return frames, rows.view(1, 1, h, 1).expand(b, 1, h, w).contiguous()


def add_ground_truth(root, split="train", ratio=1.0):
    """rssim's meta.json and rs_to_gs EXRs for a make_bsrscd tree (rs p + d = gs point)."""
    from rssim.io import write_gt

    for seq in sorted((root / split / "rolling").iterdir()):
        folder = root / split / "rssim" / seq.name
        (folder / "gt" / "rs_to_gs").mkdir(parents=True)
        timing = {
            "readout_direction": "top_to_bottom",
            "readout_time": ratio / 15,
            "frame_rate": 15,
        }
        (folder / "meta.json").write_text(json.dumps({"timing": timing}))
        for png in seq.iterdir():
            h, w = load_png(png).shape[1:]
            d = np.zeros((h, w, 2), np.float32)
            d[..., 0] = SHIFT
            write_gt(folder / "gt" / "rs_to_gs" / f"{png.stem}.exr", "rs_to_gs", d)
    return root


TINY = JCDConfig(width=0.25, single_warp=True)


def corrector(base: str, model: JCDConfig = TINY, **options) -> JCD:
    return build_model(model, CorrectorConfig(base=base, **options))


@pytest.mark.parametrize(
    "model, options",
    [
        (TINY, {"max_displacement": 6}),
        (JCDConfig(width=0.25), {}),
    ],
)
def test_a_fresh_own_warp_corrector_is_the_identity(model, options):
    frames, tm = inputs(2, 24, 32, n=3)
    out = corrector("own_warp", model, **options)(frames, tm)
    assert torch.allclose(out["images"][0], frames[:, 1], atol=1e-5)
    assert all(float(d.detach().abs().max()) == 0 for d in out["displacements"])


def test_a_fresh_identity_corrector_is_the_identity():
    frames, tm = inputs(2, 24, 32, n=3)
    images = corrector("identity", JCDConfig(width=0.25))(frames, tm)["images"]
    for img in images:
        s = frames.shape[-1] // img.shape[-1]
        expected = F.avg_pool2d(frames[:, 1], s) if s > 1 else frames[:, 1]
        assert torch.allclose(img, expected, atol=1e-6)


def test_a_fresh_unroll_corrector_is_the_classical_unroll():
    frames, tm = inputs(2, 32, 32)
    ratio = torch.tensor([1.0, 0.5])
    out = corrector("unroll")(frames, tm, ratio)
    expected = unroll_batch(frames[:, 0], frames[:, 1], tm, ratio)
    assert torch.allclose(out["images"][0], expected, atol=1e-5)
    # and the ratio reaches it: r = 0 is the identity (on uint8 levels)
    zero = corrector("unroll")(frames, tm, torch.zeros(2))
    assert torch.allclose(zero["images"][0], torch.round(frames[:, 1] * 255) / 255, atol=1e-5)


def smooth_pan(b, h, w, shift):
    """(b, 2, 3, h, w): a smooth random picture (previous) and the same moved ``shift`` px
    left (current), a texture DIS can follow."""
    g = torch.Generator().manual_seed(3)
    coarse = torch.rand(b, 3, h // 4, w // 4, generator=g)
    big = F.interpolate(coarse, size=(h, w + 16), mode="bicubic", align_corners=False)
    big = big.clamp(0, 1)
    prev = big[..., 4 : 4 + w]
    cur = big[..., 4 + shift : 4 + shift + w]
    return torch.stack([prev, cur], 1)


def test_a_fresh_unroll_velocity_corrector_is_the_classical_unroll():
    """Its field is DIS flow x r x the time map (the classical unroll's), and its image the
    current frame warped by it."""
    from jcd.unroll import flow_batch

    frames = smooth_pan(2, 48, 64, 3)
    _, tm = inputs(2, 48, 64)
    ratio = torch.tensor([1.0, 0.5])
    model = corrector("unroll_velocity")
    with torch.no_grad():
        out = model(frames, tm, ratio)
    flow = flow_batch(frames[:, 1], frames[:, 0])
    assert float(flow[:, 0].median()) == pytest.approx(3.0, abs=0.3)  # cur(x) = prev(x + 3)
    field = flow * tm * ratio.view(-1, 1, 1, 1)
    assert torch.allclose(out["displacements"][0], field, atol=1e-5)
    classical = unroll_batch(frames[:, 0], frames[:, 1], tm, ratio)
    assert float((out["images"][0] - classical).abs().mean()) < 1.5 / 255


def test_backward_warp_fetches_from_x_minus_d():
    img = torch.arange(5 * 7, dtype=torch.float32).view(1, 1, 5, 7)
    d = torch.zeros(1, 2, 5, 7)
    d[:, 0], d[:, 1] = 2.0, 1.0
    out = backward_warp(img, d)
    assert torch.allclose(out[0, 0, 1:, 2:], img[0, 0, :-1, :-2], atol=1e-4)
    half = backward_warp(img, d * 0.25)  # bilinear between neighbours
    assert float(half[0, 0, 3, 3]) == pytest.approx(float(img[0, 0, 3, 3]) - 0.5 - 0.25 * 7)


def test_the_displacement_loss_is_zero_on_the_ground_truth():
    g = torch.Generator().manual_seed(1)
    truth = torch.randn(2, 2, 16, 24, generator=g) * 5
    for s in (1, 2, 4):
        pooled = F.avg_pool2d(truth, s) / s if s > 1 else truth
        assert float(displacement_error(pooled, truth)) == pytest.approx(CHARBONNIER_EPS)
        assert float(displacement_error(pooled + 1.0, truth)) > 1.0
    # unknown truth (NaN) is left out; no known pixel at all is no term
    holes = truth.clone()
    holes[:, :, :8] = torch.nan
    wrong_top = truth.clone()
    wrong_top[:, :, :8] += 9.0
    assert float(displacement_error(wrong_top, holes)) == pytest.approx(CHARBONNIER_EPS)
    assert float(displacement_error(truth, torch.full_like(truth, torch.nan))) == 0.0
    # it enters the total with its weight
    out = {"images": [torch.zeros(2, 3, 16, 24)], "displacements": [truth + 1.0]}
    target = torch.zeros(2, 3, 16, 24)
    cfg = LossConfig(perceptual_weight=0.0, variation_weight=0.0, charbonnier_weight=0.0)
    for weight in (0.0, 2.0):
        total, parts = JCDLoss(cfg, displacement_weight=weight)(out, target, truth)
        assert float(total) == pytest.approx(weight * parts["displacement"])


def test_rssim_ground_truth_and_readout_ratio_are_read_and_cropped(tmp_path):
    root = add_ground_truth(make_bsrscd(tmp_path / "d", splits=("train",)), ratio=0.5)
    seqs = scan(root, "train")
    assert seqs[0].readout_ratio == pytest.approx(0.5)
    item = RSCDWindows(seqs, crop=(16, 16), frames=2)[0]
    assert tuple(item["rs_to_gs"].shape) == (2, 16, 16)
    assert torch.allclose(item["rs_to_gs"][0], torch.full((16, 16), SHIFT))
    assert float(item["readout_ratio"]) == pytest.approx(0.5)
    # data without ground truth: NaN, read with the caller's ratio
    plain = make_bsrscd(tmp_path / "p", splits=("train",))
    item = RSCDWindows(scan(plain, "train", readout_ratio=0.25), frames=2)[0]
    assert torch.isnan(item["rs_to_gs"]).all() and float(item["readout_ratio"]) == 0.25


@pytest.mark.parametrize("base", ["own_warp", "unroll_velocity"])
def test_a_warped_base_trains_on_ground_truth(tmp_path, base):
    root = add_ground_truth(make_bsrscd(tmp_path / "d", splits=("train",), h=32, w=32))
    config = tmp_path / "c.toml"
    config.write_text(
        TINY_CONFIG.format(root=root).replace("[model]\n", "[model]\nsingle_warp = true\n")
        + f'\n[corrector]\nbase = "{base}"\ndisplacement_weight = 1.0\n'
    )
    assert (
        main(["train", "--config", str(config), "--out", str(tmp_path / "r"), "--no-progress"]) == 0
    )
    rows = (tmp_path / "r" / "scalars.csv").read_text().splitlines()[1:]
    assert len(rows) >= 4 and all(np.isfinite(float(r.split(",")[3])) for r in rows)
    from jcd import checkpoint

    model = checkpoint.model_from(checkpoint.load(tmp_path / "r" / "checkpoint.pt"))
    assert isinstance(model, BASES[base]) and model.options.displacement_weight == 1.0
    # the field has left zero, or the classical one (the supervision moved it)
    frames, tm = inputs(1, 32, 32)
    with torch.no_grad():
        assert float(model.flow.flow2.weight.abs().max()) > 0
        field = model(frames, tm)["displacements"][1]
        fresh = build_model(model.config, model.options)(frames, tm)["displacements"][1]
        assert float((field - fresh).abs().max()) > 0


@pytest.mark.parametrize(
    "model, corrector_table, message",
    [
        ("", 'base = "warp"\n', "base 'warp': choose one of published, identity"),
        ("", 'base = "own_warp"\nmax_displacement = 0\n', "max_displacement"),
        ("", "max_displacement = 8\n", 'need a base other than "published"'),
        ("", 'base = "unroll"\ndisplacement_weight = 1.0\n', "own_warp, unroll_velocity"),
        # rssim <= 0.5's keys name where they went
        ("geometry = true\n", "", '[model] geometry is now corrector.base = "own_warp"'),
        ("classical_base = true\n", "", 'corrector.base = "unroll"'),
    ],
)
def test_bad_corrector_configs_are_one_line_errors(
    tmp_path, capsys, model, corrector_table, message
):
    config = tmp_path / "c.toml"
    config.write_text(
        TINY_CONFIG.format(root=make_bsrscd(tmp_path / "d")).replace(
            "[model]\n", "[model]\n" + model
        )
        + "\n[corrector]\n"
        + corrector_table
    )
    assert main(["train", "--config", str(config), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and str(config) in err[0], err


def test_time_in_frame_periods_scales_the_displacement_by_the_readout_ratio():
    """The same pictures from a camera with half the readout ratio move half as far
    between its RS lines: in frame periods the field is velocity x r x the time map."""
    torch.manual_seed(0)
    model = corrector("own_warp", time_in_frame_periods=True)
    for head in (model.flow.flow4, model.flow.flow2):
        torch.nn.init.normal_(head.weight, std=0.05)  # a non-zero field to compare
    frames, tm = inputs(2, 32, 32)
    with torch.no_grad():
        full = model(frames, tm, torch.tensor([1.0, 1.0]))["displacements"]
        half = model(frames, tm, torch.tensor([0.5, 1.0]))["displacements"]
    for a, b in zip(full, half):
        assert float(a.abs().max()) > 0
        assert torch.allclose(b[0], 0.5 * a[0], atol=1e-6) and torch.allclose(b[1], a[1])


def test_weights_of_rssim_0_5_load_as_the_corrector_they_were(tmp_path):
    """rssim <= 0.5 kept the correctors in model_config: such a file loads as its corrector
    with the same weights; one whose switches no corrector has is refused with "retrain"."""
    from jcd import checkpoint

    fresh = corrector("own_warp", max_displacement=6)
    old = {"width": 0.25, "single_warp": True, "identity_init": True, "geometry": True}
    checkpoint.save(
        tmp_path / "old.pt",
        {"model_config": {**old, "max_displacement": 6}, "model": fresh.state_dict()},
    )
    model = checkpoint.model_from(checkpoint.load(tmp_path / "old.pt"))
    assert type(model) is OwnWarpResidual and model.options.max_displacement == 6
    assert all(torch.equal(v, fresh.state_dict()[k]) for k, v in model.state_dict().items())
    # a published model with the frame-time switch: no corrector is that
    published = JCD(TINY)
    checkpoint.save(
        tmp_path / "odd.pt",
        {
            "model_config": {"width": 0.25, "single_warp": True, "frame_time": True},
            "model": published.state_dict(),
        },
    )
    with pytest.raises(checkpoint.CheckpointError, match="retrain it"):
        checkpoint.model_from(checkpoint.load(tmp_path / "odd.pt"), tmp_path / "odd.pt")
    # and today's files keep their corrector
    checkpoint.save_weights(tmp_path / "new.pt", corrector("unroll"))
    assert type(checkpoint.model_from(checkpoint.load(tmp_path / "new.pt"))) is BASES["unroll"]


def test_the_published_model_names_no_corrector():
    """jcd/model.py is JCD as published: it names none of the correctors' options, old or
    new (tests/test_house.py checks that it imports none)."""
    import re
    from pathlib import Path

    import jcd.model

    source = Path(jcd.model.__file__).read_text()
    # the option keys, old and new (a base's one-word name is plain English there)
    names = {*OPTIONS, *(k.split(".")[1] for k in MOVED_KEYS)} - {"base"}
    named = [n for n in names if re.search(rf"\b{n}\b", source)]
    assert not named, f"model.py names corrector options: {named}"


def test_the_corrector_options_match_the_docs_and_the_cli_help(capsys):
    """docs/jcd.md has a row for every [corrector] option and base and for no other; the
    readout ratio's help names exactly the correctors that read it."""
    import re
    from pathlib import Path

    from jcd import cli

    docs = (Path(__file__).resolve().parents[2] / "docs" / "jcd.md").read_text()
    import dataclasses

    assert set(OPTIONS) == {f.name for f in dataclasses.fields(CorrectorConfig)}
    rows = set(re.findall(r"^\| `\[corrector\] ([a-z_]+)", docs, re.M))
    assert rows == set(OPTIONS), rows ^ set(OPTIONS)
    documented_bases = set(re.findall(r'^\| `base = "([a-z_]+)"`', docs, re.M))
    assert documented_bases == {"published", *BASES}, documented_bases
    assert cli.READOUT_RATIO_READERS == readout_ratio_readers()
    for command in ("test", "infer"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        help_text = " ".join(capsys.readouterr().out.split())
        assert f"read by the correctors {readout_ratio_readers()}" in help_text, command
