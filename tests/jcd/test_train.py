"""Trainer: config typing, kill/resume equality, DDP, evaluation protocol, inference, errors."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from jcd.cli import main  # noqa: E402
from jcd.config import ConfigError, load_config  # noqa: E402
from jcd.train import TrainError, train  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def test_config_types_and_unknown_keys(tmp_path, tiny_config):
    cfg = load_config(tiny_config)
    assert cfg.model.width == 0.25 and cfg.data.crop == (16, 16) and cfg.train.lr_min == 1e-8
    yaml_cfg = tmp_path / "c.yaml"
    yaml_cfg.write_text(
        f"model: {{width: 0.5}}\nloss: {{perceptual_weight: 0}}\ndata: {{root: {tmp_path}}}\n"
    )
    assert load_config(yaml_cfg).model.width == 0.5
    bad = tmp_path / "bad.toml"
    bad.write_text(tiny_config.read_text().replace("[train]", "[train]\nlearning_rate = 1"))
    with pytest.raises(ConfigError, match=r"\[train\]: unknown key 'learning_rate'"):
        load_config(bad)
    bad.write_text(tiny_config.read_text().replace("batch_size = 2", "batch_size = 0"))
    with pytest.raises(ConfigError, match="batch_size must be >= 1"):
        load_config(bad)
    bad.write_text(tiny_config.read_text().replace("crop = [16, 16]", "crop = [15, 16]"))
    with pytest.raises(ConfigError, match="multiples of 4"):
        load_config(bad)
    # jcd's old reader turned the first three into 2, 1.0 and 1 (issue #23 item 4)
    for old, new, words in (
        ("epochs = 2", "epochs = 2.7", "expected an integer"),
        ("lr = 1e-3", "lr = true", "expected a number"),
        ("batch_size = 2", "batch_size = true", "expected an integer"),
        ("seed = 5", "seed = 99999999999999999999", "train.seed must be in"),
        ("width = 0.25", "width = inf", "finite"),
    ):
        bad.write_text(tiny_config.read_text().replace(old, new, 1))
        with pytest.raises(ConfigError, match=words):
            load_config(bad)


def test_perceptual_term_needs_weights_or_explicit_zero(tmp_path, tiny_config):
    cfg = tmp_path / "vgg.toml"
    cfg.write_text(
        tiny_config.read_text().replace("perceptual_weight = 0.0", "perceptual_weight = 1.0")
    )
    try:
        import torchvision  # noqa: F401

        from jcd.losses import VGGPerceptual

        VGGPerceptual()
        pytest.skip("VGG19 weights are cached on this machine")
    except Exception:
        pass
    with pytest.raises(TrainError, match="perceptual_weight = 0"):
        train(cfg, tmp_path / "run", progress=False)


def weights(ckpt):
    return torch.load(ckpt, weights_only=False)["model"]


def test_killed_and_resumed_run_matches_uninterrupted(tmp_path, tiny_config):
    full = train(tiny_config, tmp_path / "full", progress=False)
    part = tmp_path / "part"

    class Killed(Exception):
        pass

    def kill_at_5(step):
        if step == 5:
            raise Killed

    with pytest.raises(Killed):  # "killed" after step 5; the last save was at step 4
        train(tiny_config, part, progress=False, on_step=kill_at_5)
    assert torch.load(part / "checkpoint.pt", weights_only=False)["step"] == 4
    resumed = train(tiny_config, part, resume=True, progress=False)
    a, b = weights(full), weights(resumed)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert (part / "curves.png").is_file() and (part / "config.toml").is_file()
    lines = (part / "scalars.csv").read_text().splitlines()
    assert lines[0] == "step,epoch,lr,loss,psnr" and len(lines) > 5
    # #37: step 5 was logged before the kill and again after the resume; now once, as in
    # the uninterrupted run
    steps = [int(ln.split(",")[0]) for ln in lines[1:]]
    assert steps == sorted(set(steps))
    assert lines == (tmp_path / "full" / "scalars.csv").read_text().splitlines()


def test_warmup_rises_linearly_then_follows_the_cosine_and_resumes():
    from jcd.config import TrainConfig
    from jcd.train import schedule

    def lrs(t, total, state=None, steps=None):
        opt = torch.optim.Adam([torch.zeros(1, requires_grad=True)], lr=t.lr)
        sched = schedule(opt, t, total)
        if state:  # as a resumed run restores both
            opt.load_state_dict(state[0])
            sched.load_state_dict(state[1])
        out = []
        for _ in range(steps or total):
            out.append(sched.get_last_lr()[0])
            opt.step()
            sched.step()
        return out, (opt.state_dict(), sched.state_dict())

    t = TrainConfig(lr=1e-3, lr_min=1e-5, warmup_steps=4)
    got, _ = lrs(t, 20)
    assert got[:5] == pytest.approx([2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3])
    assert all(a >= b for a, b in zip(got[4:], got[5:])) and got[-1] > 1e-5
    cosine, _ = lrs(TrainConfig(lr=1e-3, lr_min=1e-5), 16)
    assert got[4:] == pytest.approx(cosine)  # the same cosine over the steps that remain
    first, state = lrs(t, 20, steps=7)
    rest, _ = lrs(t, 20, state=state, steps=13)
    assert first + rest == pytest.approx(got)


def test_max_steps_saves_what_it_trained(tmp_path, tiny_config, capsys):
    """--max-steps below checkpoint_every still writes the checkpoint it reports."""
    out = tmp_path / "short"
    assert (
        main(
            [
                "train",
                "--config",
                str(tiny_config),
                "--out",
                str(out),
                "--max-steps",
                "1",
                "--no-progress",
            ]
        )
        == 0
    )
    assert f"wrote {out / 'checkpoint.pt'}" in capsys.readouterr().out
    assert torch.load(out / "checkpoint.pt", weights_only=False)["step"] == 1


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_two_process_gloo_ddp(tmp_path, tiny_config):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--nproc_per_node",
            "2",
            "--master_addr",
            "127.0.0.1",
            "--master_port",
            str(free_port()),
            "-m",
            "jcd",
            "train",
            "--config",
            str(tiny_config),
            "--out",
            str(tmp_path / "ddp"),
            "--no-progress",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    state = torch.load(tmp_path / "ddp" / "checkpoint.pt", weights_only=False)
    # 6 windows, batch 2 per process, 2 processes: 1 step per epoch, 2 epochs
    assert state["step"] == 2 and state["epoch"] == 2


def test_evaluate_and_infer(tmp_path, tiny_config, bsrscd, capsys):
    ckpt = train(tiny_config, tmp_path / "run", progress=False)
    rc = main(
        [
            "test",
            "--checkpoint",
            str(ckpt),
            "--data",
            str(bsrscd),
            "--out",
            str(tmp_path / "ev"),
            "--save-frames",
        ]
    )
    assert rc == 0
    table = capsys.readouterr().out
    assert "| input (identity) |" in table and "6 frames scored" in table
    rows = (tmp_path / "ev" / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 6 and rows[0].startswith("sequence,frame,psnr,ssim,lpips")
    assert len(list((tmp_path / "ev" / "frames").rglob("*.png"))) == 6
    # inference on an odd size (padded to multiples of 4 and cropped back)
    from PIL import Image

    src = tmp_path / "clip"
    src.mkdir()
    for k in range(3):
        Image.new("RGB", (30, 26), (40 * k, 90, 160)).save(src / f"f{k}.png")
    rc = main(
        [
            "infer",
            "--checkpoint",
            str(ckpt),
            "--input",
            str(src),
            "--out",
            str(tmp_path / "inf"),
            "--no-progress",
        ]
    )
    assert rc == 0
    outs = sorted((tmp_path / "inf").glob("*.png"))
    assert len(outs) == 3 and Image.open(outs[0]).size == (30, 26)


def expect_exit2(capsys, argv, *words):
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]


def test_bad_input(tmp_path, tiny_config, bsrscd, capsys):
    expect_exit2(
        capsys,
        ["test", "--checkpoint", str(tmp_path / "none.pt"), "--data", str(bsrscd)],
        "none.pt",
        "no such checkpoint",
    )
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    expect_exit2(
        capsys,
        ["test", "--checkpoint", str(junk), "--data", str(bsrscd)],
        "junk.pt",
        "not a readable",
    )
    ckpt = train(tiny_config, tmp_path / "run", max_steps=2, progress=False)
    state = torch.load(ckpt, weights_only=False)
    state["model_config"]["width"] = 0.5  # weights of another architecture
    other = tmp_path / "other.pt"
    torch.save(state, other)
    expect_exit2(
        capsys,
        ["test", "--checkpoint", str(other), "--data", str(bsrscd)],
        "other.pt",
        "do not fit the JCD architecture",
    )
    bad = tmp_path / "bad.toml"
    bad.write_text(tiny_config.read_text() + "\n[extra]\nx = 1\n")
    expect_exit2(
        capsys,
        ["train", "--config", str(bad), "--out", str(tmp_path / "r2")],
        "unknown key 'extra'",
    )
    expect_exit2(
        capsys,
        ["test", "--checkpoint", str(ckpt), "--data", str(tmp_path / "nodata")],
        "neither the BS-RSCD, the Fastec-RS nor the pairs layout",
    )


def test_weighted_mixture_of_layouts(tmp_path, bsrscd):
    from jcd.data import WeightedDistributedSampler
    from jcd_fixtures import make_fastec

    fastec = make_fastec(tmp_path / "fastec")
    cfg = tmp_path / "mix.toml"
    cfg.write_text(f"""
