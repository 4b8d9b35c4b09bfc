"""Reliability under hostile input, concurrency and kills (issue #14), through the CLIs.

Every bad input gets one line, exit status 2 and nothing written; two processes never
share an output folder; a killed run resumes to the same bytes; workers die with their
parent; memory is refused from the estimate before anything is allocated.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rssim.cli import main
from rssim_testing import ROOT, alive, children, one_line_error

RSSIM = [sys.executable, "-m", "rssim"]
STATIC = ROOT / "scenes" / "analytic" / "static_textured.xml"
TINY = ROOT / "tests" / "data" / "tiny_generate.toml"

BASE = """<scene version="3.0.0">
  <default name="w" value="16"/>
  <sensor type="rolling_shutter">
    <float name="fov" value="40"/>
    <float name="exposure_time" value="0.01"/>
    <transform name="to_world"><lookat origin="0, 0, -3" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="1"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$w"/><integer name="height" value="12"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
  <shape type="sphere" id="ball">
    <float name="radius" value="0.5"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.5, 0.5"/></bsdf>
    <animation name="to_world">
      <transform time="0"><translate x="0"/></transform>
      <transform time="1"><rotate y="1" angle="10"/><translate x="1"/></transform>
    </animation>
  </shape>
</scene>
"""


HOSTILE = [
    (
        '<float name="fov" value="40"/>',
        '<float name="fov" value="nan"/>',
        ["not a finite number", "fov"],
    ),
    (
        '<float name="exposure_time" value="0.01"/>',
        '<float name="exposure_time" value="inf"/>',
        ["not a finite"],
    ),
    ('<transform time="1">', '<transform time="nan">', ["<transform", "not a finite"]),
    ('<translate x="1"/>', '<translate x="-inf"/>', ["<translate", "not a finite"]),
    ('<rotate y="1" angle="10"/>', '<rotate y="1" angle="NaN"/>', ["<rotate", "angle"]),
    (
        '<translate x="0"/>',
        '<matrix value="1 0 0 0 0 1 0 0 0 0 1 nan 0 0 0 1"/>',
        ["<matrix", "not a finite"],
    ),
    ('origin="0, 0, -3"', 'origin="0, nan, -3"', ["<lookat", "origin"]),
    (
        '<float name="radius" value="0.5"/>',
        '<float name="radius" value="1e999"/>',
        ['name="radius"'],
    ),
    ('value="0.5, 0.5, 0.5"', 'value="nan, 0.5, 0.5"', ["<rgb", "not a finite"]),
    (
        '<integer name="sample_count" value="1"/>',
        '<integer name="sample_count" value="0"/>',
        ["sample_count must be >= 1"],
    ),
    (
        'value="$w"/><integer name="height" value="12"/>',
        'value="100000"/><integer name="height" value="100000"/>',
        ["100000x100000 film", "GiB", "--max-memory"],
    ),
    (  # #24 2: the aov integrator's channels would be dropped without a word
        '<emitter type="constant">',
        '<integrator type="aov"><string name="aovs" value="dd.y:depth"/>'
        '<integrator type="path"/></integrator><emitter type="constant">',
        ["<integrator", "aov integrator's channels (dd.y:depth)", "--gt"],
    ),
]


@pytest.mark.parametrize("old, new, words", HOSTILE)
def test_hostile_scene_fragments(variant, tmp_path, capsys, old, new, words):
    assert old in BASE
    scene = tmp_path / "s.xml"
    scene.write_text(BASE.replace(old, new, 1))
    out = tmp_path / "out"
    one_line_error(
        capsys, ["render", str(scene), "--out", str(out), "--no-progress"], "s.xml", *words, out=out
    )


@pytest.mark.parametrize(
    "define, words", [("w=nan", ["<integer", "not a finite"]), ("w=inf", ["not a finite"])]
)
def test_hostile_defines(variant, tmp_path, capsys, define, words):
    scene = tmp_path / "s.xml"
    scene.write_text(BASE)
    out = tmp_path / "out"
    one_line_error(
        capsys,
        ["render", str(scene), "--out", str(out), "-D", define, "--no-progress"],
        *words,
        out=out,
    )


@pytest.mark.parametrize(
    "extra, words",
    [
        (["-D", "w=16", "--spp", "5000000000"], ["--spp must be in [1, 1048576]"]),
        (["--start-frame", "99999999999999999"], ["float32 times", "nearer t = 0"]),
        (["--variant", "cuda_ad_rgb"], ["not available here"]),
    ],
)
def test_hostile_cli_values(variant, tmp_path, capsys, extra, words):
    """Issue #24 item 3: each was a traceback or a silent zero-length window; nothing is
    written (no .rssim-job.json either)."""
    import drjit as dr

    if "cuda_ad_rgb" in extra and dr.has_backend(dr.JitBackend.CUDA):
        pytest.skip("this machine has CUDA")
    scene = tmp_path / "s.xml"
    scene.write_text(BASE)
    out = tmp_path / "out"
    err = one_line_error(
        capsys, ["render", str(scene), "--out", str(out), "--no-progress", *extra], *words, out=out
    )
    assert "cuda_ad_rgb" not in err.partition("choose from")[2]


def test_values_that_overflow_float32_are_refused(variant, tmp_path, capsys):
    """Issue #24 item 3.2: 1e39 is finite in Python and infinite in Mitsuba's float32."""
    scene = tmp_path / "s.xml"
    scene.write_text(
        BASE.replace('<translate x="1"/>', '<translate x="$far"/>').replace(
            '<default name="w" value="16"/>',
            '<default name="w" value="16"/><default name="far" value="1"/>',
        )
    )
    out = tmp_path / "out"
    one_line_error(
        capsys,
        ["render", str(scene), "--out", str(out), "-D", "far=1e39", "--no-progress"],
        "<translate",
        "not a finite number in float32",
        out=out,
    )


