"""What rolling shutter costs on top of plain Mitsuba, and what it saves over frame averaging.

    python benchmarks/render_overhead.py [--quick] [--ratios-only]

Figures (all ratios measured in one run, JIT warm-up excluded):

* ``rs_vs_plain_time_ratio``: rssim ``rs_blur`` of the demo street with ego-motion only
  (cars held still) against ``mi.render`` through a built-in ``perspective`` sensor, same
  resolution and samples per pixel.
* ``rs_objects_vs_plain_time_ratio``: the same with the two cars moving, exact per ray
  (rssim's path integrator, one pass); ``rs_objects_slices_vs_plain_time_ratio``: the
  cars by time slices through Mitsuba's integrator (the method before exact motion).
* ``equal_error_speedup_vs_frame_averaging``: with the cars moving, at equal RMSE
  against a converged rssim reference, the time of the best frame-averaging baseline (N
  global-shutter sub-frames over the frame's span at s spp each, rendered by the same
  one-pass kernel, every line averaging the sub-frames inside its window) over rssim's
  time.  rssim's spp is the smallest reaching ``TARGET_RMSE`` (where sub-frame baselines
  have converged their own noise).  A lower bound ("reached": false) when no tried
  baseline reaches rssim's error.

The last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SCENE = ROOT / "scenes" / "demo_street" / "demo_street.xml"
FRAME = 2
#: the error level of the equal-error comparison (linear radiance RMSE)
TARGET_RMSE = 0.02


def best_time(fn, repeats: int) -> tuple[float, object]:
    out, best = None, float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def rmse(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, np.float64) - b) ** 2)))


def frame_averaging(renderer, stream, frame, n_sub, spp_sub, seed=11):
    """Baseline: n_sub GS sub-frames evenly over the span, averaged per line window."""
    from rssim.description.timing import STREAMS

    timing = renderer.desc.sensor.timing
    start, end = timing.windows(STREAMS[stream], frame)
    line = renderer.pixel_line
    t0, t1 = float(start[line].min()), float(end[line].max())
    taus = t0 + (np.arange(n_sub) + 0.5) / n_sub * (t1 - t0)
    acc = np.zeros((len(line), 3))
    count = np.zeros(len(line))
    nearest = np.full(len(line), np.inf)
    fallback = np.zeros((len(line), 3))
    for j, tau in enumerate(taus):
        img = renderer.render_instant(float(tau), spp_sub, seed + j).image.reshape(-1, 3)
        inside = (start[line] <= tau) & (tau <= end[line])
        acc[inside] += img[inside]
        count[inside] += 1
        dist = np.abs(tau - (start[line] + end[line]) / 2)
        closer = dist < nearest
        fallback[closer], nearest[closer] = img[closer], dist[closer]
    out = np.where(count[:, None] > 0, acc / np.maximum(count, 1)[:, None], fallback)
    return out.reshape(*renderer.shape, 3)


def equal_error(q: bool, repeats: int) -> dict:
    """Figure 3: rssim against the best frame-averaging baseline at TARGET_RMSE."""
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    # moving objects, a smaller image
    ew, eh = (64, 48) if q else (320, 240)
    spp_ref = 256 if q else 1024
    small = Renderer(load_scene_description(SCENE, {"width": str(ew), "height": str(eh)}))
    reference = small.render("rs_blur", FRAME, spp_ref, 12345).image
    for spp_rs in (4, 8, 16, 32, 64):
        if rmse(small.render("rs_blur", FRAME, spp_rs, 1).image, reference) <= TARGET_RMSE:
            break
    t_rs, est = best_time(lambda: small.render("rs_blur", FRAME, spp_rs, 1), repeats)
    err_rs = rmse(est.image, reference)
    grid = [
        (n, s)
        for n in ((4, 8) if q else (8, 16, 32, 64, 128))
        for s in ((4,) if q else (1, 4, 16))
        if n * s <= 1024
    ]
    tried = []
    small.render_instant(0.1, 1, 0)
    for n_sub, spp_sub in grid:
        t_b, img = best_time(
            lambda n=n_sub, s=spp_sub: frame_averaging(small, "rs_blur", FRAME, n, s), 1
        )
        tried.append(
            {
                "sub_frames": n_sub,
                "spp_per_sub_frame": spp_sub,
                "seconds": t_b,
                "rmse": rmse(img, reference),
            }
        )
    ok = [t for t in tried if t["rmse"] <= err_rs]
    if ok:
        best = min(ok, key=lambda t: t["seconds"])
        speedup, reached = best["seconds"] / t_rs, True
    else:
        best = min(tried, key=lambda t: t["rmse"])
        speedup, reached = max(t["seconds"] for t in tried) / t_rs, False

    return {
        "equal_error": {
            "size": f"{ew}x{eh}",
            "target_rmse": TARGET_RMSE,
            "object_motion": small.method,
            "reference_spp": spp_ref,
            "rssim_spp": spp_rs,
            "rssim_seconds": t_rs,
            "rssim_rmse": err_rs,
            "baselines": tried,
            "matched_baseline": best,
            "reached": reached,
        },
        "equal_error_speedup_vs_frame_averaging": speedup,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="reduced sizes, under a minute")
    ap.add_argument(
        "--ratios-only", action="store_true", help="figures 1-2 only (skip the equal-error grid)"
    )
    args = ap.parse_args()

    from rssim.variant import select_variant

    variant = select_variant()
    from rssim.backend.reference import perspective_scene, render_perspective
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    q = args.quick
    w, h = (160, 120) if q else (640, 480)
    spp = 4 if q else 16
    repeats = 2 if q else 5
    size = {"width": str(w), "height": str(h)}

    # 1-2. ego-motion only / with moving objects vs plain Mitsuba, interleaved so that
    # drift in the machine's speed hits all three alike (this VM's speed varies).
    desc = load_scene_description(SCENE, size)
    ego = load_scene_description(SCENE, size)
    ego.objects = {}
    rs_ego, rs_obj = Renderer(ego), Renderer(desc)
    rs_slices = Renderer(desc, object_motion="slices")
    plain = perspective_scene(desc, desc.sensor.timing.frame_time(FRAME))
    jobs = {
        "rs": lambda: rs_ego.render("rs_blur", FRAME, spp, 0),
        "plain": lambda: render_perspective(plain, spp),
        "objects": lambda: rs_obj.render("rs_blur", FRAME, spp, 0),
        "slices": lambda: rs_slices.render("rs_blur", FRAME, spp, 0),
    }
    for job in jobs.values():  # JIT warm-up
        job()
    times, outs = {k: float("inf") for k in jobs}, {}
    for _ in range(repeats):
        for k, job in jobs.items():
            t, outs[k] = best_time(job, 1)
            times[k] = min(times[k], t)
    t_ego, t_plain, t_obj = times["rs"], times["plain"], times["objects"]
    passes = outs["slices"].passes

    result = {
        "benchmark": "render_overhead",
        "quick": q,
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "variant": variant,
        },
        "size": f"{w}x{h}",
        "spp": spp,
        "plain_seconds": t_plain,
        "rs_seconds": t_ego,
        "rs_objects_seconds": t_obj,
        "rs_objects_slices_seconds": times["slices"],
        "rs_objects_slices_passes": passes,
        "rs_vs_plain_time_ratio": t_ego / t_plain,
        "rs_objects_vs_plain_time_ratio": t_obj / t_plain,
        "rs_objects_slices_vs_plain_time_ratio": times["slices"] / t_plain,
    }
    if not args.ratios_only:
        result.update(equal_error(q, repeats))
    print(json.dumps(result))


if __name__ == "__main__":
    main()
