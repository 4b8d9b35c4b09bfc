"""Clean images (issue #15): detail kept by the denoiser, and camera noise like real footage.

    python benchmarks/denoise_quality.py [--quick]

1. **Detail** (demo street, frame 2, ``rs_blur``): the raw estimate and the denoised one
   at the previous default (24 independent samples, no Russian roulette) and today's (the
   config's sampler, spp and rr_depth) against the mean of two independent 384-spp
   references; ``--grid`` runs samplers x spp x rr_depth instead (how the defaults were
   chosen: the cheapest at least as good as the previous default).  PSNR (sRGB,
   the references' own noise subtracted from the MSE) and the high-frequency energy ratio:
   variance of the luminance Laplacian over the textured half of the frame (highest local
   variance of the reference), over the reference's, whose own noise share is estimated
   from the difference of the two references and removed.  Goal: within 15 % of 1.
2. **Noise and cost** (generated streets, ``rssim generate``): Immerkaer's noise sigma
   (`rssim.dataset.measure.image_figures.noise_sigma`, grey 8-bit levels) of the rolling and global
   PNGs and the wall time per RS/GS pair, "before" (the previous defaults: 32 spp, no
   denoising, a 4 ke- full well at output resolution, gains 1-4, no lens blur) against
   "after" (today's defaults).  Goal: sigma in 0.7 - 1.6, no more time per pair.

Full run: 320x240 for part 1 (16 x 16 spp references), 640x480 streets, 2 sequences of 3
frames, ground truth off.  ``--quick`` (under 60 s): 64x48, and one 96x72 sequence of 2
frames.  The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rssim.colour import LUMA  # noqa: E402
from rssim.io import srgb_encode  # noqa: E402

BEFORE = """[render]
denoise = "none"
spp = 32
sampler = "independent"
rr_depth = 5
[camera.rs]
full_well = 4000.0
quantum_scale = 4000000.0
binning = 1
[camera.gs]
full_well = 4000.0
quantum_scale = 4000000.0
binning = 1
[camera.random]
gain = [1.0, 4.0]
misalign_px = [0.0, 0.6]
psf_px = [0.0, 0.0]
"""


def _srgb(x):
    return srgb_encode(np.clip(x, 0, 1))


def _luma(x):
    return _srgb(x) @ np.array(LUMA)


#: (sampler, spp, rr_depth) of the defaults before #22: what today's must at least match
#: (Mitsuba's rr_depth 5 never applied at max_depth 4)
PREVIOUS_DEFAULT = ("independent", 24, 5)


def detail(size: tuple[int, int], entries: list[tuple[str, int, int]], ref_spp: int) -> list[dict]:
    """Part 1: PSNR and high-frequency energy of raw and denoised renders, one row per
    (sampler, spp, rr_depth) entry (each the mean over two seeds), against one reference:
    the mean of two independent ``ref_spp`` renders without Russian roulette."""
    import dataclasses

    from scipy.ndimage import laplace, uniform_filter

    from rssim.denoise import denoise
    from rssim.description.scene import load_scene_description
    from rssim.variant import select_variant

    select_variant()
    from rssim.backend.renderer import Renderer

    desc = load_scene_description(
        ROOT / "scenes/demo_street/demo_street.xml", {"width": str(size[0]), "height": str(size[1])}
    )
    plain = Renderer(desc)
    r1, r2 = (plain.render("rs_blur", 2, ref_spp, s).image for s in (101, 102))
    ref = (r1 + r2) / 2
    ref_noise = np.mean((_srgb(r1) - _srgb(r2)) ** 2) / 4
    lum = _luma(ref)
    var = uniform_filter(lum**2, 7) - uniform_filter(lum, 7) ** 2
    mask = var > np.percentile(var, 50)
    true_hf = np.var(laplace(lum)[mask]) - np.var(laplace(_luma(r1) - _luma(r2))[mask]) / 4

    def psnr(a):
        return float(
            10 * np.log10(1 / max(np.mean((_srgb(a) - _srgb(ref)) ** 2) - ref_noise, 1e-12))
        )

    def hf(a):
        return float(np.var(laplace(_luma(a))[mask]) / true_hf)

    rows = []
    for sampler, spp, rr_depth in entries:
        desc.sensor.sampler = sampler
        entry = dataclasses.replace(
            desc, integrator=dataclasses.replace(desc.integrator, rr_depth=rr_depth)
        )
        guided = Renderer(entry, aovs=True)
        runs = []
        for seed in (1, 2):
            t = time.perf_counter()
            res = guided.render("rs_blur", 2, spp, seed)
            t_render = time.perf_counter() - t
            clean = denoise(res.image, res.albedo, res.normal, "oidn", res.variance)
            runs.append((psnr(res.image), psnr(clean), hf(res.image), hf(clean), t_render))
        m = np.mean(runs, 0)
        rows.append(
            {
                "sampler": sampler,
                "spp": spp,
                "rr_depth": rr_depth,
                "psnr_raw": round(m[0], 2),
                "psnr_denoised": round(m[1], 2),
                "hf_ratio_raw": round(m[2], 3),
                "hf_ratio_denoised": round(m[3], 3),
                "render_s": round(m[4], 2),
            }
        )
    return rows


def streets(tmp: Path, size: str, sequences: int, frames: int, before: bool) -> dict:
    """Part 2: noise sigma of generated PNGs and seconds per pair."""
    from rssim.dataset.measure.image_figures import noise_sigma
    from rssim.io import read_png

    args = [
        "--sequences",
        str(sequences),
        "--frames",
        str(frames),
        "--size",
        size,
        "--gt",
        "none",
        "--seed",
        "11",
    ]
    if before:
        cfg = tmp / "before.toml"
        cfg.write_text(BEFORE)
        args += ["--config", str(cfg)]
    out = tmp / ("before" if before else "after")
    t = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "rssim", "generate", str(out), "--no-progress", *args],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    seconds = time.perf_counter() - t
    sig = {
        k: float(np.median([noise_sigma(read_png(p)) for p in sorted(out.glob(f"*/{k}/*/*.png"))]))
        for k in ("rolling", "global")
    }
    return {
        "sigma_rolling": round(sig["rolling"], 2),
        "sigma_global": round(sig["global"], 2),
        "seconds_per_pair": round(seconds / (sequences * frames), 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--grid", action="store_true", help="part 1 only, over samplers x spp (the spp choice)"
    )
    a = ap.parse_args()
    from rssim.dataset.config import RenderConfig

    r = RenderConfig()
    now = (r.sampler, r.spp, r.rr_depth)
    entries = [PREVIOUS_DEFAULT, now]
    if a.grid:
        entries = [(s, n, 5) for s in ("independent", "multijitter") for n in (8, 12, 16, 24, 32)]
        entries += [("multijitter", n, rr) for rr in (3, 2) for n in (12, 16, 20, 24)]
    size, street = ((64, 48), ("96x72", 1, 2)) if a.quick else ((320, 240), ("640x480", 2, 3))
    result = {
        "benchmark": "denoise_quality",
        "quick": a.quick,
        "detail": detail(size, entries, 16 * PREVIOUS_DEFAULT[1]),
    }
    if a.grid:
        print(json.dumps(result))
        return
    with tempfile.TemporaryDirectory(prefix="rssim-bench-") as tmp:
        # the first generate pays drjit's kernel compilation: warm the cache first
        subprocess.run(
            [
                sys.executable,
                "-m",
                "rssim",
                "generate",
                str(Path(tmp) / "warm"),
                "--no-progress",
                "--sequences",
                "1",
                "--frames",
                "1",
                "--size",
                "64x48",
                "--gt",
                "none",
            ],
            check=True,
            cwd=ROOT,
            capture_output=True,
        )
        result["before"] = streets(Path(tmp), *street, before=True)
        result["after"] = streets(Path(tmp), *street, before=False)
    result["time_ratio_after_vs_before"] = round(
        result["after"]["seconds_per_pair"] / result["before"]["seconds_per_pair"], 3
    )
    result["machine"] = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    print(json.dumps(result))


if __name__ == "__main__":
    main()
