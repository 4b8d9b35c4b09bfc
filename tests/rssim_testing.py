"""Helpers for the rssim tests: analytic scene paths, rendering, edge estimators."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
EDGE = ROOT / "scenes" / "analytic" / "edge.xml"
#: the variant every rendering test uses: llvm_ad_rgb, or what RSSIM_TEST_VARIANT names
#: (benchmarks/gpu_check.py runs the physics tests on cuda_ad_rgb this way)
VARIANT = os.environ.get("RSSIM_TEST_VARIANT", "llvm_ad_rgb")


def render(
    out: Path,
    scene: Path,
    streams,
    frame: int = 1,
    spp: int | None = None,
    seed: int = 0,
    frames: int = 1,
    denoise: str = "none",
    **defines,
) -> dict:
    """Render via the Python API (the raw estimate: OIDN runs in the denoiser's own tests); return {stream: (H, W, 3)
    float32} of the first frame."""
    from rssim.io import read_exr
    from rssim.render_job import RenderJobOptions, render_scene

    settings = RenderJobOptions(
        frames=frames,
        start_frame=frame,
        spp=spp,
        seed=seed,
        streams=tuple(streams),
        variant=VARIANT,
        denoise=denoise,
        defines=tuple((k, str(v)) for k, v in defines.items()),
    )
    render_scene(scene, out, settings, progress=False)
    return {s: read_exr(out / s / f"{frame:05d}.exr") for s in streams}


def edge_profile_stats(img: np.ndarray, axis: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Per line (row for axis=1, column for axis=0) of a 0<->1 step image: the edge's
    centre and the variance of its derivative, both linear-ish in pixel values.

    Differences between pixel centres j and j+1 sit at coordinate j+1 (pixel-corner
    origin).  For a ramp of length L, box pixels and one more box from differencing,
    var = (L^2 + 2) / 12.
    """
    a = img[..., 0] if img.ndim == 3 else img
    if axis == 0:
        a = a.T
    d = np.diff(a.astype(np.float64), axis=1)
    x = np.arange(1, a.shape[1], dtype=np.float64)
    mass = d.sum(1)
    mean = (d * x).sum(1) / mass
    var = (d * (x - mean[:, None]) ** 2).sum(1) / mass
    return mean, var


def ramp_length(var: np.ndarray) -> float:
    return float(np.sqrt(12 * np.mean(var) - 2))


def one_line_error(capsys, argv, *words, out: Path | None = None) -> str:
    """Run the CLI in-process: exit 2, one stderr line holding every word, ``out`` not created."""
    from rssim.cli import main

    try:
        rc = main(argv)
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]
    if out is not None:
        assert not out.exists(), sorted(out.rglob("*"))
    return err[0]


def children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rpartition(")")[2].split()[1]) == pid:
                out.append(int(d.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


def ray_pids(prefix: bytes = b"ray::_ray_task") -> set[int]:
    pids = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if (d / "cmdline").read_bytes().startswith(prefix) and alive(int(d.name)):
                    pids.add(int(d.name))
            except OSError:
                pass
    return pids