[model]
width = 0.25
[loss]
perceptual_weight = 0.0
[data]
crop = [16, 16]
batch_size = 2
[[data.sources]]
root = "{bsrscd}"
weight = 3.0
[[data.sources]]
root = "{fastec}"
layout = "fastec"
weight = 1.0
[train]
epochs = 1
device = "cpu"
""")
    assert load_config(cfg).data.source_list()[1].layout == "fastec"
    ckpt = train(cfg, tmp_path / "run", progress=False)
    assert torch.load(ckpt, weights_only=False)["step"] == 5  # (6 + 4 windows) / batch 2
    # 6 BS-RSCD windows at weight 3, 4 Fastec windows at weight 1
    w = torch.cat(
        [torch.full((6,), 3 / 6, dtype=torch.float64), torch.full((4,), 1 / 4, dtype=torch.float64)]
    )
    s = WeightedDistributedSampler(w, seed=1)
    draws = [i for e in range(400) for i in (s.set_epoch(e) or list(s))]
    assert np.mean(np.array(draws) < 6) == pytest.approx(0.75, abs=0.02)
    a = WeightedDistributedSampler(w, 2, 0, seed=1)
    b = WeightedDistributedSampler(w, 2, 1, seed=1)
    assert len(list(a)) == len(list(b)) == 5


def test_example_configs_parse():
    for name in ("published.toml", "cpu_mixture.toml"):
        cfg = load_config(ROOT / "configs" / "train" / name)
        assert cfg.train.seed == 39
    assert load_config(ROOT / "configs" / "train" / "published.toml").data.batch_size == 8
    for name, frames in (("line_profile_pairs.toml", 2), ("line_profile_three_frames.toml", 3)):
        cfg = load_config(ROOT / "configs" / "train" / name)
        assert cfg.corrector.base == "line_profile" and cfg.data.mirror and cfg.data.cache
        assert (2 if cfg.model.single_warp else 3) == frames


def test_infer_on_a_video(tmp_path, tiny_config):
    from jcd.infer import read_frames, write_video

    ckpt = train(tiny_config, tmp_path / "run", max_steps=2, progress=False)
    frames = [np.full((24, 32, 3), 30 * k, dtype=np.uint8) for k in range(4)]
    video = tmp_path / "clip.mp4"
    write_video(video, frames, 15)
    decoded, rate = read_frames(video)
    assert len(decoded) == 4 and rate == pytest.approx(15) and decoded[0].shape == (3, 24, 32)
    rc = main(
        [
            "infer",
            "--checkpoint",
            str(ckpt),
            "--input",
            str(video),
            "--out",
            str(tmp_path / "o"),
            "--no-progress",
        ]
    )
    assert rc == 0
    assert (
        len(list((tmp_path / "o").glob("*.png"))) == 4
        and (tmp_path / "o" / "clip_restored.mp4").is_file()
    )