def test_ctrl_c_is_one_line_and_the_run_resumes(variant, tmp_path, capsys, monkeypatch):
    """Issue #24 item 11: Ctrl-C printed a KeyboardInterrupt traceback."""
    import rssim.render_job

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rssim.render_job, "render_scene", interrupted)
    scene = tmp_path / "s.xml"
    scene.write_text(BASE)
    assert main(["render", str(scene), "--out", str(tmp_path / "o"), "--no-progress"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "interrupted" in err[0] and "resume" in err[0], err


def test_memory_refused_from_the_estimate(variant, tmp_path, capsys):
    """No allocation happens: the 149 GiB film is refused before Mitsuba sees it, and
    --max-memory states the limit."""
    scene = tmp_path / "s.xml"
    scene.write_text(BASE)
    out = tmp_path / "out"
    t0 = time.time()
    one_line_error(
        capsys,
        [
            "render",
            str(scene),
            "--out",
            str(out),
            "-D",
            "w=4000",
            "--no-progress",
            "--max-memory",
            "0.25",
        ],
        "4000x12 film",
        "GiB",
        "--max-memory 0.25",
        out=out,
    )
    assert time.time() - t0 < 5
    one_line_error(
        capsys, ["generate", str(out), "--sequences", "1", "--size", "12000x12000"], "GiB", out=out
    )
    one_line_error(
        capsys,
        [
            "synth-rowcopy",
            str(out),
            "--sequences",
            "1",
            "--config",
            str(TINY),
            "--rowcopy-fps",
            "1e9",
        ],
        "GiB",
        out=out,
    )


def test_non_utf8_out_path(variant, tmp_path, capsys):
    bad = Path(os.fsdecode(bytes(tmp_path) + b"/\xff\xfe"))
    one_line_error(
        capsys, ["render", str(STATIC), "--out", str(bad), "--no-progress"], "not valid UTF-8"
    )
    assert not os.path.exists(bad)


def test_full_disk_while_writing_an_exr(variant, tmp_path, capsys, monkeypatch):
    """ENOSPC injected into OpenEXR's writer: one line, and no half image left."""
    import OpenEXR

    real = OpenEXR.File.write

    def full(self, name):
        raise RuntimeError(f'Cannot write image file "{name}". No space left on device')

    monkeypatch.setattr(OpenEXR.File, "write", full)
    out = tmp_path / "out"
    one_line_error(
        capsys,
        [
            "render",
            str(STATIC),
            "--out",
            str(out),
            "--spp",
            "1",
            "--no-progress",
            "-D",
            "width=16",
            "-D",
            "height=12",
        ],
        "cannot write",
        "No space left",
    )
    monkeypatch.setattr(OpenEXR.File, "write", real)
    assert (
        not list(out.rglob("*.exr"))
        and not list(out.rglob("*.tmp*"))
        and not (out / "meta.json").exists()
    )


# --------------------------------------------------------------------------- one writer per folder
def _render_cmd(out, *extra):
    return [
        *RSSIM,
        "render",
        str(STATIC),
        "--out",
        str(out),
        "-D",
        "width=96",
        "-D",
        "height=64",
        "--no-progress",
        *extra,
    ]


#: holds FOLDER's lock as any rssim job does, says "locked" on stdout, then waits for stdin
HOLD_LOCK = """
import sys
from pathlib import Path
from folderlock import FolderLock
with FolderLock(Path(sys.argv[1])):
    print("locked", flush=True)
    sys.stdin.read()
"""


@pytest.mark.slow
def test_two_renders_never_share_a_folder(variant, tmp_path):
    """A pipe handshake, not a race: the holder says it holds the lock and keeps it until
    told; a render meanwhile gets one line naming it; once the holder is killed its stale
    lock is taken over."""
    out = tmp_path / "o"
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_LOCK, str(out)],
        cwd=ROOT,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        second = subprocess.run(
            _render_cmd(out, "--spp", "1", "--frames", "1", "--seed", "2"),
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        assert second.returncode == 2, second.stderr
        assert f"pid {holder.pid}" in second.stderr and len(second.stderr.strip().splitlines()) == 1
        assert not (out / "meta.json").exists() and (out / ".rssim-lock").exists()
    finally:
        holder.kill()  # SIGKILL: its lock stays behind, naming a dead process
        holder.wait()
    ok = subprocess.run(
        _render_cmd(out, "--spp", "1", "--frames", "1", "--seed", "2"),
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert (
        json.loads((out / "meta.json").read_text())["seed"] == 2
        and not (out / ".rssim-lock").exists()
    )


def test_other_job_in_a_used_folder_needs_overwrite_which_clears_it(variant, tmp_path, capsys):
    out = tmp_path / "o"
    args = [
        "render",
        str(STATIC),
        "--out",
        str(out),
        "--spp",
        "1",
        "--no-progress",
        "-D",
        "width=16",
        "-D",
        "height=12",
    ]
    assert main([*args, "--frames", "3"]) == 0
    capsys.readouterr()
    one_line_error(
        capsys, [*args, "--frames", "1", "--seed", "2"], "holds another render job", "--overwrite"
    )
    assert (out / "rs_blur" / "00002.exr").is_file()  # refused: nothing touched
    # a user's files among rssim's (#37: --overwrite deleted rs_blur/mine.txt)
    (out / "rs_blur" / "mine.txt").write_text("mine")
    (out / "gs_sharp" / "notes").mkdir()
    (out / "gs_sharp" / "notes" / "00001.exr").write_text("a file of the user's folder")
    assert main([*args, "--frames", "1", "--seed", "2", "--overwrite"]) == 0
    names = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert not [n for n in names if ("00001" in n or "00002" in n) and "notes" not in n], names
    assert json.loads((out / "meta.json").read_text())["frames"] == [0]
    assert (out / "rs_blur" / "mine.txt").read_text() == "mine"
    assert (out / "gs_sharp" / "notes" / "00001.exr").is_file()


def test_resume_is_byte_identical_including_warnings(variant, tmp_path):
    """Frame 0 warns (its windows leave the camera's keyframe span); a run killed after
    frame 0 and resumed must still list that warning in meta.json."""
    edge = ROOT / "scenes" / "analytic" / "edge.xml"
    common = ["--frames", "3", "--spp", "1", "--no-progress", "-D", "width=16", "-D", "height=12"]
    full, part = tmp_path / "full", tmp_path / "part"
    assert main(["render", str(edge), "--out", str(full), *common]) == 0
    assert main(["render", str(edge), "--out", str(part), *common]) == 0
    for p in [
        part / "meta.json",
        *part.glob(".rssim-progress/*_00001.json"),
        *part.glob(".rssim-progress/*_00002.json"),
    ]:
        p.unlink()  # killed in frame 1: frame 0 is kept, its warning is not re-said by rendering
    assert main(["render", str(edge), "--out", str(part), *common]) == 0
    a, b = (json.loads((d / "meta.json").read_text()) for d in (full, part))
    assert any("keyframe span" in w for w in a["warnings"])
    for m in (a, b):
        m.pop("command")
    assert a == b


# --------------------------------------------------------------------------- generate
def _generate(out, *args, cfg=TINY):
    return subprocess.run(
        [*RSSIM, "generate", str(out), "--config", str(cfg), "--no-progress", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )


@pytest.mark.parametrize(
    "text, words",
    [
        (
            "[render]\nexposure_time = 0.1\n",
            ["exposure_time 0.1 s is longer than the frame period"],
        ),
        ("[render]\nreadout_time = 0.2\n", ["readout of 32 lines"]),
        ("[render]\nframe_rate = inf\n", ["finite"]),
    ],
)
def test_generate_validates_everything_before_writing(variant, tmp_path, text, words):
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY.read_text().replace("[render]\n", text, 1))
    out = tmp_path / "d"
    p = _generate(out, "--sequences", "1", cfg=cfg)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert all(w in p.stderr for w in words) and "--rowcopy-fps" not in p.stderr, p.stderr
    assert not out.exists()


@pytest.mark.slow
def test_json_nan_ranges_and_overwrite_keeps_data_on_bad_config(variant, tmp_path):
    out = tmp_path / "d"
    assert _generate(out, "--sequences", "1", "--gt", "none").returncode == 0
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    nan = tmp_path / "nan.json"
    nan.write_text('{"objects": {"vehicle_speed": [NaN, 3]}}')
    p = _generate(out, "--sequences", "1", "--overwrite", cfg=nan)
    assert p.returncode == 2 and "finite" in p.stderr and str(nan) in p.stderr, p.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.read_text().replace("[render]\n", "[render]\nexposure_time = 0.1\n", 1))
    p = _generate(out, "--sequences", "1", "--overwrite", cfg=bad)
    assert p.returncode == 2, p.stderr
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before  # nothing deleted


def test_workers_exit_when_the_parent_is_killed(variant, tmp_path):
    out = tmp_path / "d"
    parent = subprocess.Popen(
        [
            *RSSIM,
            "generate",
            str(out),
            "--config",
            str(TINY),
            "--no-progress",
            "--sequences",
            "6",
            "--workers",
            "2",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline, workers = time.time() + 60, []
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = [c for c in children(parent.pid) if alive(c)]
    # a file handshake: both workers hold a sequence folder's lock, so both are mid-sequence
    while time.time() < deadline and len(list(out.glob("*/rssim/*/.rssim-lock"))) < 2:
        time.sleep(0.05)
    workers = [c for c in children(parent.pid) if alive(c)]
    assert len(workers) >= 2 and len(list(out.glob("*/rssim/*/.rssim-lock"))) >= 2, workers
    parent.kill()  # SIGKILL: no cleanup code of the parent runs
    parent.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(alive(w) for w in workers):
        time.sleep(0.2)
    assert not [w for w in workers if alive(w)]


@pytest.mark.slow
def test_stats_on_damaged_datasets(variant, tmp_path, capsys):
    out = tmp_path / "d"
    assert _generate(out, "--sequences", "1", "--gt", "none", "--frames", "1").returncode == 0
    png = next(out.glob("*/rolling/0000/00000.png"))
    good = png.read_bytes()
    png.write_bytes(good[: len(good) // 2])
    one_line_error(capsys, ["stats", str(out)], "00000.png", "not a readable image")
    png.write_bytes(good)
    meta = next(out.glob("*/rssim/0000/meta.json"))
    meta.write_text(meta.read_text()[:100])
    one_line_error(capsys, ["stats", str(out)], "meta.json", "not a valid")
    meta.write_text(json.dumps({"frames": [0], "timing": {}}))
    one_line_error(
        capsys, ["stats", str(out)], "meta.json", "not a meta.json written by rssim generate"
    )


def test_scene_sample_count_is_the_default_spp(variant, tmp_path):
    scene = tmp_path / "s.xml"
    scene.write_text(BASE.replace('value="$w"', 'value="8"'))
    assert main(["render", str(scene), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    assert json.loads((tmp_path / "o" / "meta.json").read_text())["spp"]["rs_blur"] == 1


def test_a_writer_that_lost_its_lock_renames_nothing_and_names_the_holder(tmp_path):
    """#24 3.1: a job stopped (SIGSTOP) past the stale timeout and continued after another
    writer took the folder over must not write its frame: every rename checks the lock."""
    import json

    from folderlock import LOCK_NAME, FolderLock
    from rssim.errors import RssimError
    from rssim.io import write_json

    folder = tmp_path / "c"
    with FolderLock(folder, error=RssimError):
        write_json(folder / "meta.json", {"seed": 1})
        thief = {"host": "elsewhere", "pid": 4242, "token": "theirs", "heartbeat": 0}
        thief["stale_after_s"] = 30  # #37: the message said 120 s whatever the threshold
        (folder / LOCK_NAME).write_text(json.dumps(thief))  # what a take-over leaves
        with pytest.raises(RssimError, match="lost its lock to pid 4242 on elsewhere") as e:
            write_json(folder / "meta.json", {"seed": 2})
        assert "older than 30 s" in str(e.value)
        assert json.loads((folder / "meta.json").read_text()) == {"seed": 1}
        assert not list(folder.glob(".meta.*"))  # no temp file left either
    other = tmp_path / "d"
    with FolderLock(other, error=RssimError):
        (other / LOCK_NAME).unlink()  # the new holder finished and released it
        with pytest.raises(RssimError, match="its lock file was removed"):
            write_json(other / "sub" / "x.json", {})
    write_json(tmp_path / "free.json", {})  # outside any held folder: no check


def test_a_replaced_sampler_is_a_note_in_meta_json(variant, tmp_path, capsys):
    """#24 2: a sampler rssim does not take becomes multijitter, and says so."""
    import json

    scene = tmp_path / "s.xml"
    scene.write_text(BASE.replace('<sampler type="independent">', '<sampler type="ldsampler">'))
    out = tmp_path / "out"
    assert (
        main(
            [
                "render",
                str(scene),
                "--out",
                str(out),
                "--no-progress",
                "--frames",
                "1",
                "--denoise",
                "none",
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    notes = [w for w in json.loads((out / "meta.json").read_text())["warnings"] if "ldsampler" in w]
    assert len(notes) == 1 and "replaced by multijitter" in notes[0] and "s.xml" in notes[0]
    assert "ldsampler" in err


def test_mitsuba_errors_name_the_users_file_and_line(variant, tmp_path, capsys):
    """#24 2: Mitsuba's parser reports lines of the XML rssim hands it (comments dropped,
    includes inlined, the sensor rewritten); the error names the user's line instead."""
    text = BASE.replace(
        '<emitter type="constant">',
        "<!-- a comment\n     of three\n     lines -->\n"
        '  <shape type="sphere"><bsdf type="diffuse"/></shape>\n'
        '  <shape type="cube">\n    <bsdf type="nosuchbsdf"/>\n  </shape>\n'
        '  <emitter type="constant">',
    )
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if "nosuchbsdf" in ln)
    scene = tmp_path / "s.xml"
    scene.write_text(text)
    out = tmp_path / "out"
    err = one_line_error(
        capsys,
        ["render", str(scene), "--out", str(out), "--no-progress"],
        f"s.xml:{line}: Mitsuba rejected the scene",
        "nosuchbsdf",
        out=out,
    )
    assert "At string" not in err


def test_one_render_thread_loads_exr_assets(variant, tmp_path):
    """Mitsuba reads EXRs through drjit's pool: with one thread (``--threads 1``, two
    workers on two cores) loading an EXR environment map used to wait forever."""
    import numpy as np

    from rssim.io import write_exr

    write_exr(tmp_path / "sky.exr", np.full((8, 16, 3), 0.5, np.float32))
    scene = tmp_path / "s.xml"
    scene.write_text(
        BASE.replace(
            '<emitter type="constant"><rgb name="radiance" value="1"/></emitter>',
            '<emitter type="envmap"><string name="filename" value="sky.exr"/></emitter>',
        )
    )
    code = (
        "import sys, drjit as dr; from rssim.variant import select_variant; select_variant(); "
        "dr.set_thread_count(1); from rssim.cli import main; "
        f"sys.exit(main(['render', {str(scene)!r}, '--out', {str(tmp_path / 'o')!r}, "
        "'--no-progress', '--frames', '1', '--denoise', 'none']))"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT
    )
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "o" / "rs_blur" / "00000.exr").is_file()


def test_a_killed_writes_temp_file_is_named_and_only_rssims_are_removed(tmp_path):
    """The temp name `atomic_path` makes maps back to its target; the sweep a resumed job
    runs removes those of the names it writes and leaves every other file alone."""
    from rssim.io import atomic_path, remove_stale_temps
    from rssim.layout import atomic_temp_of, written_by_rssim

    with atomic_path(tmp_path / "named" / "facade_1.png") as tmp:
        assert atomic_temp_of(tmp.name) == "facade_1.png"
    with atomic_path(tmp_path / "named" / ".rssim-job.json") as tmp:
        assert atomic_temp_of(tmp.name) == ".rssim-job.json"
    assert atomic_temp_of("facade_1.png") is None and atomic_temp_of(".hidden") is None
    assert written_by_rssim(".00007.k1ll3d00.tmp.exr") and written_by_rssim("00007.png")
    assert not written_by_rssim(".facade_1.k1ll3d00.tmp.png")
    folder = tmp_path / "sequence"
    folder.mkdir()
    stale = [".facade_1.k1ll3d00.tmp.png", ".meta.k1ll3d00.tmp.json"]
    kept = [".notes.k1ll3d00.tmp.txt", "facade_1.png", "notes.txt"]
    for name in stale + kept:
        (folder / name).write_text("x")
    remove_stale_temps(folder, ["facade_1.png", "meta.json"])
    remove_stale_temps(tmp_path / "absent", ["meta.json"])  # no folder yet: nothing to do
    assert sorted(p.name for p in folder.iterdir()) == sorted(kept)
