"""Generated frames beside real ones, with one instrument (issue #25).

    python benchmarks/realism_sheet.py --set NAME=PATH [--set NAME=PATH ...] --out SHEET.jpg

Every set is a folder of RS/GS pairs in any layout ``rssim calibrate`` reads (BS-RSCD /
rssim datasets, Fastec-RS, pairs).  Per set: the picture figures of `rssim calibrate`
(`rssim.dataset.measure.image_figures.image_figures`, at 320 px: the GS frames' edge density,
spectrum slope, brightness and colourfulness, the RS/GS sharpness ratio), medians over
its pairs, and a row of the sheet: the GS frames of up to six pairs, spread over the
set, 320 px wide, labelled with the set's figures.  Real pairs: the ``demo/`` folder of
the public DeepUnrollNet repository (Fastec-RS and Carla-RS, pairs layout).  The last
line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TILES = 6


def figures_and_tiles(root: Path) -> tuple[dict, list[np.ndarray]]:
    from rssim.dataset.measure.image_figures import FIGURE_WIDTH, image_figures, summarize_figures
    from rssim.dataset.measure.instrument import _frame, _grey, find_pairs
    from rssim.io import read_png

    pairs = find_pairs(root)
    figures = [image_figures(_grey(p.rs), _frame(p.gs)) for p in pairs]
    pick = np.linspace(0, len(pairs) - 1, min(TILES, len(pairs))).round().astype(int)
    tiles = []
    for i in pick:
        from PIL import Image

        img = Image.fromarray(read_png(pairs[i].gs)[..., :3].astype(np.uint8))
        tiles.append(
            np.asarray(img.resize((FIGURE_WIDTH, round(img.height * FIGURE_WIDTH / img.width))))
        )
    summary = summarize_figures(figures)
    return {"pairs": len(pairs), **{k: v["q50"] for k, v in summary.items()}}, tiles


def sheet(rows: dict[str, tuple[dict, list[np.ndarray]]], out: Path) -> None:
    from PIL import Image, ImageDraw

    w, h, label = 320, 240, 16
    canvas = Image.new("RGB", (w * TILES, len(rows) * (h + label)), "white")
    draw = ImageDraw.Draw(canvas)
    for r, (name, (fig, tiles)) in enumerate(rows.items()):
        y = r * (h + label)
        draw.text(
            (4, y + 2),
            f"{name}: edge density {fig['edge_density']:.3f}, spectrum slope "
            f"{fig['spectrum_slope']:.2f}, RS/GS sharpness {fig['sharpness_ratio']:.2f}, "
            f"brightness {fig['brightness']:.0f}, colourfulness {fig['colourfulness']:.1f} "
            f"(medians of {fig['pairs']} pairs)",
            fill="black",
        )
        for i, t in enumerate(tiles):
            canvas.paste(Image.fromarray(t[:h]), (i * w, y + label))
    out.parent.mkdir(parents=True, exist_ok=True)
    canvas.save(out, quality=88)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--set", action="append", required=True, metavar="NAME=PATH")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    rows = {}
    for spec in a.set:
        name, _, path = spec.partition("=")
        rows[name] = figures_and_tiles(Path(path))
    sheet(rows, a.out)
    print(json.dumps({"benchmark": "realism_sheet", "sets": {n: f for n, (f, _) in rows.items()}}))


if __name__ == "__main__":
    main()
