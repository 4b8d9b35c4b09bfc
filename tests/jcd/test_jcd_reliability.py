"""jcd under hostile input (issue #14): one line, exit 2, no code run from a file."""

import json
import os

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from jcd.cli import main  # noqa: E402
from jcd.train import train  # noqa: E402


def expect_exit2(capsys, argv, *words):
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]


class _Marker:
    """Unpickling calls os.system: a checkpoint that would run code."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


def test_a_checkpoint_cannot_run_code(tmp_path, bsrscd, capsys):
    marker = tmp_path / "pwned"
    evil = tmp_path / "evil.pt"
    torch.save(
        {"format": "jcd-1", "model_config": {}, "model": {}, "payload": _Marker(marker)}, evil
    )
    for argv in (
        ["test", "--checkpoint", str(evil), "--data", str(bsrscd), "--out", str(tmp_path / "e")],
        ["infer", "--checkpoint", str(evil), "--input", str(bsrscd), "--out", str(tmp_path / "i")],
    ):
        expect_exit2(capsys, argv, "evil.pt", "refused")
    assert not marker.exists()


def test_a_plain_pickle_is_refused_in_one_line(tmp_path, bsrscd, capsys):
    """Plain pickle (not torch's zip format) made to run code: refused, without torch's
    protocol warnings on stderr, and nothing runs."""
    import pickle

    marker = tmp_path / "pwned"
    evil = tmp_path / "plain.pt"
    evil.write_bytes(pickle.dumps({"format": "jcd-2", "payload": _Marker(marker)}, protocol=4))
    expect_exit2(
        capsys, ["test", "--checkpoint", str(evil), "--data", str(bsrscd)], "plain.pt", "refused"
    )
    assert not marker.exists()


def test_bad_paths_devices_and_checkpoints(tmp_path, tiny_config, bsrscd, capsys):
    ckpt = train(tiny_config, tmp_path / "run", max_steps=1, progress=False)
    a_file = tmp_path / "file"
    a_file.write_text("x")
    expect_exit2(
        capsys,
        ["train", "--config", str(tiny_config), "--out", str(a_file)],
        "file",
        "cannot write",
    )
    expect_exit2(
        capsys,
        ["test", "--checkpoint", str(ckpt), "--data", str(bsrscd), "--out", str(a_file)],
        "cannot write",
    )
    expect_exit2(
        capsys,
        ["test", "--checkpoint", str(ckpt), "--data", str(bsrscd), "--device", "bogus"],
        "'bogus'",
        "not a device",
    )
    if not torch.cuda.is_available():
        expect_exit2(
            capsys,
            [
                "infer",
                "--checkpoint",
                str(ckpt),
                "--input",
                str(bsrscd),
                "--out",
                str(tmp_path / "i"),
                "--device",
                "cuda",
            ],
            "no CUDA device",
        )
    state = torch.load(ckpt, weights_only=True)
    del state["model_config"]
    torch.save(state, tmp_path / "nocfg.pt")
    expect_exit2(
        capsys,
        ["test", "--checkpoint", str(tmp_path / "nocfg.pt"), "--data", str(bsrscd)],
        "nocfg.pt",
        "model_config",
    )


def test_bad_configs_and_resume(tmp_path, tiny_config, capsys):
    bad = tmp_path / "crop.toml"
    bad.write_text(tiny_config.read_text().replace("crop = [16, 16]", "crop = 5"))
    expect_exit2(
        capsys,
        ["train", "--config", str(bad), "--out", str(tmp_path / "r")],
        "[data] crop",
        "list of 2",
    )
    run = tmp_path / "run"
    train(tiny_config, run, max_steps=1, progress=False)
    expect_exit2(
        capsys,
        ["train", "--config", str(tiny_config), "--out", str(run)],
        "holds a training run",
        "--resume",
        "--overwrite",
    )
    wide = tmp_path / "wide.toml"
    wide.write_text(tiny_config.read_text().replace("width = 0.25", "width = 0.5"))
    expect_exit2(
        capsys,
        ["train", "--config", str(wide), "--out", str(run), "--resume"],
        "checkpoint.pt",
        "started with another config",
    )
    assert (
        main(
            [
                "train",
                "--config",
                str(tiny_config),
                "--out",
                str(run),
                "--overwrite",
                "--max-steps",
                "1",
                "--no-progress",
            ]
        )
        == 0
    )


def test_meta_without_readout_direction(tmp_path, tiny_config, bsrscd, capsys):
    ckpt = train(tiny_config, tmp_path / "run", max_steps=1, progress=False)
    meta = bsrscd / "test" / "rssim" / "0000" / "meta.json"
    meta.parent.mkdir(parents=True)
    meta.write_text(json.dumps({"timing": {}}))
    expect_exit2(
        capsys,
        ["test", "--checkpoint", str(ckpt), "--data", str(bsrscd), "--out", str(tmp_path / "e")],
        "meta.json",
        "readout_direction",
    )


def test_sixteen_bit_frames_are_scaled_by_their_depth(tmp_path):
    from PIL import Image

    from jcd.data import load_png

    grey = (np.linspace(0, 1, 64).reshape(8, 8) * 65535).astype(np.uint16)
    Image.fromarray(grey).save(tmp_path / "g16.png")
    t = load_png(tmp_path / "g16.png")
    assert t.shape == (3, 8, 8)
    np.testing.assert_allclose(t[0].numpy(), grey / 65535, atol=1e-6)


def test_training_refusals_before_anything_is_written(tmp_path, tiny_config, bsrscd, capsys):
    """Issue #24 items 6-9 and 12: each a one-line error, no run folder."""
    run = tmp_path / "run"
    for extra, words in (
        (["--max-steps", "0"], "must be >= 1"),
        (["--max-steps", "-5"], "must be >= 1"),
        (["--resume", "--overwrite"], "give one"),
    ):
        expect_exit2(
            capsys,
            ["train", "--config", str(tiny_config), "--out", str(run), *extra],
            *words.split("|"),
        )
        assert not run.exists()
    workers = tmp_path / "workers.toml"
    workers.write_text(
        tiny_config.read_text().replace("batch_size = 2", "batch_size = 2\nworkers = 1000000")
    )
    expect_exit2(
        capsys, ["train", "--config", str(workers), "--out", str(run)], "data.workers must be in"
    )
    assert not run.exists()


def test_a_diverging_run_stops_at_the_first_non_finite_loss(tmp_path, tiny_config):
    from jcd.train import TrainError

    wild = tmp_path / "wild.toml"
    wild.write_text(tiny_config.read_text().replace("lr = 1e-3", "lr = 1e30\nlr_min = 0.0"))
    with pytest.raises(TrainError, match="the loss is .* at step"):
        train(wild, tmp_path / "run", max_steps=4, progress=False)
    assert not (
        tmp_path / "run" / "checkpoint.pt"
    ).exists()  # checkpoint_every 2: nothing finite to save


@pytest.mark.parametrize("width, words", [("abc", "expected a number"), (1e6, "must be in (0, 4]")])
def test_checkpoint_model_config_is_checked_before_building(tmp_path, bsrscd, capsys, width, words):
    from jcd import checkpoint
    from jcd.model import JCD

    path = tmp_path / "w.pt"
    checkpoint.save_weights(path, JCD(width=0.25))
    state = torch.load(path, weights_only=True)
    state["model_config"]["width"] = width
    torch.save(state, path)
    expect_exit2(
        capsys,
        ["test", "--checkpoint", str(path), "--data", str(bsrscd), "--out", str(tmp_path / "e")],
        "w.pt model_config",
        words,
    )


def test_a_full_disk_while_saving_is_one_line(tmp_path, tiny_config, capsys, monkeypatch):
    """Issue #24 item 11: torch's writer reports ENOSPC as a RuntimeError (a traceback)."""

    def full(obj, f, *a, **k):
        raise RuntimeError(
            "[enforce fail at inline_container.cc] . PytorchStreamWriter failed writing file: No space left on device"
        )

    monkeypatch.setattr(torch, "save", full)
    expect_exit2(
        capsys,
        [
            "train",
            "--config",
            str(tiny_config),
            "--out",
            str(tmp_path / "run"),
            "--max-steps",
            "2",
            "--no-progress",
        ],
        "checkpoint.pt",
        "cannot write",
        "No space left",
    )
    assert not list((tmp_path / "run").glob(".checkpoint.pt.*"))  # no temp file left


def test_unroll_of_tiny_frames_and_a_huge_learning_rate_are_one_line_errors(
    tmp_path, tiny_config, capsys
):
    """#37: `jcd unroll` on 1x1 frames raised cv2's traceback; lr = 1e300 failed in Adam."""
    from PIL import Image

    frames = tmp_path / "tiny"
    frames.mkdir()
    for i in range(2):
        Image.new("RGB", (1, 1)).save(frames / f"{i}.png")
    argv = ["unroll", "--input", str(frames), "--out", str(tmp_path / "u"), "--no-progress"]
    expect_exit2(capsys, argv, "at least 16 px")
    assert not (tmp_path / "u").exists()
    bad = tmp_path / "lr.toml"
    bad.write_text(tiny_config.read_text().replace("lr = 1e-3", "lr = 1e300"))
    expect_exit2(
        capsys, ["train", "--config", str(bad), "--out", str(tmp_path / "r")], "lr <= 1e+30"
    )


def test_tiny_and_huge_frames_are_one_line_errors(tmp_path, capsys, monkeypatch):
    """Issue #24 item 10: 1x1 pairs (a traceback deep in the flow or SSIM) and a
    decompression bomb (PIL's guard, lowered so that a 32 px frame trips it)."""
    from PIL import Image

    for size, words in (
        ((1, 1), "jcd needs frames of at least 16 px"),
        ((32, 32), "too large to read"),
    ):
        root = tmp_path / f"pairs{size[0]}" / "a"
        root.mkdir(parents=True)
        for name in ("rs_0", "rs_1", "gs_1"):
            Image.new("RGB", size).save(root / f"{name}.png")
        if size == (32, 32):
            monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 100)
        expect_exit2(
            capsys,
            [
                "test",
                "--unroll",
                "1",
                "--data",
                str(root.parent),
                "--layout",
                "pairs",
                "--out",
                str(tmp_path / "e"),
            ],
            words,
        )


