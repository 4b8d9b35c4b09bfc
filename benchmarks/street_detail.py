"""Fine structure of generated streets, before and after the dense scenery (issue #11).

    python benchmarks/street_detail.py --before CHECKOUT [--quick] [--sheet PNG]

The street descriptions of seeds 0..N-1 are built by this tree and by ``CHECKOUT``
(another rssim source tree, e.g. ``git worktree add ../old <commit>``), and both are
rendered by *this* tree's renderer -- the same spp, denoised, ``gs_sharp`` of frame 1,
sRGB without sensor noise, exposed for mid-grey -- with the same still hand-held camera
(`BUILD`), so the figures compare scene content alone:

* edge density: the fraction of pixels whose grey gradient exceeds 20 levels per pixel
  (`rssim.dataset.measure.image_figures.edge_density`);
* power-spectrum slope (`rssim.dataset.measure.image_figures.spectrum_slope`; natural images about -2,
  flatter = more fine detail).

Medians over the streets.  Full run: 12 streets at 320x240, 16 spp; ``--quick`` (under
60 s without the JIT warm-up): 3 streets at 96x72, 4 spp.  ``--sheet`` writes before/after
frames side by side.  The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rssim.colour import LUMA  # noqa: E402
from rssim.io import srgb_encode  # noqa: E402

#: the same still, hand-held camera in both trees (every shake range of the tree's config
#: that exists set to 0), so the figures compare scenery, not motion blur (today's
#: calibrated pans blur even the 2 ms GS frames)
BUILD = """
import dataclasses, sys
from pathlib import Path
from rssim.dataset.config import GenerateConfig
from rssim.dataset.procedural.street import build_street, write_street
config = GenerateConfig()
names = {f.name for f in dataclasses.fields(config.ego)}
still = {k: (0.0, 0.0) for k in ("sway", "tremor", "shake", "vibration", "suspension") if k in names}
config = dataclasses.replace(config, ego=dataclasses.replace(config.ego, modes={"handheld": 1.0}, **still))
for seed in map(int, sys.argv[2:]):
    write_street(build_street(config, seed), Path(sys.argv[1]) / str(seed))
"""


def build(code: Path, out: Path, seeds: list[int]) -> None:
    env = {**os.environ, "PYTHONPATH": str(code)}
    subprocess.run(
        [sys.executable, "-c", BUILD, str(out), *map(str, seeds)], check=True, cwd=code, env=env
    )


def render(scene: Path, out: Path, size: tuple[int, int], spp: int) -> np.ndarray:
    """sRGB 8-bit (H, W, 3) of gs_sharp frame 1, as the camera would give it without noise."""
    from rssim.io import read_exr

    subprocess.run(
        [
            sys.executable,
            "-m",
            "rssim",
            "render",
            str(scene),
            "--out",
            str(out),
            "--frames",
            "1",
            "--start-frame",
            "1",
            "--spp",
            str(spp),
            "--streams",
            "gs_sharp",
            "-D",
            f"width={size[0]}",
            "-D",
            f"height={size[1]}",
            "--no-progress",
        ],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    linear = read_exr(out / "gs_sharp" / "00001.exr")[..., :3]
    exposure = 0.18 / max(float(np.median(linear @ np.array(LUMA))), 1e-6)  # mid-grey
    v = np.clip(linear * exposure, 0, 1)
    return np.round(srgb_encode(v) * 255).astype(np.uint8)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, required=True, metavar="CHECKOUT")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sheet", type=Path, default=None)
    args = ap.parse_args()
    from rssim.dataset.measure.image_figures import edge_density, spectrum_slope

    n, size, spp = (3, (96, 72), 4) if args.quick else (12, (320, 240), 16)
    seeds = list(range(n))
    frames = {}
    with tempfile.TemporaryDirectory(prefix="rssim-detail-") as tmp:
        for name, code in (("before", args.before.resolve()), ("after", ROOT)):
            build(code, Path(tmp) / name, seeds)
            frames[name] = [
                render(
                    Path(tmp) / name / str(s) / "scene.xml", Path(tmp) / name / f"r{s}", size, spp
                )
                for s in seeds
            ]
    result = {
        "benchmark": "street_detail",
        "quick": args.quick,
        "streets": n,
        "size": list(size),
        "spp": spp,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
    }
    for name, imgs in frames.items():
        result[name] = {
            "edge_density": round(float(np.median([edge_density(f) for f in imgs])), 4),
            "spectrum_slope": round(float(np.median([spectrum_slope(f) for f in imgs])), 3),
        }
        print(
            f"{name:6s} edge density {result[name]['edge_density']:.4f}  spectrum slope "
            f"{result[name]['spectrum_slope']:.3f}",
            flush=True,
        )
    if args.sheet:
        from PIL import Image

        rows = [np.concatenate([b, a], 1) for b, a in zip(frames["before"], frames["after"])]
        Image.fromarray(np.concatenate(rows[:6], 0)).save(args.sheet)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
