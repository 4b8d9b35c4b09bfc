"""Dataset throughput of `rssim generate`, and how it scales over local workers.

    python benchmarks/generate_throughput.py [--quick]

* ``pairs_per_min_per_core``: RS/GS frame pairs (rolling + global PNGs, EXRs, all ground
  truth) per minute per core, with one single-threaded worker, JIT compilation and scene
  building included (they are part of every sequence's cost).
* ``scaling_2_workers``: throughput of 2 single-threaded workers over 1 single-threaded
  worker, same sequences (goal >= 1.8).
* ``stages_seconds_per_pair``: the 1-worker run's seconds per pair in each stage of
  `rssim.wall_time` (street, scene_load, trace, kernel, denoise, ground_truth, camera,
  write) and the rest ("other").  An older ``--before`` tree reports no stages.
* ``--before CHECKOUT``: the same 1-worker run with another rssim source tree (e.g. a
  ``git worktree`` of an older commit) on ``PYTHONPATH``: seconds per pair before and
  after (the fine structure itself: benchmarks/street_detail.py).  ``--repeats R``
  interleaves R more pairs of 1-worker runs (after, before) and reports each pair's
  after/before ratio and their median: this VM's speed drifts by up to a third between
  runs minutes apart, so only ratios of neighbouring runs are read.

Full run: the default config (640x480, 16 multi-jittered spp, 50 frames), 2 sequences per measurement
(``--sequences``, ``--frames``, ``--size``, ``--spp`` override it, e.g. 2 x 10 frames).
``--quick``: 96x64, 4 spp, 2 frames, 2 sequences (about 85 s on a 2-core VM, over the
60-s budget: a sequence's set-up is ~15 s); ``--no-scaling`` skips the 2-worker run.  Each measurement is a fresh
`rssim generate` process into an empty folder, after a warm-up that renders one frame of
each of the same sequences (drjit's on-disk kernel cache).  The last line is one JSON
object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(
    out: Path, workers: int, args: list[str], code: Path = ROOT, stages: Path | None = None
) -> float:
    t = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(code)}
    if stages is not None:
        env["RSSIM_STAGES"] = str(stages)  # rssim.wall_time: one JSON line per sequence
    subprocess.run(
        [
            sys.executable,
            "-m",
            "rssim",
            "generate",
            str(out),
            "--workers",
            str(workers),
            "--threads",
            "1",
            "--no-progress",
            *args,
        ],
        check=True,
        cwd=code,
        capture_output=True,
        env=env,
    )
    return time.perf_counter() - t


def stage_breakdown(path: Path, total: float, pairs: int) -> dict:
    """Seconds per pair of each `rssim.wall_time` stage (summed over the run's sequences) and
    of the rest ("other": process start, imports, set-up, glue)."""
    sums: dict[str, float] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            for name, seconds in json.loads(line)["seconds"].items():
                sums[name] = sums.get(name, 0.0) + seconds
    out = {k: round(v / pairs, 3) for k, v in sorted(sums.items(), key=lambda kv: -kv[1])}
    out["other"] = round((total - sum(sums.values())) / pairs, 3)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--before",
        type=Path,
        default=None,
        metavar="CHECKOUT",
        help="another rssim tree to compare",
    )
    ap.add_argument("--sequences", type=int, default=None)
    ap.add_argument("--frames", type=int, default=None)
    ap.add_argument("--size", default=None, help="WxH (default: the config's, quick 96x64)")
    ap.add_argument("--spp", type=int, default=None)
    ap.add_argument("--no-scaling", action="store_true", help="skip the 2-worker run")
    ap.add_argument(
        "--repeats", type=int, default=0, help="with --before: more interleaved pairs of runs"
    )
    a = ap.parse_args()
    if a.quick:
        n, frames, args = 2, 2, ["--size", "96x64", "--spp", "4"]
    else:
        n, frames, args = 2, 50, []
    n, frames = a.sequences or n, a.frames or frames
    args = ["--sequences", str(n), "--frames", str(frames), *args]
    args += ["--size", a.size] if a.size else []
    args += ["--spp", str(a.spp)] if a.spp else []
    tmp = Path(tempfile.mkdtemp(prefix="rssim-bench-"))
    try:
        # drjit caches compiled kernels on disk (~/.drjit): warm it so that neither
        # measurement pays first-time LLVM compilation the other does not.  Each generated
        # sequence traces its own kernels (its objects), so the warm-up renders the same
        # sequences, one frame each.
        warm = [*args[:3], "1", *args[4:]]
        run(tmp / "warm", 2, warm)
        t1 = run(tmp / "w1", 1, args, stages=tmp / "stages.jsonl")
        breakdown = stage_breakdown(tmp / "stages.jsonl", t1, n * frames)
        t2 = None if a.no_scaling else run(tmp / "w2", 2, args)
        extra = {}
        if a.before is not None:
            run(tmp / "warm_before", 2, warm, a.before)
            t0 = run(tmp / "before", 1, args, a.before)
            ratios = [t1 / t0]
            for r in range(a.repeats):
                after = run(tmp / f"after_{r}", 1, args)
                ratios.append(after / run(tmp / f"before_{r}", 1, args, a.before))
            extra = {
                "seconds_per_pair_before": round(t0 / (n * frames), 3),
                "seconds_per_pair_after": round(t1 / (n * frames), 3),
                "after_over_before": [round(r, 3) for r in ratios],
                "after_over_before_median": round(float(sorted(ratios)[len(ratios) // 2]), 3),
            }
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    pairs = n * frames
    result = {
        "benchmark": "generate_throughput",
        "quick": a.quick,
        "sequences": n,
        "frames": frames,
        "args": args,
        "seconds_1_worker": round(t1, 2),
        "seconds_2_workers": t2 and round(t2, 2),
        "pairs_per_min_per_core": round(pairs / (t1 / 60), 3),
        "scaling_2_workers": t2 and round(t1 / t2, 3),
        "seconds_per_pair_1_worker": round(t1 / pairs, 3),
        "stages_seconds_per_pair": breakdown,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        **extra,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
