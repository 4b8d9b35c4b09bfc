"""`rssim generate`: layout, determinism over workers/shards/N/Ray, resume, bad input."""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rssim_testing import ROOT, alive, ray_pids

TINY = ROOT / "tests" / "data" / "tiny_generate.toml"
RSSIM = [sys.executable, "-m", "rssim"]


def gen(out: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    p = subprocess.run(
        [*RSSIM, "generate", str(out), "--config", str(TINY), "--no-progress", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    if check:
        assert p.returncode == 0, p.stderr
    return p


def tree(out: Path) -> dict[str, str]:
    """sha256 of every file, by path relative to OUT."""
    return {
        str(p.relative_to(out)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(out.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory, variant):
    out = tmp_path_factory.mktemp("ref") / "data"
    gen(out, "--sequences", "3", "--gt", "depth,rs_to_gs")
    return out, tree(out)


@pytest.mark.slow
def test_layout_manifest_and_reproducible_scene(reference, tmp_path):
    out, files = reference
    manifest = json.loads((out / "manifest.json").read_text())
    assert [s["name"] for s in manifest["sequences"]] == ["0000", "0001", "0002"]
    for s in manifest["sequences"]:
        seq = out / s["split"]
        names = sorted(p.name for p in (seq / "rolling" / s["name"]).iterdir())
        assert names == ["00000.png", "00001.png", "00002.png"]
        assert [int(n[:-4]) for n in names] == [0, 1, 2]
        assert sorted(p.name for p in (seq / "global" / s["name"]).iterdir()) == names
        r = seq / "rssim" / s["name"]
        for sub in (
            "scene.xml",
            "meta.json",
            "rs_blur/00002.exr",
            "gs_sharp/00000.exr",
            "gt/depth/00001.exr",
            "gt/rs_to_gs/00001.exr",
        ):
            assert (r / sub).is_file(), sub
    assert (out / "motion_histogram.png").is_file()
    assert all(a["licence"] for a in manifest["assets"])
    assert {"CC0", "public domain"} <= {a["licence"] for a in manifest["assets"]}
    # The sequence's own scene.xml reproduces it through `rssim render` with its command.
    s = manifest["sequences"][0]
    r = out / s["split"] / "rssim" / s["name"]
    meta = json.loads((r / "meta.json").read_text())
    assert meta["sampler"] == "multijitter"  # the config's default, through scene.xml
    from rssim.description.scene import load_scene_description

    integrator = load_scene_description(r / "scene.xml").integrator
    render = manifest["config"]["render"]  # the config it was generated with, depths included
    assert (integrator.max_depth, integrator.rr_depth) == (render["max_depth"], render["rr_depth"])
    cmd = meta["command"]
    cmd[cmd.index("--out") + 1] = str(tmp_path / "again")
    cmd[2] = str(r / "scene.xml")
    subprocess.run([*RSSIM, *cmd[1:], "--no-progress"], check=True, capture_output=True, cwd=ROOT)
    for stream in ("rs_blur", "gs_sharp"):
        for k in range(3):
            a = (r / stream / f"{k:05d}.exr").read_bytes()
            assert (tmp_path / "again" / stream / f"{k:05d}.exr").read_bytes() == a


@pytest.mark.slow
def test_shards_union_equals_full_run(reference, tmp_path):
    out, files = reference
    d = tmp_path / "d"
    p = gen(d, "--sequences", "3", "--gt", "depth,rs_to_gs", "--shard", "1/2")
    assert "incomplete" in p.stdout and not (d / "manifest.json").exists()
    gen(d, "--sequences", "3", "--gt", "depth,rs_to_gs", "--shard", "0/2")
    assert tree(d) == files


@pytest.mark.slow
def test_growing_n_keeps_first_sequences(reference, tmp_path):
    out, files = reference
    d = tmp_path / "d"
    gen(d, "--sequences", "2", "--gt", "depth,rs_to_gs")
    first = {
        k: v
        for k, v in tree(d).items()
        if "/0002" not in k and "manifest" not in k and "histogram" not in k
    }
    gen(d, "--sequences", "3", "--gt", "depth,rs_to_gs")
    now = tree(d)
    assert now == files
    assert all(now[k] == v for k, v in first.items())
    # #24 12: fewer sequences than OUT holds would leave 0002 outside the manifest
    p = gen(d, "--sequences", "2", "--gt", "depth,rs_to_gs", check=False)
    err = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(err) == 1 and "0002" in err[0] and "--overwrite" in err[0]
    assert tree(d) == files  # nothing written or removed
    gen(d, "--sequences", "2", "--gt", "depth,rs_to_gs", "--overwrite")
    assert not list(d.glob("*/*/0002"))
    assert len(json.loads((d / "manifest.json").read_text())["sequences"]) == 2
    assert all(tree(d)[k] == v for k, v in first.items())


@pytest.mark.slow
def test_killed_run_resumes_identical_and_two_workers_match_serial(reference, tmp_path):
    """A 2-worker run killed mid-sequence and resumed by 2 workers ends byte-identical to
    the serial reference: resume and the pool in one run (they were two, 92 s)."""
    out, files = reference
    d = tmp_path / "data"
    cmd = [
        *RSSIM,
        "generate",
        str(d),
        "--config",
        str(TINY),
        "--no-progress",
        "--sequences",
        "3",
        "--gt",
        "depth,rs_to_gs",
        "--workers",
        "2",
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 120
    while time.time() < deadline and not list(d.glob("*/rssim/*/.rssim-progress/rs_blur_*.json")):
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the workers too, mid-sequence
    proc.wait()
    assert not (d / "manifest.json").exists()
    assert len(list(d.glob("*/rssim/*/meta.json"))) < 3
    # what a kill inside an atomic write leaves, wherever a sequence writes (CI once
    # killed one mid-texture): the resumed run removes it
    seq = next(
        p.parent for p in d.glob("*/rssim/*/scene.xml") if not (p.parent / "meta.json").exists()
    )
    stem, _, suffix = next((seq / "assets").iterdir()).name.partition(".")
    planted = [
        seq / "assets" / f".{stem}.k1ll3d00.tmp.{suffix}",
        seq / ".scene.k1ll3d00.tmp.xml",
        seq / ".meta.k1ll3d00.tmp.json",
        seq.parent.parent / "rolling" / seq.name / ".00001.k1ll3d00.tmp.png",
    ]
    for p in planted:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"half")
    gen(d, "--sequences", "3", "--gt", "depth,rs_to_gs", "--workers", "2")
    assert tree(d) == files


@pytest.mark.slow
def test_ray_local_two_workers_match_serial(reference, tmp_path):
    pytest.importorskip("ray")
    out, files = reference
    gen(
        tmp_path / "d",
        "--sequences",
        "3",
        "--gt",
        "depth,rs_to_gs",
        "--ray",
        "local",
        "--workers",
        "2",
    )
    assert tree(tmp_path / "d") == files


def test_no_ray_cluster_is_one_line(tmp_path, monkeypatch):
    """#37: a --ray address with no Ray there printed Ray's log lines before rssim's.
    Here, beside the tests that start local Ray clusters: ``--ray auto`` finds any cluster
    running on the machine, so under ``make test`` (files per worker) it must not run while
    another worker's cluster is up, and a subprocess keeps a driver that did connect from
    taking the test worker down with that cluster."""
    pytest.importorskip("ray")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    out = tmp_path / "d"
    p = gen(out, "--sequences", "1", "--ray", "auto", check=False)
    err = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(err) == 1 and "--ray auto: cannot connect" in err[0], err
    assert not out.exists()


def test_python_api(tmp_path, variant):
    from rssim.dataset.config import load_config
    from rssim.dataset.generate import GenerateSettings, generate

    manifest = generate(
        tmp_path / "api",
        GenerateSettings(sequences=1, config=load_config(TINY), gt=()),
        progress=False,
    )
    assert json.loads(manifest.read_text())["sequences"][0]["name"] == "0000"


def test_split_rule_is_stable_and_proportional():
    from rssim.dataset.plan import split_of

    splits = (("train", 50.0), ("valid", 15.0), ("test", 15.0))
    names = [split_of(j, splits) for j in range(800)]
    counts = {s: names.count(s) for s, _ in splits}
    assert abs(counts["train"] - 500) <= 3 and abs(counts["valid"] - 150) <= 3
    for n in (10, 37, 80):  # every prefix stays close to the weights
        assert abs(names[:n].count("train") - n * 50 / 80) <= 2


BAD = [
    (["--sequences", "2", "--size", "64"], "WxH"),
    (["--sequences", "2", "--splits", "train:0,test:1"], "positive"),
    (["--sequences", "2", "--shard", "2/2"], "k/n"),
    (["--sequences", "2", "--shard", "a/b"], "k/n"),
    (["--sequences", "2", "--frames", "0"], ">= 1"),
    (["--sequences", "2", "--ray", "127.0.0.1:1"], "cannot reach"),
    (["--sequences", "0"], ">= 1"),
]


@pytest.mark.parametrize("args,needle", BAD)
def test_bad_cli_input(tmp_path, args, needle):
    out = tmp_path / "d"
    p = subprocess.run(
        [*RSSIM, "generate", str(out), "--no-progress", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and needle in p.stderr, p.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[render]\nframez = 3\n", "unknown key 'framez'"),
        ("[objects]\nvehicle_speed = [-1, 3]\n", "negative"),
        ("[objects]\nvehicle_speed = [5, 3]\n", "low 5"),
        ("[render]\nframes = 0\n", "frames must be in [1, 100000]"),
        ("[render]\nrr_depth = 0\n", "rr_depth must be in [1, 1024]"),
        (
            '[render]\nobject_motion = "sometimes"\n',
            "object_motion must be one of auto, exact, slices",
        ),
        ("[camera.rs]\nread_noise = -1\n", "read_noise"),
        ("[camera.rs]\nfull_well = 0\n", "full_well"),
        ("[camera.gs]\ncfa = 'XYZW'\n", "unknown cfa"),
        ("[ego]\nmodes = {flying = 1}\n", "unknown mode"),
        ("[render]\nlens_k1 = [-0.4, 0]\n", "folds the image"),
        ("[render]\nlens_k1 = [0.1, -0.1]\n", "low <= high"),
        ("[lighting]\nnight_probability = 2\n", "night_probability"),
        ("[lighting]\nflicker_depth = [0.5, 1.5]\n", "flicker_depth"),
        ("[lighting]\nhdri_probability = 0.5\n", "needs hdri_files"),
        (
            "[lighting]\nhdri_probability = 1\nhdri_files = ['no/such/sky.exr']\n",
            "no/such/sky.exr is not an .exr or .hdr file",
        ),
    ],
)
def test_bad_config(tmp_path, text, needle):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    out = tmp_path / "d"
    p = subprocess.run(
        [*RSSIM, "generate", str(out), "--sequences", "1", "--config", str(cfg), "--no-progress"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 2 and needle in p.stderr and str(cfg) in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.slow
def test_other_dataset_refused_unless_overwrite(reference, tmp_path):
    d = tmp_path / "d"
    gen(d, "--sequences", "1", "--gt", "none")
    p = gen(d, "--sequences", "1", "--gt", "none", "--seed", "5", check=False)
    assert p.returncode == 2 and "--overwrite" in p.stderr
    gen(d, "--sequences", "1", "--gt", "none", "--seed", "5", "--overwrite")
    assert json.loads((d / "manifest.json").read_text())["seed"] == 5


@pytest.mark.parametrize(
    "text,needle",
    [
        # #37: read as true / as 1, or failing 30-40 s into rendering with files left
        ('[camera.rs]\nshot_noise = "no"\n', "shot_noise: expected true or false"),
        ("[camera.rs]\nbinning = true\n", "binning: expected an integer"),
        ("[camera.gs]\nsaturation = true\n", "saturation: expected a number"),
        ("[camera.gs]\nmisalign_px = 5\n", "misalign_px: expected a list of 2"),
        ("[camera]\nrandom = 5\n", "random must be a table"),
        ("[camera.random]\ngain = [0, 0]\n", "gain must be positive"),
        ("[camera.random]\npsf_px = [0, 100]\n", "psf_px must be in [0, 5]"),
        # #37: unbounded work, and errors only after the assets were written
        ("[scenery]\ntrees = [100000000, 100000000]\n", "trees: at most 200 a street"),
        ("[objects]\nvehicles = [1000000, 1000000]\n", "vehicles: at most 200 a street"),
        ("[render]\nrr_depth = 99999999999999999999\n", "rr_depth must be in [1, 1024]"),
        ("[render]\nwidth = 4\n", "width must be in [16, 16384]"),
    ],
)
def test_bad_generator_config_is_refused_when_read(tmp_path, text, needle):
    """In-process (the command's path is `test_bad_config`): the config reader refuses
    these before generation starts."""
    from rssim.dataset.config import load_config
    from rssim.errors import RssimError

    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    with pytest.raises(RssimError, match=re.escape(needle)) as e:
        load_config(cfg)
    assert "\n" not in str(e.value)


def test_unwritable_out_and_full_disk(tmp_path, variant, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = gen(blocker / "d", "--sequences", "1", check=False)
    assert (
        p.returncode == 2 and "cannot write" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    )

    # A full disk while developing the PNGs: a clear error, and the sequence is not complete.
    import errno

    import rssim.io
    from rssim.dataset.config import load_config
    from rssim.dataset.generate import GenerateSettings, generate
    from rssim.errors import RssimError

    real = rssim.io.os.replace

    def full(src, dst):
        if str(dst).endswith(".png") and "/rolling/" in str(dst):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(rssim.io.os, "replace", full)
    with pytest.raises(RssimError, match="No space left"):
        generate(
            tmp_path / "full",
            GenerateSettings(sequences=1, config=load_config(TINY), gt=()),
            progress=False,
        )
    assert not list((tmp_path / "full").glob("*/rssim/*/meta.json"))
    assert not (tmp_path / "full" / "manifest.json").exists()


@pytest.mark.slow
def test_lens_drawn_per_sequence_and_preview(tmp_path, variant):
    """A lens range draws one (k1, k2) per sequence, used by the sensor and recorded in
    meta.json; --preview writes each sequence's contact sheet and GIF."""
    from PIL import Image

    cfg = tmp_path / "lens.toml"
    cfg.write_text(
        TINY.read_text().replace(
            "[render]\n", "[render]\nlens_k1 = [-0.1, -0.05]\nlens_k2 = [0, 0.02]\n"
        )
    )
    out = tmp_path / "d"
    p = subprocess.run(
        [
            *RSSIM,
            "generate",
            str(out),
            "--sequences",
            "1",
            "--config",
            str(cfg),
            "--no-progress",
            "--gt",
            "rs_to_gs",
            "--preview",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stderr
    seq = next(out.glob("*/rssim/0000"))
    meta = json.loads((seq / "meta.json").read_text())
    ego = meta["generator"]["scene"]["ego"]
    assert -0.1 <= meta["distortion"]["k1"] <= -0.05 and 0 <= meta["distortion"]["k2"] <= 0.02
    assert meta["distortion"] == {"k1": ego["lens_k1"], "k2": ego["lens_k2"]}
    assert Image.open(seq / "preview.png").size == (
        48 * 4,
        18 + 3 * 32,
    )  # rolling, global, diff, rs_to_gs
    assert Image.open(seq / "preview.gif").n_frames == 3


def test_night_streets_have_flickering_lamps(tmp_path):
    """night_probability 1: a dim sky and one flickering area light per lamp pole, on the
    drawn mains (flicker at twice it), recorded in the scene summary (scene only: the
    flicker physics is tests/test_flicker.py)."""
    from rssim.dataset.config import load_config
    from rssim.dataset.procedural.street import build_street

    cfg = tmp_path / "night.toml"
    cfg.write_text(
        TINY.read_text() + "[lighting]\nnight_probability = 1.0\nmains_frequency = [50]\n"
    )
    scene = build_street(load_config(cfg), 7)
    light = scene.summary["lighting"]
    assert light["kind"] == "night" and light["flicker_hz"] == 100 and light["lamps"] >= 1
    assert scene.xml.count('type="flicker"') == light["lamps"]
    assert '<float name="frequency" value="100"/>' in scene.xml
    day = build_street(load_config(TINY), 7)  # the night draws leave the street itself alone
    assert day.summary["ego"] == scene.summary["ego"] and day.summary["lighting"]["kind"] != "night"


def test_hdri_sky_is_copied_turned_and_lights_the_street_linearly(tmp_path, variant):
    """hdri_probability 1: the configured sky file (copied byte for byte into assets/)
    replaces the drawn daylight, the street's own draws stay as they were, and the render
    is linear in the sky's scale (all daylight comes from it)."""
    import dataclasses

    import numpy as np

    from rssim.backend.renderer import Renderer
    from rssim.dataset.config import load_config
    from rssim.dataset.procedural.street import build_street, write_street
    from rssim.description.scene import load_scene_description
    from rssim.io import write_exr

    sky = tmp_path / "skies" / "grey.exr"
    sky.parent.mkdir()
    write_exr(sky, np.linspace(0.2, 1.5, 8 * 16 * 3, dtype=np.float32).reshape(8, 16, 3))
    cfg = tmp_path / "hdri.toml"
    cfg.write_text(
        TINY.read_text() + f"[lighting]\nhdri_probability = 1.0\nhdri_files = ['{sky.parent}']\n"
    )
    scene = build_street(load_config(cfg), 7)
    light = scene.summary["lighting"]
    assert light["kind"] == "hdri" and light["file"] == "grey.exr"
    assert 'type="envmap"' in scene.xml and 'type="sunsky"' not in scene.xml
    assert build_street(load_config(TINY), 7).summary["ego"] == scene.summary["ego"]
    images = []
    for scale in (1.0, 2.0):
        xml = scene.xml.replace('name="scale" value="1.0000"', f'name="scale" value="{scale}"')
        path = write_street(dataclasses.replace(scene, xml=xml), tmp_path / str(scale))
        assert (path.parent / "assets" / "sky.exr").read_bytes() == sky.read_bytes()
        images.append(Renderer(load_scene_description(path, {})).render("gs_sharp", 1, 4, 5).image)
    assert images[0].mean() > 0.01
    np.testing.assert_allclose(images[1], 2 * images[0], rtol=1e-4, atol=1e-6)


def test_night_street_rs_frame_bands_at_the_flicker_frequency(tmp_path, variant):
    """The same night street rendered with its lamps flickering and steady (same seed):
    the RS frame's row ratio oscillates at f * line_time cycles per line."""
    import dataclasses
    import re

    from rssim.backend.renderer import Renderer
    from rssim.dataset.config import load_config
    from rssim.dataset.procedural.street import build_street, write_street
    from rssim.description.scene import load_scene_description

    cfg = tmp_path / "night.toml"
    cfg.write_text(
        TINY.read_text()
        .replace("[render]\n", "[render]\nreadout_time = 0.03\nexposure_time = 0.004\n")
        .replace("width = 48\nheight = 32", "width = 64\nheight = 64")
        + "[lighting]\nnight_probability = 1.0\nmains_frequency = [60]\nflicker_depth = [0.8, 0.8]\n"
    )
    scene = build_street(load_config(cfg), 3)
    rows = {}
    for name, xml in (
        ("flicker", scene.xml),
        ("steady", re.sub(r'name="depth" value="[0-9.]+"', 'name="depth" value="0"', scene.xml)),
    ):
        path = write_street(dataclasses.replace(scene, xml=xml), tmp_path / name)
        r = Renderer(load_scene_description(path, {}))
        rows[name] = r.render("rs_blur", 1, 8, 5).image.sum((1, 2))
    ratio = rows["flicker"] / rows["steady"]
    spectrum = np.abs(np.fft.rfft(ratio - ratio.mean()))
    cycles = 120 * r.desc.sensor.timing.line_time * len(ratio)  # 120 Hz over the 64 lines: 3.6
    assert np.ptp(ratio) > 0.3 and abs(int(np.argmax(spectrum)) - cycles) <= 1, (ratio, cycles)


# Ray's tests stay in this file: pytest-xdist (--dist loadfile) keeps a file on one
# worker, and the next test counts every Ray task on the machine.
@pytest.mark.slow
def test_ray_tasks_exit_when_the_driver_is_killed(variant, tmp_path):
    pytest.importorskip("ray")
    before, agents = ray_pids(), ray_pids(b"ray::")
    driver = subprocess.Popen(
        [
            *RSSIM,
            "generate",
            str(tmp_path / "d"),
            "--config",
            str(TINY),
            "--no-progress",
            "--sequences",
            "6",
            "--ray",
            "local",
            "--workers",
            "2",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline, tasks = time.time() + 90, set()
    while time.time() < deadline and len(tasks) < 2:
        time.sleep(0.5)
        tasks = ray_pids() - before
    assert tasks, "no Ray task started"
    driver.kill()
    driver.wait()
    deadline = time.time() + 20
    while time.time() < deadline and any(alive(p) for p in tasks):
        time.sleep(0.5)
    left = [p for p in tasks if alive(p)]
    for pid in ray_pids(b"ray::") - agents:  # Ray's own agents outlive a killed local head
        os.kill(pid, signal.SIGKILL)
    assert not left


def test_stage_times_are_reported_per_sequence(variant, tmp_path):
    """rssim.wall_time (benchmarks/generate_throughput.py's breakdown): with RSSIM_STAGES set,
    every sequence appends one JSON line of seconds per stage, each of them spent."""
    import os

    log = tmp_path / "stages.jsonl"
    p = subprocess.run(
        [*RSSIM, "generate", str(tmp_path / "d"), "--config", str(TINY), "--no-progress"]
        + ["--sequences", "2", "--frames", "1"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, "RSSIM_STAGES": str(log)},
    )
    assert p.returncode == 0, p.stderr
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert sorted(line["label"] for line in lines) == ["0000", "0001"]
    for line in lines:
        spent = line["seconds"]
        expected = {"street", "scene_load", "trace", "kernel", "denoise", "camera", "write"}
        assert expected <= set(spent) and all(v > 0 for v in spent.values()), spent


def test_the_machine_chooses_workers_and_threads_without_the_flags(tmp_path, monkeypatch):
    """#36 item 4: one worker per core, no more than the sequences of the shard or than
    the memory holds; --workers and --threads still decide when given."""
    from rssim.cli import build_parser
    from rssim.commands import generate as command
    from rssim.dataset import runners

    monkeypatch.setattr(runners, "cores", lambda: 4)
    base = ["generate", str(tmp_path / "d"), "--config", str(TINY)]

    def chosen(*flags):
        s = command.settings_of(build_parser().parse_args([*base, *flags]))
        return s.workers, s.threads

    assert chosen("--sequences", "9") == (4, 1)
    assert chosen("--sequences", "2") == (2, 2)  # no idle workers
    assert chosen("--sequences", "9", "--shard", "0/8") == (2, 2)  # sequences 0 and 8
    assert chosen("--sequences", "9", "--max-memory", "2.5") == (2, 2)  # two fit (1 GiB each)
    assert chosen("--sequences", "9", "--workers", "3") == (3, None)
    assert chosen("--sequences", "9", "--threads", "2") == (4, 2)
