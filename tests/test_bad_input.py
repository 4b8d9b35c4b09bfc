"""Bad input: one line naming the file/element/value, exit code 2, nothing written."""

import pytest

from rssim.cli import main
from rssim_testing import EDGE

GOOD = EDGE.read_text()


def scene_with(tmp_path, old, new):
    assert old in GOOD
    (tmp_path / "edge.png").write_bytes((EDGE.parent / "edge.png").read_bytes())
    p = tmp_path / "bad.xml"
    p.write_text(GOOD.replace(old, new, 1))
    return p


def expect_error(capsys, tmp_path, argv, *words):
    out = tmp_path / "out"
    try:
        rc = main([*argv, "--out", str(out), "--no-progress"] if argv[0] == "render" else argv)
    except SystemExit as e:  # argparse reports CLI errors by exiting
        rc = e.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]
    assert not out.exists()
    return err[0]


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("<integrator", "<<integrator", ["bad.xml:", "malformed XML"]),
        (
            '<shape type="rectangle" id="plane">',
            '<shape type="nosuch"/><shape type="rectangle" id="plane">',
            ["bad.xml", "nosuch"],
        ),
        (
            'value="edge.png"',
            'value="missing.png"',
            ["bad.xml:", '<texture type="bitmap"', "missing.png"],
        ),
        (
            '<float name="line_time" value="$line_time"/>',
            '<float name="line_time" value="$line_time"/><float name="readout_time" value="0.01"/>',
            ["bad.xml", "<sensor", "not both"],
        ),
        (
            '<float name="fov" value="$fov"/>',
            '<float name="fov" value="wide"/>',
            ["bad.xml:", '<float name="fov">', "'wide'"],
        ),
        (
            '<transform time="$t1">\n        <lookat',
            '<transform time="$t1">\n        <shear/><lookat',
            ["bad.xml:", "<shear>"],
        ),
        (
            '<integer name="max_depth" value="1"/>',
            '<integer name="max_depth" value="-2"/>',
            ["bad.xml:", '<integer name="max_depth">', "max_depth must be -1"],
        ),
        (
            '<integer name="max_depth" value="1"/>',
            '<boolean name="hide_emitters" value="maybe"/>',
            ["bad.xml:", '<boolean name="hide_emitters">', "true or false"],
        ),
    ],
)
def test_bad_scene_files(variant, tmp_path, capsys, old, new, words):
    scene = scene_with(tmp_path, old, new)
    expect_error(capsys, tmp_path, ["render", str(scene)], *words)


@pytest.mark.parametrize(
    "define, words",
    [
        ("exposure=0", ["exposure_time must be positive", "edge.xml"]),
        ("exposure=-0.01", ["exposure_time must be positive"]),
        ("line_time=-0.001", ["line_time must be >= 0"]),
        ("exposure=0.1", ["exposure_time 0.1 s is longer than the frame period"]),
        ("line_time=0.001", ["readout of 96 lines", "longer than the frame period"]),
        ("direction=diagonal", ["unknown readout_direction 'diagonal'"]),
        ("t0=0.3", ["keyframe times must be strictly increasing", "<animation"]),
        ("nosuch=1", ['declares no <default name="nosuch">']),
    ],
)
def test_bad_scene_values(variant, tmp_path, capsys, define, words):
    expect_error(capsys, tmp_path, ["render", str(EDGE), "-D", define], *words)


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--spp", "0"], ["--spp", "'0' must be >= 1"]),
        (["--frames", "x"], ["--frames", "'x' is not an integer"]),
        (["--start-frame", "-1"], ["--start-frame"]),
        (["--streams", "rs_blur,bogus"], ["unknown stream 'bogus'"]),
        (["--variant", "bogus_rgb"], ["--variant 'bogus_rgb' is not available"]),
        (["-D", "novalue"], ["'novalue' is not NAME=VALUE"]),
        (["--object-tolerance-px", "0"], ["--object-tolerance-px must be positive"]),
        (["--object-motion", "sometimes"], ["--object-motion", "invalid choice"]),
    ],
)
def test_bad_cli_values(variant, tmp_path, capsys, argv, words):
    expect_error(capsys, tmp_path, ["render", str(EDGE), *argv], *words)


