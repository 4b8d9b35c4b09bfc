"""Striping index and cost of the three RS recipes on identical generated streets.

    python benchmarks/striping_recipes.py [--quick] [--sheet PATH]

Generates the same sequences three times -- ``rssim generate`` (the physical estimator),
``rssim synth-rowcopy`` with GOPRO-style averaging (default) and with ``--rowcopy-average
1`` (Fastec-RS, one sub-frame per line) -- and reports per recipe the median striping
index of the rolling PNGs (`rssim stats`: each against its noise-free physical reference,
1 = no line structure) and the seconds per frame.  ``--sheet`` writes a PNG a person can
judge: for each recipe, frame 0's rolling PNG above its residual against the reference
(x8, grey = 0), where banding shows as horizontal stripes.

Full run: 2 sequences x 4 frames, 320x240, 16 spp, 960 fps sub-frames, 3% jitter.
``--quick`` (under 60 s): 1 sequence x 2 frames, 128x96, 8 spp.  The last line is one
JSON object.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RECIPES = {
    "rssim": ["generate"],
    "gopro": ["synth-rowcopy"],
    "fastec": ["synth-rowcopy", "--rowcopy-average", "1"],
}


def sheet(dirs: dict[str, Path], path: Path) -> None:
    """Per recipe: rolling PNG of frame 0 over its residual x8 against its reference."""
    from rssim.dataset.measure.stats import sequence_pngs
    from rssim.io import write_png8
    from rssim.layout import DatasetLayout

    tiles = []
    for out in dirs.values():
        layout = DatasetLayout(out)
        folder = layout.render_folder(*layout.complete_sequences()[0])
        png, ref = sequence_pngs(folder.root, json.loads(folder.meta.read_text()), "rolling", 0)
        resid = np.clip(128 + 8 * (png - ref).mean(-1, keepdims=True).repeat(3, -1), 0, 255)
        tiles.append(np.concatenate([png, resid], 0).astype(np.uint8))
    write_png8(path, np.concatenate(tiles, 1))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sheet", type=Path, default=None)
    a = ap.parse_args()
    n, frames, size, spp = (1, 2, "128x96", "8") if a.quick else (2, 4, "320x240", "16")
    common = [
        "--sequences",
        str(n),
        "--frames",
        str(frames),
        "--size",
        size,
        "--spp",
        spp,
        "--gt",
        "none",
        "--no-progress",
        "--threads",
        "2",
    ]
    tmp = Path(tempfile.mkdtemp(prefix="rssim-stripes-"))
    result: dict = {
        "benchmark": "striping_recipes",
        "quick": a.quick,
        "sequences": n,
        "frames": frames,
        "size": size,
        "spp": int(spp),
    }
    try:
        dirs = {}
        for name, cmd in RECIPES.items():
            out = dirs[name] = tmp / name
            t = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "rssim", cmd[0], str(out), *common, *cmd[1:]],
                check=True,
                cwd=ROOT,
                capture_output=True,
            )
            seconds = time.perf_counter() - t
            stats = json.loads(
                subprocess.run(
                    [sys.executable, "-m", "rssim", "stats", str(out)],
                    check=True,
                    cwd=ROOT,
                    capture_output=True,
                    text=True,
                ).stdout
            )
            rolling = [s["striping_index_rolling"] for s in stats.values()]
            glob = [s["striping_index_global"] for s in stats.values()]
            result[name] = {
                "striping_index_rolling": round(float(np.median(rolling)), 3),
                "striping_index_global": round(float(np.median(glob)), 3),
                "seconds_per_frame": round(seconds / (n * frames), 2),
            }
        if a.sheet:
            sheet(dirs, a.sheet)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result["fastec_over_rssim"] = round(
        result["fastec"]["striping_index_rolling"] / result["rssim"]["striping_index_rolling"], 2
    )
    result["machine"] = f"{platform.processor() or platform.machine()}, {platform.python_version()}"
    print(json.dumps(result))


if __name__ == "__main__":
    main()
