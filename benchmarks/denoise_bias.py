"""Does the denoised default keep the estimator's mean? (issues #24, #37)

    python benchmarks/denoise_bias.py [--quick]

Scenes with heavy-tailed estimates (rare bright paths that a denoiser removes together
with their share of the mean), written here: a sphere of each of five materials (rough
and smooth glass, rough and mirror metal, diffuse) on a checker floor, path traced, under
each of four lights (a 5-cm spherical area light, a point light, a textured projector, a
small area light beside a dim sky); direct lighting by BSDF sampling only and by both
strategies; and the demo street: 23 scenes.

Paired, as the issue measures it: each seed renders ``gs_sharp`` of frame 0 once, and the
default image (``oidn``: OIDN, `rssim.denoise.match_local_mean`, the confidence blend) and
the same without the full-weight pass (``before``: ``conserve=False``, the soft matching
alone as the default was until #37, here with its block variances pooled as now) are
made from those very samples.  Per scene and method, over the seeds:

* ``shift``: the mean over seeds of (mean luminance - the raw image's), over the raw
  mean; ``se`` its standard error over the seeds, ``z`` = shift / se;
* ``blocks_off``: the share of lit 16-px blocks whose mean paired difference (over the
  seeds) lies more than 2 of its standard errors from 0 (about 5 % when unbiased);
* ``hf_vs_before``: the default's luminance Laplacian variance over the ``before``
  image's (the detail the full-weight pass must keep: 1).

Full run: 96x72, 8 spp, 6 seeds.  ``--quick`` (under 60 s): 64x48, 3 seeds, four scenes.
The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rssim.colour import LUMA  # noqa: E402

SENSOR = """
  <sensor type="rolling_shutter">
    <float name="fov" value="45"/>
    <transform name="to_world"><lookat origin="0, 1.1, -2.6" target="0, 0.35, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="$width"/><integer name="height" value="$height"/>
      <rfilter type="box"/></film>
  </sensor>"""
FLOOR = """
  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="4"/></transform>
    <bsdf type="diffuse"><texture type="checkerboard" name="reflectance">
      <rgb name="color0" value="0.1"/><rgb name="color1" value="0.7"/>
      <transform name="to_uv"><scale x="12" y="12"/></transform></texture></bsdf>
  </shape>"""
MATERIALS = {
    "rough_glass": '<bsdf type="roughdielectric"><float name="alpha" value="0.02"/></bsdf>',
    "glass": '<bsdf type="dielectric"/>',
    "rough_metal": '<bsdf type="roughconductor"><float name="alpha" value="0.15"/></bsdf>',
    "mirror": '<bsdf type="conductor"/>',
    "diffuse": '<bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>',
}
SMALL_AREA = """
  <shape type="sphere"><point name="center" x="0.4" y="1.4" z="0.3"/><float name="radius" value="0.05"/>
    <emitter type="area"><rgb name="radiance" value="300"/></emitter></shape>"""
LIGHTS = {
    "small_area": SMALL_AREA,
    "point": '<emitter type="point"><point name="position" x="0.4" y="1.4" z="0.3"/>'
    '<rgb name="intensity" value="3"/></emitter>',
    "projector": '<emitter type="spot"><transform name="to_world"><lookat origin="0.3, 1.8, -0.4"'
    ' target="0, 0.3, 0.2" up="0, 0, 1"/></transform><float name="intensity" value="25"/>'
    '<float name="cutoff_angle" value="25"/><texture type="checkerboard" name="texture">'
    '<rgb name="color0" value="0.2"/><rgb name="color1" value="1"/></texture></emitter>',
    "small_area_and_sky": SMALL_AREA
    + '<emitter type="constant"><rgb name="radiance" value="0.05"/></emitter>',
}
PATH = '<integrator type="path"><integer name="max_depth" value="6"/></integrator>'
SPHERE = (
    '<shape type="sphere"><point name="center" x="0" y="0.45" z="0"/>'
    '<float name="radius" value="0.45"/>{bsdf}</shape>'
)
SCENES = {
    f"{m}_{light}": PATH + SENSOR + FLOOR + SPHERE.format(bsdf=MATERIALS[m]) + LIGHTS[light]
    for m, light in itertools.product(MATERIALS, LIGHTS)
}
SCENES["direct_bsdf_only"] = (
    '<integrator type="direct"><integer name="emitter_samples" value="0"/>'
    '<integer name="bsdf_samples" value="1"/></integrator>' + SENSOR + FLOOR + SMALL_AREA
)
SCENES["direct_both_glossy"] = (
    '<integrator type="direct"/>'
    + SENSOR
    + FLOOR
    + SPHERE.format(bsdf=MATERIALS["rough_metal"])
    + LIGHTS["small_area_and_sky"]
)
QUICK = ("rough_glass_small_area", "glass_point", "direct_bsdf_only", "rough_metal_projector")


def scene_file(tmp: Path, name: str, size: tuple[int, int]) -> tuple[Path, dict]:
    defines = {"width": str(size[0]), "height": str(size[1])}
    if name == "demo_street":
        return ROOT / "scenes/demo_street/demo_street.xml", defines
    path = tmp / f"{name}.xml"
    head = '<default name="width" value="64"/><default name="height" value="48"/>'
    path.write_text(f'<scene version="3.0.0">{head}{SCENES[name]}\n</scene>')
    return path, defines


def luma(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=np.float64) @ np.array(LUMA)


def hf(y: np.ndarray) -> float:
    from scipy.ndimage import laplace

    return float(np.var(laplace(y)))


def block_means(y: np.ndarray, s: int = 16) -> np.ndarray:
    h, w = (y.shape[0] // s) * s, (y.shape[1] // s) * s
    return y[:h, :w].reshape(h // s, s, w // s, s).mean((1, 3))


def measure(tmp: Path, name: str, size, spp: int, seeds: int) -> dict:
    from rssim.backend.renderer import Renderer
    from rssim.denoise import denoise
    from rssim.description.scene import load_scene_description

    path, defines = scene_file(tmp, name, size)
    renderer = Renderer(load_scene_description(path, defines), aovs=True)
    raw_means, raw_blocks = [], []
    diffs: dict[str, list] = {"oidn": [], "before": []}  # denoised - raw, frame and blocks
    block_diffs: dict[str, list] = {"oidn": [], "before": []}
    detail = []
    for seed in range(seeds):
        res = renderer.render("gs_sharp", 0, spp, 1 + seed)
        y_raw = luma(res.image)
        raw_means.append(y_raw.mean())
        raw_blocks.append(block_means(y_raw))
        ys = {}
        for method, conserve in (("oidn", True), ("before", False)):
            img = denoise(res.image, res.albedo, res.normal, "oidn", res.variance, True, conserve)
            ys[method] = luma(img)
            diffs[method].append(ys[method].mean() - y_raw.mean())
            block_diffs[method].append(block_means(ys[method]) - raw_blocks[-1])
        detail.append(hf(ys["oidn"]) / max(hf(ys["before"]), 1e-30))
    mean_raw, mean_blocks = float(np.mean(raw_means)), np.mean(raw_blocks, 0)
    out: dict = {"raw_se": round(float(np.std(raw_means, ddof=1) / np.sqrt(seeds) / mean_raw), 5)}
    for method in diffs:
        d = np.array(diffs[method]) / mean_raw  # paired, relative to the raw mean
        se = float(d.std(ddof=1) / np.sqrt(len(d)))
        b = np.array(block_diffs[method])
        b_mean, b_se = b.mean(0), b.std(0, ddof=1) / np.sqrt(len(b))
        lit = mean_blocks > 1e-3 * mean_blocks.max()
        off = (np.abs(b_mean) > 2 * b_se + 1e-6 * mean_blocks.max())[lit]
        out[method] = {
            "shift": round(float(d.mean()), 5),
            "se": round(se, 5),
            "z": round(float(d.mean()) / se, 2) if se > 1e-6 else 0.0,
            "blocks_off": round(float(off.mean()), 3) if off.size else 0.0,
        }
    out["hf_vs_before"] = round(float(np.mean(detail)), 4)
    return out


def passes(r: dict) -> bool:
    """The aim of #37: within 2 standard errors or 0.5 %."""
    return abs(r["z"]) <= 2 or abs(r["shift"]) <= 0.005


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    from rssim.variant import select_variant

    select_variant()
    size, spp, seeds = ((64, 48), 8, 3) if a.quick else ((96, 72), 8, 6)
    names = QUICK if a.quick else (*SCENES, "demo_street")
    t = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="rssim-bias-") as tmp:
        scenes = {n: measure(Path(tmp), n, size, spp, seeds) for n in names}
    for n, r in scenes.items():
        cells = "  ".join(
            f"{k} {r[k]['shift']:+.2%} (se {r[k]['se']:.2%}, blocks off {r[k]['blocks_off']:.0%})"
            for k in ("before", "oidn")
        )
        print(f"{n:28s} {cells}", file=sys.stderr)
    summary = {
        k: {
            "median_shift": round(float(np.median([r[k]["shift"] for r in scenes.values()])), 5),
            "worst_shift": round(max((r[k]["shift"] for r in scenes.values()), key=abs), 5),
            "within_aim": sum(passes(r[k]) for r in scenes.values()),
            "median_blocks_off": round(
                float(np.median([r[k]["blocks_off"] for r in scenes.values()])), 3
            ),
        }
        for k in ("before", "oidn")
    }
    summary["median_hf_vs_before"] = round(
        float(np.median([r["hf_vs_before"] for r in scenes.values()])), 4
    )
    result = {
        "benchmark": "denoise_bias",
        "quick": a.quick,
        "size": list(size),
        "spp": spp,
        "seeds": seeds,
        "scenes": scenes,
        "summary": {"scenes": len(scenes), **summary},
        "seconds": round(time.perf_counter() - t, 1),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
