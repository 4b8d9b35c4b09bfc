"""`jcd study` (issue #12), two-frame pairs, fine-tuning init, identity start."""

from __future__ import annotations

import csv
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from jcd import checkpoint
from jcd.cli import main
from jcd.correctors import CorrectorConfig, build_model
from jcd.data import RSCDWindows, scan
from jcd.model import JCD, JCDConfig
from jcd.train import train
from jcd_fixtures import TINY_CONFIG, make_bsrscd

ROOT = Path(__file__).resolve().parents[2]


def make_pairs(root: Path, seqs: int = 3, h: int = 32, w: int = 32) -> Path:
    rng = np.random.default_rng(2)
    for s in range(seqs):
        d = root / f"pair{s}"
        d.mkdir(parents=True)
        for name in ("rs_0", "rs_1", "gs_1"):
            Image.fromarray(rng.integers(0, 255, (h, w, 3), dtype=np.uint8)).save(d / f"{name}.png")
    return root


def test_single_warp_forward_on_two_frames_equals_any_third():
    torch.manual_seed(0)
    model = JCD(JCDConfig(width=0.25, single_warp=True)).eval()
    frames = torch.rand(1, 3, 3, 32, 32)
    tm = torch.linspace(-0.5, 0.5, 32).view(1, 1, 32, 1).expand(1, 1, 32, 32)
    with torch.no_grad():
        two = model(frames[:, :2], tm)["images"][0]
        other = model(torch.cat([frames[:, :2], torch.rand(1, 1, 3, 32, 32)], 1), tm)["images"][0]
    assert torch.equal(two, other)
    with pytest.raises(ValueError, match="2 or 3"):
        model(frames[:, :1], tm)
    with pytest.raises(ValueError, match=r"\(B, 3, 3, H, W\)"):
        JCD(JCDConfig(width=0.25))(frames[:, :2], tm)


def test_a_fresh_model_returns_its_input():
    """The identity corrector: residual heads start at zero, so the untrained model is the
    identity at every scale; the published model (the default) is not."""
    torch.manual_seed(0)
    frames = torch.rand(2, 3, 3, 32, 32)
    tm = torch.zeros(2, 1, 32, 32)
    identity = build_model(JCDConfig(width=0.25), CorrectorConfig(base="identity"))
    images = identity(frames, tm)["images"]
    cur = frames[:, 1]
    assert torch.equal(images[0], cur)
    assert torch.allclose(images[1], torch.nn.functional.avg_pool2d(cur, 2))
    published = JCD(JCDConfig(width=0.25))(frames, tm)["images"][0]
    assert not torch.allclose(published, cur, atol=1e-3)