@pytest.mark.parametrize("value, words", [(float("nan"), "NaN or infinite"), (1e30, "beyond")])
def test_weights_that_cannot_restore_are_refused(tmp_path, bsrscd, capsys, value, words):
    """#37: NaN weights (and weights near 1e30) restored black frames, scored 5 dB and
    exited 0; test and infer now refuse such a file in one line."""
    from jcd import checkpoint
    from jcd.model import JCD, JCDConfig

    model = JCD(JCDConfig(width=0.25))
    with torch.no_grad():
        model.out1.weight.fill_(value)
    bad = tmp_path / "bad.pt"
    checkpoint.save_weights(bad, model, dtype=torch.float32)
    for argv in (
        ["test", "--checkpoint", str(bad), "--data", str(bsrscd), "--out", str(tmp_path / "e")],
        ["infer", "--checkpoint", str(bad), "--input", str(bsrscd), "--out", str(tmp_path / "i")],
    ):
        expect_exit2(capsys, argv, "bad.pt", "out1.weight", words)
    assert not (tmp_path / "e").exists() and not (tmp_path / "i").exists()


def test_one_writer_per_jcd_output_folder(tmp_path, tiny_config, bsrscd, capsys):
    """#37: two `jcd train --overwrite` into one --out both exited 0 and left one run's
    config with the other's checkpoint.  While another process holds a folder, train and
    unroll (infer's path) into it are one-line errors naming the holder (the study:
    tests/jcd/test_study.py)."""
    import subprocess
    import sys

    from jcd_fixtures import HOLD_LOCK

    out = tmp_path / "busy"
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_LOCK, str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    try:
        assert holder.stdout.readline().strip() == b"locked"
        frames = (
            bsrscd
            / "test"
            / "rolling"
            / sorted(p.name for p in (bsrscd / "test" / "rolling").iterdir())[0]
        )
        for argv in (
            ["train", "--config", str(tiny_config), "--out", str(out), "--overwrite"],
            ["unroll", "--input", str(frames), "--out", str(out)],
        ):
            expect_exit2(capsys, [*argv, "--no-progress"], str(out), "in use by another process")
        assert sorted(p.name for p in out.iterdir()) == [".rssim-lock"]  # nothing written
    finally:
        holder.communicate(b"", timeout=30)


def test_interrupts_outputs_inside_data_and_temp_paths_are_one_line(
    tmp_path, bsrscd, capsys, monkeypatch
):
    """#37: Ctrl-C in `jcd train` printed 62 lines; `jcd test --save-frames --out DATA`
    wrote into the dataset; convert-official named its temp file in an error."""
    import jcd.train
    from jcd import checkpoint
    from jcd.model import JCD, JCDConfig

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(jcd.train, "train", interrupted)
    assert main(["train", "--config", "c.toml", "--out", str(tmp_path / "r")]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume" in err[0], err
    inside = bsrscd / "eval"
    argv = ["test", "--unroll", "1", "--data", str(bsrscd), "--out", str(inside), "--save-frames"]
    expect_exit2(capsys, argv, "inside --data")
    assert not inside.exists()

    def refused(src, dst):
        raise PermissionError(13, "Permission denied", src)

    monkeypatch.setattr(checkpoint.os, "replace", refused)
    with pytest.raises(checkpoint.CheckpointError) as e:
        checkpoint.save_weights(tmp_path / "w.pt", JCD(JCDConfig(width=0.25)))
    assert str(e.value) == f"{tmp_path / 'w.pt'}: cannot write: Permission denied"
