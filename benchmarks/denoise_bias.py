"""Is the denoised default image unbiased? (issue #24, item 1)

    python benchmarks/denoise_bias.py [--quick]

Scenes with heavy-tailed estimates (rare bright paths that a denoiser removes together
with their share of the mean): direct lighting by BSDF sampling only, by both
strategies on a glossy floor, a textured spot light, a glossy conductor under a small
light, and the demo street.  For each, the ``gs_sharp`` image of frame 0 at the default
spp is compared with a high-spp raw reference (another seed):

* ``shift``: mean luminance / the reference's - 1, for the raw estimate (``--denoise
  none``), OIDN with its confidence blend as it was (``oidn_before``, no mean matching)
  and the default (``oidn``: `rssim.denoise.match_local_mean`, then the blend);
* ``z``: that difference over the standard error of the raw estimate's mean plus the
  reference's (from the renderer's per-pixel variance);
* ``hf``: high-frequency energy of the luminance (variance of its Laplacian) over the
  reference's: the detail the correction must not take away.

Full run: 160x120, 8 spp, references at 512 spp.  ``--quick`` (under 60 s): 64x48, 8 spp,
references at 128 spp, three scenes.  The last line is one JSON object.
"""

from __future__ import annotations

import argparse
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
    <float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="0, 1.2, -3" target="0, 0.3, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="$width"/><integer name="height" value="$height"/>
      <rfilter type="box"/></film>
  </sensor>"""
FLOOR = """
  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="4"/></transform>
    {bsdf}
  </shape>"""
CHECKER = """<bsdf type="diffuse"><texture type="checkerboard" name="reflectance">
      <rgb name="color0" value="0.1"/><rgb name="color1" value="0.7"/>
      <transform name="to_uv"><scale x="12" y="12"/></transform></texture></bsdf>"""
SMALL_LIGHT = """
  <shape type="sphere"><point name="center" x="0.3" y="1.5" z="0.2"/><float name="radius" value="0.05"/>
    <emitter type="area"><rgb name="radiance" value="400"/></emitter></shape>"""
SCENES = {
    "direct_bsdf": '<integrator type="direct"><integer name="emitter_samples" value="0"/>'
    '<integer name="bsdf_samples" value="1"/></integrator>'
    + SENSOR
    + FLOOR.format(bsdf=CHECKER)
    + SMALL_LIGHT,
    "direct_both_glossy": '<integrator type="direct"/>'
    + SENSOR
    + FLOOR.format(bsdf='<bsdf type="roughconductor"><float name="alpha" value="0.08"/></bsdf>')
    + SMALL_LIGHT
    + '<emitter type="constant"><rgb name="radiance" value="0.05"/></emitter>',
    "spot_textured": '<integrator type="path"><integer name="max_depth" value="3"/></integrator>'
    + SENSOR
    + FLOOR.format(bsdf=CHECKER)
    + '<emitter type="spot"><transform name="to_world"><lookat origin="0, 2, 0" target="0, 0, 0.3"'
    ' up="0, 0, 1"/></transform><rgb name="intensity" value="20"/>'
    '<float name="cutoff_angle" value="25"/></emitter>',
    "glossy_sphere": '<integrator type="path"><integer name="max_depth" value="4"/></integrator>'
    + SENSOR
    + FLOOR.format(bsdf=CHECKER)
    + '<shape type="sphere"><point name="center" x="0" y="0.5" z="0"/><float name="radius" value="0.5"/>'
    '<bsdf type="roughconductor"><float name="alpha" value="0.15"/></bsdf></shape>'
    + SMALL_LIGHT
    + '<emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>',
}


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


def measure(tmp: Path, name: str, size, spp: int, ref_spp: int) -> dict:
    from rssim.denoise import denoise
    from rssim.description.scene import load_scene_description

    path, defines = scene_file(tmp, name, size)
    from rssim.backend.renderer import Renderer

    desc = load_scene_description(path, defines)
    guided, plain = Renderer(desc, aovs=True), Renderer(desc, aovs=True)
    res = guided.render("gs_sharp", 0, spp, 1)
    ref = plain.render("gs_sharp", 0, ref_spp, 2)
    images = {
        "raw": res.image,
        "oidn_before": denoise(res.image, res.albedo, res.normal, "oidn", res.variance, False),
        "oidn": denoise(res.image, res.albedo, res.normal, "oidn", res.variance),
    }
    n = res.variance.size
    se = float(np.sqrt(res.variance.sum() / n**2 + ref.variance.sum() / n**2))
    y_ref = luma(ref.image)
    m_ref = float(y_ref.mean())
    out: dict = {"reference_mean": round(m_ref, 5), "se_rel": round(se / m_ref, 5)}
    for k, img in images.items():
        m = float(luma(img).mean())
        out[k] = {
            "shift": round(m / m_ref - 1, 4),
            "z": round((m - m_ref) / se, 2),
            "hf": round(hf(luma(img)) / hf(y_ref), 3),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    from rssim.variant import select_variant

    select_variant()
    size, spp, ref_spp = ((64, 48), 8, 128) if a.quick else ((160, 120), 8, 512)
    names = (
        ("direct_bsdf", "spot_textured", "glossy_sphere") if a.quick else (*SCENES, "demo_street")
    )
    t = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="rssim-bias-") as tmp:
        scenes = {n: measure(Path(tmp), n, size, spp, ref_spp) for n in names}
    for n, r in scenes.items():
        cells = "  ".join(
            f"{k} {r[k]['shift']:+.2%} (z {r[k]['z']:+.1f})" for k in ("raw", "oidn_before", "oidn")
        )
        print(f"{n:20s} {cells}", file=sys.stderr)
    result = {
        "benchmark": "denoise_bias",
        "quick": a.quick,
        "size": list(size),
        "spp": spp,
        "reference_spp": ref_spp,
        "scenes": scenes,
        "median_shift": {
            k: round(float(np.median([r[k]["shift"] for r in scenes.values()])), 4)
            for k in ("raw", "oidn_before", "oidn")
        },
        "seconds": round(time.perf_counter() - t, 1),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
