"""The classical unroll (`jcd unroll`, `jcd test --unroll R`): flow + constant velocity."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch
from PIL import Image

from jcd.cli import main
from jcd.unroll import ClassicalUnroll, dis_flow, unroll

#: a photograph on an emitting plane 4 m ahead of a camera sliding along x: uniform image
#: motion of SPEED_PX px per frame period; no integrator noise (only pixel and time jitter)
PAN = """<scene version="3.0.0">
  <sensor type="rolling_shutter">
    <float name="fov" value="60"/>
    <float name="frame_rate" value="15"/>
    <float name="gs_exposure_time" value="0.0005"/>
    <float name="readout_time" value="{readout}"/>
    <animation name="to_world">
      <transform time="-1"><lookat origin="-{dx}, 0, 0" target="-{dx}, 0, 1" up="0, 1, 0"/></transform>
      <transform time="1"><lookat origin="{dx}, 0, 0" target="{dx}, 0, 1" up="0, 1, 0"/></transform>
    </animation>
    <film type="hdrfilm"><integer name="width" value="128"/><integer name="height" value="96"/>
      <rfilter type="box"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><rotate y="1" angle="180"/><scale value="8"/><translate z="4"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
    <emitter type="area"><texture type="bitmap" name="radiance">
      <string name="filename" value="{photo}"/><boolean name="raw" value="true"/></texture></emitter>
  </shape>