def test_pairs_layout_is_read_and_scored(tmp_path, capsys):
    pairs = make_pairs(tmp_path / "pairs")
    seqs = scan(pairs, "test", "auto", readout_direction="bottom_to_top")
    assert [s.name for s in seqs] == ["pair0", "pair1", "pair2"]
    item = RSCDWindows(seqs, frames=2)[0]
    assert item["frames"].shape == (2, 3, 32, 32) and item["index"] == 1
    assert item["time_map"][0, 0, 0] == pytest.approx(
        0.5
    )  # bottom_to_top: the top line is read last
    two = tmp_path / "two.pt"
    checkpoint.save_weights(
        two, build_model(JCDConfig(width=0.25, single_warp=True), CorrectorConfig(base="identity"))
    )
    assert (
        main(
            [
                "test",
                "--checkpoint",
                str(two),
                "--data",
                str(pairs),
                "--layout",
                "pairs",
                "--out",
                str(tmp_path / "e"),
                "--readout-direction",
                "bottom_to_top",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "3 frames scored (first frame of each sequence skipped)" in out
    rows = list(csv.DictReader(open(tmp_path / "e" / "results.csv")))
    assert len(rows) == 3 and all(r["psnr"] == r["input_psnr"] for r in rows)  # the identity model
    three = tmp_path / "three.pt"
    checkpoint.save_weights(three, JCD(JCDConfig(width=0.25)))
    assert (
        main(
            [
                "test",
                "--checkpoint",
                str(three),
                "--data",
                str(pairs),
                "--out",
                str(tmp_path / "e3"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        len(err) == 1 and "a 3-frame model needs at least 3" in err[0] and "single_warp" in err[0]
    )


def test_train_init_loads_weights_not_optimiser(tmp_path):
    data = make_bsrscd(tmp_path / "d")
    base_cfg = tmp_path / "base.toml"
    base_cfg.write_text(TINY_CONFIG.format(root=data))
    base = train(base_cfg, tmp_path / "base", max_steps=2, progress=False)
    weights = tmp_path / "base.pt"
    checkpoint.save_weights(weights, checkpoint.model_from(checkpoint.load(base)))
    assert weights.stat().st_size < 2_000_000
    ft_cfg = tmp_path / "ft.toml"
    ft_cfg.write_text(
        TINY_CONFIG.format(root=data).replace("lr = 1e-3", "lr = 1e-12\nlr_min = 0.0")
        + f'init = "{weights}"\n'
    )
    ft = checkpoint.load(train(ft_cfg, tmp_path / "ft", max_steps=1, progress=False))
    start = checkpoint.load(weights)["model"]
    assert ft["step"] == 1
    for k, v in ft["model"].items():  # lr 1e-12: still the initial weights
        assert torch.allclose(v.float(), start[k].float(), atol=1e-3), k
    other = tmp_path / "other.toml"
    other.write_text(ft_cfg.read_text().replace("width = 0.25", "width = 0.5"))
    assert main(["train", "--config", str(other), "--out", str(tmp_path / "o")]) == 2


#: the training tables of the tiny studies
TINY_TRAINING = """
[model]
width = 0.25
single_warp = true

[corrector]
base = "identity"

[loss]
perceptual_weight = 0.0

[data]
crop = [32, 32]
batch_size = 1

[train]
lr = 1e-3
checkpoint_every = 1
log_every = 1
device = "cpu"
"""

TINY_STUDY = (
    """
[study]
seed = 3
steps = 3
identity_ablation_steps = 2

[generate]
sequences = 2
frames = 3
size = [64, 48]
spp = 2
splits = "train:1,test:1"
config = "{tiny}"
"""
    + TINY_TRAINING
    + """
[[arms]]
name = "rssim"
kind = "rssim"

[[arms]]
name = "rowcopy_fastec"
kind = "rowcopy"
rowcopy_average = 1
rowcopy_fps = 240

[[arms]]
name = "classical"
kind = "classical"

[[arms]]
name = "geometry"   # rssim's data again, with its own corrector table
kind = "mixture"
parts = ["rssim"]
weights = [1.0]
corrector = {{ base = "own_warp", max_displacement = 6, displacement_weight = 1.0 }}

[[tests]]
name = "pairs"
root = "{pairs}"
layout = "pairs"
"""
)


class Killed(Exception):
    pass


@pytest.mark.slow
def test_tiny_study_end_to_end_and_resumed_after_a_kill(tmp_path, capsys):
    pairs = make_pairs(tmp_path / "pairs", h=48, w=64)
    config = tmp_path / "study.toml"
    config.write_text(
        TINY_STUDY.format(tiny=ROOT / "tests" / "data" / "tiny_generate.toml", pairs=pairs)
    )
    out = tmp_path / "s"
    real = make_pairs(tmp_path / "real", seqs=1, h=48, w=64)
    assert main(["study", str(config), "--out", str(out), "--test", f"real={real}:r=0.5"]) == 0
    table = (out / "results.md").read_text()
    assert "| identity (input) |" in table and "| rssim |" in table and "| classical |" in table
    assert "Off its own recipe" in table
    assert "- geometry: base = own_warp, max_displacement = 6, displacement_weight = 1.0" in table
    # #38: the oracle row, labelled a measurement, and each arm's share of the gap
    assert "| oracle warp (a measurement: it reads the target) |" in table
    assert "## Share of the unroll-to-oracle gap closed (PSNR)" in table
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert {(r["arm"], r["test"]) for r in rows} == {
        (a, t)
        for a in ("identity", "oracle", "rssim", "rowcopy_fastec", "classical", "geometry")
        for t in ("rssim", "rowcopy_fastec", "pairs", "real")
    }
    # the geometry arm trained its own model on rssim's data with its ground truth
    from jcd.config import load_config

    geometry = load_config(out / "arms" / "geometry.toml")
    assert geometry.corrector.base == "own_warp" and geometry.corrector.displacement_weight == 1.0
    assert load_config(out / "arms" / "rssim.toml").corrector.base == "identity"
    assert list((Path(geometry.data.sources[0].root)).glob("train/rssim/*/gt/rs_to_gs/*.exr"))
    # the classical arm trains nothing and is scored with each set's readout ratio
    assert not (out / "arms" / "classical").exists()
    assert (
        "classical unroll (r = 0.5)"
        in (out / "scores" / "classical" / "real" / "results.md").read_text()
    )
    for name in (
        "bars.png",
        "curves.png",
        "sheets/rssim.png",
        "sheets/pairs.png",
        "study.toml",
        "arms/rssim.toml",
        "arms/rssim__default_init/scalars.csv",
    ):
        assert (out / name).is_file(), name
    for arm in ("rssim", "rowcopy_fastec"):
        assert (out / "arms" / arm / "weights.pt").stat().st_size < 2_000_000
    assert (
        main(
            [
                "test",
                "--checkpoint",
                str(out / "arms" / "rssim" / "weights.pt"),
                "--data",
                str(pairs),
                "--out",
                str(tmp_path / "e"),
            ]
        )
        == 0
    )  # committed weights load like any checkpoint

    # killed while training the second arm, then resumed: the same table
    again = tmp_path / "again"
    again.mkdir()
    shutil.copytree(out / "data", again / "data")  # generation resumes (here: is already complete)
    held = (out / "study.toml").read_text()
    assert "# added by jcd study --test" in held and "readout_ratio = 0.5" in held
    (again / "study.toml").write_text(held)

    def kill(message):
        if message.startswith("study: training rowcopy_fastec"):
            raise Killed

    from jcd.study import run_study

    with pytest.raises(Killed):
        run_study(config, again, resume=True, log=kill, tests=(f"real={real}:r=0.5",))
    argv = ["study", str(config), "--out", str(again), "--resume", "--test", f"real={real}:r=0.5"]
    assert main(argv) == 0
    assert (again / "results.csv").read_text() == (out / "results.csv").read_text()
    capsys.readouterr()
    assert (
        main(["study", str(config), "--out", str(again)]) == 2
    )  # neither --resume nor --overwrite
    assert "--resume" in capsys.readouterr().err


def test_resume_continues_a_study_that_only_gained_arms_or_test_sets(tmp_path, capsys):
    """--resume takes a config that adds arms or test sets (what was made stays valid: data,
    arms and scores are keyed by recipe and name); any other change is a one-line error that
    leaves the folder as it was."""
    from jcd.study import StudyError, prepare_folder
    from jcd.study_config import load_study, parse_test_spec

    pairs = make_pairs(tmp_path / "pairs")
    text = TINY_STUDY.format(tiny=ROOT / "tests" / "data" / "tiny_generate.toml", pairs=pairs)
    config = tmp_path / "study.toml"
    config.write_text(text)
    out = tmp_path / "s"
    prepare_folder(config, load_study(config), out, resume=False, overwrite=False)
    (out / "arms" / "rssim").mkdir(parents=True)  # stands for a trained arm
    more = (
        text + '\n[[arms]]\nname = "late"\nkind = "mixture"\nparts = ["rssim"]\nweights = [1.0]\n'
    )
    config.write_text(more)
    real = parse_test_spec(f"real={pairs}:r=0.5")
    prepare_folder(config, load_study(config, (real,)), out, True, False, (real,))
    held = (out / "study.toml").read_text()
    assert held.startswith(more) and "readout_ratio = 0.5" in held
    assert (out / "arms" / "rssim").is_dir()
    with pytest.raises(StudyError, match="another study; use --resume"):  # not without --resume
        prepare_folder(config, load_study(config), out, False, False)

    for edit, why in [
        (("steps = 3\n", "steps = 4\n"), r"\[study\] changed"),
        (("max_displacement = 6", "max_displacement = 5"), "arm geometry changed"),
    ]:
        config.write_text(more.replace(*edit))
        before = (out / "study.toml").read_text()
        with pytest.raises(StudyError, match=why):
            prepare_folder(config, load_study(config, (real,)), out, True, False, (real,))
        assert (out / "study.toml").read_text() == before
    config.write_text(more)
    with pytest.raises(StudyError, match="test set real removed"):
        prepare_folder(config, load_study(config), out, True, False)
    config.write_text(text)  # an arm taken away: through the command line
    argv = ["study", str(config), "--out", str(out), "--resume", "--test", f"real={pairs}:r=0.5"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "arm late removed" in err[0], err
    assert (out / "study.toml").read_text() == held


@pytest.mark.parametrize(
    "edit, message",
    [
        (('kind = "rowcopy"', 'kind = "rowcast"'), "unknown kind 'rowcast'"),
        (("steps = 3\n", "steps = 0\n"), "zero budget"),
        (("max_displacement = 6", "max_displacement = 99"), "max_displacement must be in"),
        (("max_displacement = 6", "max_displacment = 6"), "max_displacment"),
        (("weights = [1.0]\n", "weights = [1.0]\ntrained = false\n"), "trained = false is for"),
        (("rowcopy_fps = 240\n", "rowcopy_fps = 240\nsequences = -1\n"), "sequences must be"),
        (('kind = "classical"\n', 'kind = "classical"\nsequences = 2\n'), "for generated arms"),
        (('layout = "pairs"', 'layout = "pairs"\nsplit = "x"'), None),
        (('name = "pairs"', 'name = "../pairs"'), "name must be letters, digits"),
        (('name = "geometry"', 'name = "geometry__seed4"'), "may not hold '__'"),
        (('splits = "train:1,test:1"', 'splits = "trainx:1,testy:1"'), "must name a train"),
        (
            ("weights = [1.0]\n", 'weights = [1.0]\nloader = { root = "x" }\n'),
            "not an arm's to set",
        ),
        (("weights = [1.0]\n", "weights = [1.0]\nschedule = { epochs = 3 }\n"), "not an arm's"),
        (
            ("weights = [1.0]\n", "weights = [1.0]\nloader = { crop = [30, 32] }\n"),
            "multiples of 4",
        ),
    ],
)
def test_bad_study_configs_are_one_line_errors(tmp_path, capsys, edit, message):
    pairs = make_pairs(tmp_path / "pairs")
    text = TINY_STUDY.format(
        tiny=ROOT / "tests" / "data" / "tiny_generate.toml", pairs=pairs
    ).replace(*edit)
    if message is None:  # a missing test folder
        text, message = text.replace(str(pairs), str(tmp_path / "gone")), "gone: no such folder"
    config = tmp_path / "bad.toml"
    config.write_text(text)
    out = tmp_path / "s"
    assert main(["study", str(config), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and str(config) in err[0], err
    assert err[0].count(str(config)) == 1, err  # #37: arm errors repeated their prefix
    assert not out.exists()


def test_study_profiles_parse():
    from jcd.study_config import load_study

    for name in ("cpu.toml", "gpu.toml"):
        cfg = load_study(ROOT / "configs" / "study" / name)
        arms = {a.name: a for a in cfg.arms}
        assert {"classical", "geometry"} <= set(arms), name
        assert cfg.training_of(arms["geometry"]).corrector.displacement_weight > 0
        if name == "gpu.toml":  # the CPU run's are from an earlier run (docs/study.md)
            assert cfg.training_of(arms["geometry_no_gt"]).corrector.displacement_weight == 0
            assert cfg.training_of(arms["published"]).corrector.base == "identity"
        assert cfg.training.model.single_warp  # scores pairs too
        # the row-copy arm trains the candidate's model, so the two differ only in data
        assert arms["rowcopy_fastec"].kind == "rowcopy"
        rowcopy, rssim = (
            cfg.training_of(arms[n]) for n in ("rowcopy_fastec", "classical_velocity")
        )
        assert rowcopy.model == rssim.model
        # the same corrector; only rssim's data has the ground truth to weigh
        assert rowcopy.corrector == dataclasses.replace(rssim.corrector, displacement_weight=0.0)
        assert rssim.corrector.base == "unroll_velocity"
    # an arm's own batches and schedule: the line-profile corrector reads whole frames
    line = load_study(ROOT / "configs" / "study" / "cpu.toml").arm("line_profile")
    cfg = load_study(ROOT / "configs" / "study" / "cpu.toml")
    t = cfg.training_of(line)
    assert t.corrector.base == "line_profile" and t.data.crop == (240, 320) and t.data.mirror
    assert t.train.lr == 1e-3 and cfg.training.train.lr == 3e-4  # the shared table keeps its own
    # the one-arm, three-seed profile trains exactly that arm on the same data
    seeded = load_study(ROOT / "configs" / "study" / "cpu_line_profile.toml")
    assert seeded.study.train_seeds == (7, 8, 9) and seeded.generate == cfg.generate
    own = seeded.training_of(seeded.arm("line_profile"))
    for section in ("model", "corrector", "loss"):
        assert getattr(own, section) == getattr(t, section), section
    keys = ("crop", "batch_size", "mirror", "cache")
    assert [getattr(own.data, k) for k in keys] == [getattr(t.data, k) for k in keys]
    keys = ("lr", "lr_min", "warmup_steps", "grad_clip", "device")
    assert [getattr(own.train, k) for k in keys] == [getattr(t.train, k) for k in keys]
    assert seeded.steps_of(seeded.arm("line_profile")) == cfg.steps_of(line)
    assert seeded.arm("fastec_like") == cfg.arm("fastec_like")


def test_checkpoints_of_the_pre_published_architecture_are_refused(tmp_path, capsys):
    """rssim < 0.3 built another network under the name JCD: its checkpoints get one line."""
    old = tmp_path / "old.pt"
    torch.save({"format": "jcd-1", "model_config": {"width": 0.25}, "model": {}}, old)
    with pytest.raises(checkpoint.CheckpointError, match="rssim < 0.3"):
        checkpoint.load(old)
    assert (
        main(
            [
                "infer",
                "--checkpoint",
                str(old),
                "--input",
                str(tmp_path),
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "retrain" in err[0], err
    assert not (tmp_path / "o").exists()


def test_a_generated_arm_may_render_fewer_of_the_same_scenes(tmp_path):
    """``sequences`` on a generated arm: its command renders the first that many sequences
    (rssim seeds and splits them by index: the same scenes); the other arms keep theirs."""
    from jcd.study import Study
    from jcd.study_config import load_study

    pairs = make_pairs(tmp_path / "pairs")
    text = TINY_STUDY.format(tiny=ROOT / "tests" / "data" / "tiny_generate.toml", pairs=pairs)
    config = tmp_path / "study.toml"
    config.write_text(text)
    whole = Study(load_study(config), tmp_path / "s")
    config.write_text(text.replace("rowcopy_fps = 240\n", "rowcopy_fps = 240\nsequences = 1\n"))
    part = Study(load_study(config), tmp_path / "s")

    def count(study, arm):
        cmd = study.generate_command(study.cfg.arm(arm), tmp_path / "d")
        return cmd[cmd.index("--sequences") + 1]

    assert (count(whole, "rowcopy_fastec"), count(part, "rowcopy_fastec")) == ("2", "1")
    assert count(part, "rssim") == "2"
    assert part.data_folder(part.cfg.arm("rssim")) == whole.data_folder(whole.cfg.arm("rssim"))
    assert part.data_folder(part.cfg.arm("rowcopy_fastec")) != whole.data_folder(
        whole.cfg.arm("rowcopy_fastec")
    )


def test_an_arm_whose_sequences_leave_a_split_empty_is_refused_before_training(tmp_path):
    from jcd.study import Study, StudyError
    from jcd.study_config import load_study

    pairs = make_pairs(tmp_path / "pairs")
    config = tmp_path / "study.toml"
    config.write_text(
        TINY_STUDY.format(tiny=ROOT / "tests" / "data" / "tiny_generate.toml", pairs=pairs)
    )
    study = Study(load_study(config), tmp_path / "s")
    arm = study.cfg.arm("rowcopy_fastec")
    folder = study.data_folder(arm)
    (folder / "train" / "rolling" / "0000").mkdir(parents=True)  # as if rendered: no test split
    with pytest.raises(StudyError, match="rowcopy_fastec: its 2 sequences give no test sequence"):
        study.check_splits(arm)
    (folder / "test" / "rolling" / "0001").mkdir(parents=True)
    study.check_splits(arm)


def test_a_split_left_empty_is_refused_before_anything_is_generated(tmp_path, capsys):
    """#37: a 1-sequence study rendered for 38 s before it said "gives no test sequence";
    `rssim generate --plan` tells before any work."""
    pairs = make_pairs(tmp_path / "pairs")
    config = tmp_path / "study.toml"
    config.write_text(
        TINY_STUDY.format(tiny=ROOT / "tests" / "data" / "tiny_generate.toml", pairs=pairs).replace(
            "sequences = 2\n", "sequences = 1\n"
        )
    )
    out = tmp_path / "s"
    assert main(["study", str(config), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "its 1 sequences give no train sequence" in err[0], err
    assert not out.exists()


def test_mixture_and_finetune_arms_parse(tmp_path):
    """[[arms]] lists (parts, weights) have any length; crop/size keep theirs."""
    from jcd.study_config import load_study

    config = tmp_path / "study.toml"
    config.write_text(
        "[generate]\nsize = [64, 48]\n[data]\ncrop = [32, 32]\n"
        '[[arms]]\nname = "a"\nkind = "rssim"\n[[arms]]\nname = "b"\nkind = "rowcopy"\n'
        '[[arms]]\nname = "mix"\nkind = "mixture"\nparts = ["a", "b"]\nweights = [1.0, 3.0]\n'
        '[[arms]]\nname = "ft"\nkind = "finetune"\nbase = "mix"\ndata = "b"\n'
    )
    cfg = load_study(config)
    assert cfg.arm("mix").parts == ("a", "b") and cfg.arm("mix").weights == (1.0, 3.0)
    assert cfg.generate.size == (64, 48) and cfg.arm("ft").base == "mix"
    config.write_text(config.read_text().replace("size = [64, 48]", "size = [64, 48, 2]"))
    with pytest.raises(Exception, match="size: expected a list of 2"):
        load_study(config)


def test_test_sets_from_the_command_line(tmp_path, capsys):
    from jcd.study_config import load_study, parse_test_spec

    real = make_pairs(tmp_path / "real", seqs=1)
    spec = parse_test_spec(f"fastec={real}:r=0.5")
    assert (spec.name, spec.root, spec.readout_ratio, spec.layout) == (
        "fastec",
        str(real),
        0.5,
        "auto",
    )
    assert parse_test_spec(f"carla={real}").readout_ratio == 1.0
    cfg = load_study(ROOT / "configs" / "study" / "cpu.toml", (spec,))
    assert cfg.tests[-1] == spec
    for bad in ("fastec", f"={real}", f"x={real}:r=9", f"x={real}:r=abc"):
        assert (
            main(
                [
                    "study",
                    str(ROOT / "configs" / "study" / "cpu.toml"),
                    "--out",
                    str(tmp_path / "s"),
                    "--test",
                    bad,
                ]
            )
            == 2
        )
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "NAME=PATH" in err[0], err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("name", ["../../victim/keep", "a/b", ".."])
def test_a_test_set_name_is_no_path(tmp_path, capsys, name):
    """#37: --test "../../victim/keep=DIR" overwrote a file outside --out; "a/b=DIR"
    trained, then failed writing sheets/a/b.png.  A test set's name names files in the
    study folder: refused in one line before anything is written."""
    pairs = make_pairs(tmp_path / "pairs")
    config = tmp_path / "study.toml"
    config.write_text(
        TINY_STUDY.format(tiny=ROOT / "tests" / "data" / "tiny_generate.toml", pairs=pairs)
    )
    out = tmp_path / "st" / "o"
    assert main(["study", str(config), "--out", str(out), "--test", f"{name}={pairs}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "NAME must be letters, digits" in err[0], err
    assert not (tmp_path / "st").exists()


def test_study_flags_and_folder_refusals(tmp_path, capsys):
    """#37: --resume --overwrite started over, --resume on a missing folder started a new
    study, and two studies could share a folder: each is one line, nothing written."""
    import subprocess
    import sys

    from jcd_fixtures import HOLD_LOCK

    pairs = make_pairs(tmp_path / "pairs")
    config = tmp_path / "study.toml"
    config.write_text(
        TINY_STUDY.format(tiny=ROOT / "tests" / "data" / "tiny_generate.toml", pairs=pairs)
    )
    out = tmp_path / "s"
    for flags, words in (
        (["--resume", "--overwrite"], "give one"),
        (["--resume"], "holds no study to resume"),
    ):
        assert main(["study", str(config), "--out", str(out), *flags]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err
        assert not out.exists()
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_LOCK, str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    try:
        assert holder.stdout.readline().strip() == b"locked"
        assert main(["study", str(config), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "in use by another process" in err[0], err
        assert sorted(p.name for p in out.iterdir()) == [".rssim-lock"]
    finally:
        holder.communicate(b"", timeout=30)


def test_a_study_with_nothing_to_score_on_is_refused(tmp_path, capsys):
    """#37: a study whose only arm is classical raised IndexError after writing files."""
    config = tmp_path / "s.toml"
    config.write_text("[data]\ncrop = [32, 32]\n\n[[arms]]\nname = 'c'\nkind = 'classical'\n")
    assert main(["study", str(config), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no test set to score on" in err[0], err
    assert not (tmp_path / "o").exists()


SEEDED_STUDY = (
    """
[study]
seed = 3
steps = 2
seeds = {seeds}
"""
    + TINY_TRAINING.replace("lr = 1e-3", "lr = 1e-2")
    + """
[[arms]]
name = "pairs"
kind = "dataset"
root = "{pairs}"
layout = "pairs"
trained = false

[[arms]]
name = "classical"
kind = "classical"

[[arms]]
name = "learned"
kind = "mixture"
parts = ["pairs"]
weights = [1.0]
"""
)


@pytest.mark.slow
def test_a_study_over_seeds_reports_mean_and_range_and_grows_by_seeds(tmp_path, capsys):
    """#38: [study] seeds trains every learned arm once per seed on the same data; the
    seeds give different weights, results.md shows each arm's mean and range, results.csv a
    row per seed and their mean; --resume with another seed trains only the new runs."""
    pairs = make_pairs(tmp_path / "pairs")
    config = tmp_path / "study.toml"
    config.write_text(SEEDED_STUDY.format(seeds="[3, 4]", pairs=pairs))
    out = tmp_path / "s"
    assert main(["study", str(config), "--out", str(out)]) == 0
    arms = out / "arms"
    assert sorted(p.name for p in arms.iterdir() if p.is_dir()) == ["learned", "learned__seed4"]
    a = checkpoint.load(arms / "learned" / "weights.pt")["model"]
    b = checkpoint.load(arms / "learned__seed4" / "weights.pt")["model"]
    assert any(not torch.equal(a[k], b[k]) for k in a), "the seeds trained the same weights"

    rows = list(csv.DictReader(open(out / "results.csv")))
    learned = {r["seed"]: float(r["psnr"]) for r in rows if r["arm"] == "learned"}
    assert set(learned) == {"3", "4", "mean"}
    assert learned["3"] != learned["4"]
    assert learned["mean"] == pytest.approx((learned["3"] + learned["4"]) / 2)
    assert [r["seed"] for r in rows if r["arm"] == "classical"] == [""]  # no seed, one row
    table = (out / "results.md").read_text()
    assert "seeds 3, 4 (each cell: the mean over the seeds" in table
    spread = abs(learned["3"] - learned["4"])
    assert f"| learned | {learned['mean']:.2f} ({spread:.2f}) |" in table

    # a third seed, by --resume: the two held runs are kept, one more is trained
    capsys.readouterr()
    config.write_text(SEEDED_STUDY.format(seeds="[3, 4, 5]", pairs=pairs))
    assert main(["study", str(config), "--out", str(out), "--resume"]) == 0
    trained = [line for line in capsys.readouterr().out.splitlines() if "training" in line]
    assert trained == ["study: training learned__seed5 (2 steps)"], trained
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert {r["seed"] for r in rows if r["arm"] == "learned"} == {"3", "4", "5", "mean"}
    # losing a seed is another study
    config.write_text(SEEDED_STUDY.format(seeds="[4, 5]", pairs=pairs))
    assert main(["study", str(config), "--out", str(out), "--resume"]) == 2
    assert "seeds lost a seed" in capsys.readouterr().err
    config.write_text(SEEDED_STUDY.format(seeds="[4, 4]", pairs=pairs))
    assert main(["study", str(config), "--out", str(tmp_path / "t")]) == 2
    assert "seeds must be distinct" in capsys.readouterr().err