def test_missing_scene_file(variant, tmp_path, capsys):
    expect_error(
        capsys, tmp_path, ["render", str(tmp_path / "none.xml")], "none.xml", "cannot read"
    )


def test_warnings_for_filter_and_keyframe_span(variant, tmp_path, capsys):
    scene = scene_with(tmp_path, '<rfilter type="box"/>', '<rfilter type="gaussian"/>')
    rc = main(
        [
            "render",
            str(scene),
            "--out",
            str(tmp_path / "o"),
            "--spp",
            "1",
            "--no-progress",
            "--start-frame",
            "0",
            "-D",
            "width=16",
            "-D",
            "height=12",
        ]
    )
    err = capsys.readouterr().err
    assert rc == 0
    lines = [ln for ln in err.splitlines() if "warning" in ln]
    assert any("box pixel filter" in ln and "'gaussian'" in ln for ln in lines)
    assert any("leave the keyframe span of" in ln for ln in lines)


def test_unwritable_output_folder(variant, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    rc = main(["render", str(EDGE), "--out", str(blocker / "out"), "--spp", "1", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "cannot write" in err[0]


def test_an_echoed_value_is_cut_to_one_short_line(tmp_path, capsys):
    """#37: single error lines reached 100 kB (a config value echoed whole)."""
    cfg = tmp_path / "c.toml"
    cfg.write_text('[render]\nsampler = "' + "x" * 100_000 + '"\n')
    assert main(["generate", str(tmp_path / "d"), "--sequences", "1", "--config", str(cfg)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and len(err[0]) <= 1000 + len("rssim: error: "), len(err[0])
    assert str(cfg) in err[0] and not (tmp_path / "d").exists()


def test_deep_scenes_and_symlink_loops_are_one_line_errors(tmp_path, capsys):
    """#37: a scene nested 5,000 deep raised RecursionError; symbolic link loops in an
    <include> and as --out raised tracebacks."""
    deep = tmp_path / "deep.xml"
    deep.write_text('<scene version="3.0.0">' + "<bsdf>" * 5000 + "</bsdf>" * 5000 + "</scene>")
    loop = tmp_path / "loop.xml"
    loop.symlink_to(loop)
    inc = tmp_path / "inc.xml"
    inc.write_text('<scene version="3.0.0"><include filename="loop.xml"/></scene>')
    out_loop = tmp_path / "out"
    out_loop.symlink_to(out_loop)
    for argv, words in (
        (["check", str(deep)], "nest deeper than 100"),
        (["check", str(inc)], "included file not found: loop.xml"),
        (["render", str(EDGE), "--out", str(out_loop), "--no-progress"], "symbolic link loop"),
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err


def test_an_error_in_an_included_file_names_where_it_was_included(tmp_path, capsys):
    """#37: an <include>d file's error named that file only, not the including one."""
    (tmp_path / "part.xml").write_text('<scene version="3.0.0"><bsdf type="diffuse">\n')
    main_xml = tmp_path / "main.xml"
    main_xml.write_text('<scene version="3.0.0">\n\n<include filename="part.xml"/>\n</scene>\n')
    assert main(["check", str(main_xml)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "part.xml" in err[0], err
    assert f"included from {main_xml}:3: <include>" in err[0], err


def test_an_overwrite_of_a_folder_another_process_holds_is_one_line(tmp_path, capsys):
    """#37: two concurrent `rssim generate --overwrite` into one OUT: one died inside
    rmtree.  While the folder is held, the second overwrite is one line and removes nothing."""
    import subprocess
    import sys

    from rssim_testing import ROOT

    out = tmp_path / "d"
    out.mkdir()
    (out / "notes.txt").write_text("theirs")
    hold = (
        "import sys\nfrom pathlib import Path\nfrom folderlock import FolderLock\n"
        "with FolderLock(Path(sys.argv[1])):\n    print('locked', flush=True)\n"
        "    sys.stdin.read()\n"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", hold, str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    try:
        assert holder.stdout.readline().strip() == b"locked"
        tiny = ROOT / "tests" / "data" / "tiny_generate.toml"
        argv = ["generate", str(out), "--sequences", "1", "--config", str(tiny), "--overwrite"]
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "in use by another process" in err[0], err
        assert (out / "notes.txt").read_text() == "theirs"
    finally:
        holder.communicate(b"", timeout=30)