</scene>"""
SPEED_PX = 12.0
WIDTH, FPS = 128, 15.0


def render_pan(tmp_path, readout_ratio: float) -> dict[str, np.ndarray]:
    """rs_sharp frames 0 and 1 and gs_sharp frame 1 (the middle line's instant), uint8."""
    from skimage import data

    from rssim.io import read_exr, srgb_encode, to_uint8
    from rssim.render_job import RenderJobOptions, render_scene
    from rssim.variant import select_variant

    select_variant("llvm_ad_rgb")
    photo = tmp_path / "photo.png"
    Image.fromarray(data.astronaut()).save(photo)
    focal = WIDTH / 2 / np.tan(np.radians(30))
    metres_per_s = SPEED_PX * FPS * 4 / focal  # image speed = f * v / depth
    scene = tmp_path / "pan.xml"
    scene.write_text(PAN.format(readout=readout_ratio / FPS, dx=metres_per_s, photo=photo))
    out = tmp_path / "render"
    settings = RenderJobOptions(frames=2, spp=16, streams=("rs_sharp", "gs_sharp"), denoise="none")
    render_scene(scene, out, settings, progress=False)
    img = {
        f"{s}_{k}": to_uint8(srgb_encode(read_exr(out / s / f"{k:05d}.exr")))
        for s in ("rs_sharp", "gs_sharp")
        for k in (0, 1)
    }
    return {"rs_0": img["rs_sharp_0"], "rs_1": img["rs_sharp_1"], "gs_1": img["gs_sharp_1"]}


def residual_px(a: np.ndarray, b: np.ndarray) -> float:
    """Median displacement (px) between two images over their central part."""
    f = dis_flow(a, b)[12:-12, 12:-12]
    return float(np.median(np.hypot(f[..., 0], f[..., 1])))


@pytest.fixture(scope="module")
def pan(tmp_path_factory, variant):
    return render_pan(tmp_path_factory.mktemp("pan"), readout_ratio=1.0)


def test_unroll_recovers_a_rendered_constant_velocity_pan(pan):
    tm = np.repeat((np.arange(96) / 95 - 0.5)[:, None], 128, 1)
    before = residual_px(pan["rs_1"], pan["gs_1"])
    after = residual_px(unroll(pan["rs_1"], pan["rs_0"], tm, 1.0), pan["gs_1"])
    assert before > 1.5, before  # the RS skew: up to 6 px at the top and bottom lines
    assert after < 0.5, (before, after)  # measured: 2.2 px -> 0.05 px
    assert np.array_equal(unroll(pan["rs_1"], pan["rs_0"], tm, 0.0), pan["rs_1"])  # r = 0


def test_unroll_is_scored_by_the_protocol_and_corrects_folders(pan, tmp_path, capsys):
    pairs = tmp_path / "pairs" / "pan"
    pairs.mkdir(parents=True)
    for name, img in pan.items():
        Image.fromarray(img).save(pairs / f"{name}.png")
    assert (
        main(
            [
                "test",
                "--unroll",
                "1.0",
                "--data",
                str(tmp_path / "pairs"),
                "--layout",
                "pairs",
                "--out",
                str(tmp_path / "e"),
            ]
        )
        == 0
    )
    table = capsys.readouterr().out
    assert "classical unroll (r = 1)" in table
    # #38: beside the identity, the unroll and the oracle, labelled as a measurement
    assert "| oracle: warp by DIS flow from the target (a measurement) |" in table
    assert "| classical unroll |" in table and "unroll-to-oracle gap" in table
    row = next(csv.DictReader(open(tmp_path / "e" / "results.csv")))
    assert float(row["psnr"]) > float(row["input_psnr"]) + 3, row
    frames = tmp_path / "frames"
    frames.mkdir()
    for k, name in enumerate(("rs_0", "rs_1")):
        Image.fromarray(pan[name]).save(frames / f"{k:03d}.png")
    assert (
        main(["unroll", "--input", str(frames), "--out", str(tmp_path / "u"), "--no-progress"]) == 0
    )
    assert sorted(p.name for p in (tmp_path / "u").iterdir()) == ["00000.png", "00001.png"]


def test_module_interface_and_bad_ratios(capsys, tmp_path):
    frames = torch.rand(1, 2, 3, 16, 16)
    out = ClassicalUnroll(0.0)(frames, torch.zeros(1, 1, 16, 16))["images"][0]
    assert out.shape == (1, 3, 16, 16)
    assert torch.allclose(out, (frames[:, 1] * 255).round() / 255)  # r = 0: the input's levels
    for bad in ("5", "nan", "-1", "x"):
        with pytest.raises(SystemExit) as e:
            main(["test", "--unroll", bad, "--data", str(tmp_path)])
        err = capsys.readouterr().err.strip().splitlines()
        assert e.value.code == 2 and len(err) == 1 and "readout ratio in [0, 2]" in err[0], err
    with pytest.raises(SystemExit) as e:  # neither --checkpoint nor --unroll
        main(["test", "--data", str(tmp_path)])
    assert e.value.code == 2 and "one of the arguments" in capsys.readouterr().err


def test_unroll_and_infer_never_replace_their_input_or_files_unasked(tmp_path, capsys):
    """#37: ``--input D --out D`` replaced the input frames, and same-named files of
    --out were replaced without asking.  Both are one-line errors before anything is
    written; --overwrite replaces what the run writes, and nothing else."""
    from PIL import Image

    from jcd import checkpoint
    from jcd.model import JCD, JCDConfig

    frames = tmp_path / "frames"
    frames.mkdir()
    rng = np.random.default_rng(0)
    for i in range(3):
        Image.fromarray(rng.integers(0, 255, (16, 16, 3), dtype=np.uint8)).save(
            frames / f"{i:05d}.png"
        )
    before = {p.name: p.read_bytes() for p in frames.iterdir()}
    weights = tmp_path / "w.pt"
    checkpoint.save_weights(weights, JCD(JCDConfig(width=0.25)))
    for command in (["unroll"], ["infer", "--checkpoint", str(weights)]):
        assert main([*command, "--input", str(frames), "--out", str(frames), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "is the --input folder" in err[0], err
        assert {p.name: p.read_bytes() for p in frames.iterdir()} == before
    out = tmp_path / "out"
    out.mkdir()
    (out / "00001.png").write_bytes(b"mine")
    (out / "notes.txt").write_text("mine")
    argv = ["unroll", "--input", str(frames), "--out", str(out), "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--overwrite replaces them" in err[0], err
    assert sorted(p.name for p in out.iterdir()) == ["00001.png", "notes.txt"]
    assert (out / "00001.png").read_bytes() == b"mine"
    assert main([*argv, "--overwrite"]) == 0
    assert (out / "00001.png").read_bytes() != b"mine" and (out / "notes.txt").read_text() == "mine"


ACCELERATING = PAN.replace(
    """      <transform time="-1"><lookat origin="-{dx}, 0, 0" target="-{dx}, 0, 1" up="0, 1, 0"/></transform>
      <transform time="1"><lookat origin="{dx}, 0, 0" target="{dx}, 0, 1" up="0, 1, 0"/></transform>""",
    """      <transform time="-1"><lookat origin="{x0}, 0, 0" target="{x0}, 0, 1" up="0, 1, 0"/></transform>
      <transform time="{tm}"><lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/></transform>
      <transform time="1"><lookat origin="{x2}, 0, 0" target="{x2}, 0, 1" up="0, 1, 0"/></transform>""",
)


def test_the_oracle_warp_reads_the_exact_field_and_beats_the_unroll_when_velocity_changes(
    tmp_path, variant
):
    """#38: on a pan that speeds up 3x at frame 1's middle line (constant velocity cannot
    model it), the current RS frame warped by rssim's exact rs_to_gs (the oracle, a
    measurement) lands well above the classical unroll, which lands above the input."""
    from skimage import data

    from jcd.data import read_displacement
    from jcd.metrics import psnr
    from jcd.oracle import LABELS, oracle
    from rssim.io import read_exr, srgb_encode, to_uint8
    from rssim.render_job import RenderJobOptions, render_scene
    from rssim.variant import select_variant

    select_variant("llvm_ad_rgb")
    photo = tmp_path / "photo.png"
    Image.fromarray(data.astronaut()).save(photo)
    v = SPEED_PX * FPS * 4 / (WIDTH / 2 / np.tan(np.radians(30)))  # m/s for SPEED_PX px/frame
    tm = 1 / FPS
    scene = tmp_path / "pan.xml"
    scene.write_text(
        ACCELERATING.format(
            readout=1 / FPS, photo=photo, tm=tm, x0=-v * (1 + tm), x2=3 * v * (1 - tm)
        )
    )
    out = tmp_path / "render"
    options = RenderJobOptions(
        frames=2, spp=16, streams=("rs_sharp", "gs_sharp"), denoise="none", gt=("rs_to_gs",)
    )
    render_scene(scene, out, options, progress=False)
    img = {
        f"{s}_{k}": to_uint8(srgb_encode(read_exr(out / s / f"{k:05d}.exr")))
        for s in ("rs_sharp", "gs_sharp")
        for k in (0, 1)
    }
    lines = np.repeat((np.arange(96) / 95 - 0.5)[:, None], 128, 1)
    unrolled = unroll(img["rs_sharp_1"], img["rs_sharp_0"], lines, 1.0)
    as_tensor = lambda a: torch.from_numpy(a).permute(2, 0, 1).float() / 255  # noqa: E731
    field = read_displacement(out / "gt" / "rs_to_gs" / "00001.exr")
    warped, kind = oracle(as_tensor(img["rs_sharp_1"]), as_tensor(img["gs_sharp_1"]), field)
    assert kind == "rs_to_gs" and "oracle" in LABELS[kind]
    from jcd.metrics import to_uint8 as tensor_to_uint8

    identity, classical = (
        psnr(img["rs_sharp_1"], img["gs_sharp_1"]),
        psnr(unrolled, img["gs_sharp_1"]),
    )
    exact = psnr(tensor_to_uint8(warped), img["gs_sharp_1"])
    assert classical > identity + 1 and exact > classical + 2, (identity, classical, exact)
