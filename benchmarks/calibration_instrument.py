"""`rssim calibrate`'s instrument (issue #11): which optical flow recovers rssim's exact
ground truth, and at what cost.

    python benchmarks/calibration_instrument.py [--quick] [--dataset DIR]

Generates rssim streets (or measures ``--dataset``) with ground truth, then measures every
RS/GS pair with each instrument of `rssim.dataset.measure.instrument.FLOW_METHODS` and reports, per
instrument, the measured over the true median per-frame p95 |rs_to_gs| (1 is right), the
same for the per-frame median, the mean per-frame |error| of the p95, and seconds per pair.

Full run: 4 default-config sequences of 3 frames at 320x240.  ``--quick`` (under 60 s):
one panning sequence of 4 frames at 160x120 (tests/data/calibrate_generate.toml).  The
last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FULL = """[render]
frames = 3
width = 320
height = 240
spp = 8
"""


def generate(out: Path, quick: bool) -> None:
    config = ROOT / "tests" / "data" / "calibrate_generate.toml"
    if not quick:
        config = out.parent / "full.toml"
        config.write_text(FULL)
    cmd = [
        sys.executable,
        "-m",
        "rssim",
        "generate",
        str(out),
        "--config",
        str(config),
        "--sequences",
        "1" if quick else "4",
        "--gt",
        "rs_to_gs",
        "--no-progress",
    ]
    subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--dataset", type=Path, default=None, help="an rssim dataset with rs_to_gs ground truth"
    )
    args = ap.parse_args()
    from rssim.dataset.measure.instrument import FLOW_METHODS, find_pairs, measure

    with tempfile.TemporaryDirectory(prefix="rssim-cal-") as tmp:
        data = args.dataset
        t0 = time.perf_counter()
        if data is None:
            data = Path(tmp) / "data"
            generate(data, args.quick)
        gen_s = time.perf_counter() - t0
        pairs = find_pairs(data, "bsrscd")
        result = {
            "benchmark": "calibration_instrument",
            "quick": args.quick,
            "pairs": len(pairs),
            "generate_s": round(gen_s, 1),
            "machine": f"{platform.machine()}, {platform.processor() or '?'}",
        }
        for method in FLOW_METHODS:
            t = time.perf_counter()
            fig = measure(pairs, method)
            seconds = (time.perf_counter() - t) / len(pairs)
            m = np.array([f["p95"] for f in fig["per_frame_measured"]])
            g = np.array([f["p95"] for f in fig["per_frame_ground_truth"]])
            row = {
                "median_p95_ratio": round(float(np.median(m) / np.median(g)), 3),
                "median_p50_ratio": round(
                    fig["measured"]["per_frame_p50"]["q50"]
                    / fig["ground_truth"]["per_frame_p50"]["q50"],
                    3,
                ),
                "mean_abs_p95_error": round(float(np.mean(np.abs(m / g - 1))), 3),
                "s_per_pair": round(seconds, 3),
            }
            result[method] = row
            print(
                f"{method:5s} median p95 ratio {row['median_p95_ratio']:.3f}  p50 ratio "
                f"{row['median_p50_ratio']:.3f}  mean |p95 error| {row['mean_abs_p95_error']:.3f}  "
                f"{seconds:.2f} s/pair",
                flush=True,
            )
        result["true_median_p95_at_640"] = fig["ground_truth"]["per_frame_p95"]["q50"]
    print(json.dumps(result))


if __name__ == "__main__":
    main()
