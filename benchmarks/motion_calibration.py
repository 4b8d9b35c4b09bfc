"""The generator's motion against real RS street pairs (issue #11), and the fit round trip.

    python benchmarks/motion_calibration.py [--quick] [--plot PNG]

1. **Defaults**: the ground-truth per-frame p50 and p95 |rs_to_gs| (at 640 px wide) of
   default-config streets (`rssim.dataset.measure.fit.probe_motion`: geometry only), their
   quantiles over frames, against the real pairs' figures (issue #11: per-frame p95 11-22
   px, median 16; per-frame median 3-11 px, median 8).  ``--plot`` writes the histogram
   that docs/calibration.md and the README show.
2. **Round trip**: `fit_motion_scale` to a target median p95 of 30 px on one set of
   seeds, then the fitted config probed on *other* seeds: how close it lands.

Full run: 48 streets x 2 frames at 64x48, fit on 8 seeds, checked on 16.  ``--quick``
(under 60 s): 8 streets, fit on 3 seeds, checked on 4, at 48x36.  Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

REAL = {
    "p95": (11.0, 16.0, 22.0),
    "p50": (3.0, 8.0, 11.0),
}  # issue #11: low, median, high (px at 640)


def plot(probes: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, stat in zip(axes, ("p50", "p95")):
        values = [p[stat] for p in probes]
        lo, med, hi = REAL[stat]
        ax.axvspan(lo, hi, color="tab:orange", alpha=0.2, label="real pairs: range")
        ax.axvline(med, color="tab:orange", label="real pairs: median")
        ax.hist(
            values,
            bins=np.linspace(0, max(values) * 1.05, 30),
            alpha=0.7,
            color="tab:blue",
            label=f"rssim defaults ({len(values)} frames)",
        )
        ax.axvline(np.median(values), color="tab:blue", ls="--", label="rssim: median")
        ax.set_title(
            f"per-frame {'median' if stat == 'p50' else 'p95'} |RS->GS| at 640 px", fontsize=10
        )
        ax.set_xlabel("pixels")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--plot", type=Path, default=None)
    args = ap.parse_args()
    from rssim.dataset.config import GenerateConfig
    from rssim.dataset.measure.fit import fit_motion_scale, probe_motion, scaled_config
    from rssim.dataset.measure.instrument import summarize

    size, n, fit_seeds, check_seeds = ((48, 36), 8, 3, 4) if args.quick else ((64, 48), 48, 8, 16)
    config = GenerateConfig()
    t = time.perf_counter()
    probes = probe_motion(config, list(range(n)), size, 2)
    defaults = summarize(probes)
    probe_s = time.perf_counter() - t
    if args.plot:
        plot(probes, args.plot)
    target = 30.0
    t = time.perf_counter()
    scale, _ = fit_motion_scale(config, target, list(range(1000, 1000 + fit_seeds)), size, 2)
    check = summarize(
        probe_motion(scaled_config(config, scale), list(range(2000, 2000 + check_seeds)), size, 2)
    )
    result = {
        "benchmark": "motion_calibration",
        "quick": args.quick,
        "size": list(size),
        "streets": n,
        "defaults": defaults,
        "probe_s_per_street": round(probe_s / n, 2),
        "fit": {
            "target_median_p95": target,
            "scale": round(scale, 4),
            "fit_seeds": fit_seeds,
            "check_seeds": check_seeds,
            "check_median_p95": check["per_frame_p95"]["q50"],
            "fit_and_check_s": round(time.perf_counter() - t, 1),
        },
        "machine": f"{platform.machine()}, {platform.processor() or '?'}",
    }
    d = defaults
    print(
        f"defaults: median p95 {d['per_frame_p95']['q50']:.1f} px (real 16), p95 of p95 "
        f"{d['per_frame_p95']['q95']:.1f}, median p50 {d['per_frame_p50']['q50']:.1f} (real 8)",
        flush=True,
    )
    print(
        f"fit to {target:g}: scale {scale:.3f}, on other seeds {check['per_frame_p95']['q50']:.1f}",
        flush=True,
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
