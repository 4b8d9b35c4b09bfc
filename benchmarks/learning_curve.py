"""Learning curve: does a corrector's score on held-out data rise as it trains, beyond the
spread of its seeds?

    python benchmarks/learning_curve.py --config CFG --out DIR --every K \
        --test NAME=ROOT[:SPLIT] [--test ...] [--seeds 7,8,9] [--until S] [--quick]

For each seed (``[train] seed`` of CFG replaced; default: CFG's own), trains CFG
(`jcd train`) in stretches of K steps -- a stretch resumes the last, which gives the
weights of one uninterrupted run (`jcd.train`) -- and scores the fresh model and the
checkpoint after each stretch on every test set by the published protocol
(`jcd.evaluate`): PSNR, the classical unroll's and the oracle warp's PSNR on the same
frames, and the share of the unroll-to-oracle gap the corrector closes
(`jcd.oracle.gap_share`).  ``--until S`` stops after step S (the schedule stays CFG's).
Each seed's run lives in DIR/seed_<s>/ and a rerun continues it; the scores are kept in
DIR/seed_<s>/scores.json.  Writes DIR/curve.csv (one row per seed, step and set) and
DIR/curve.png (the mean over seeds, their range shaded); the last line is one JSON
object {"seeds": [...], "steps": [...], "sets": {name: {"psnr_mean": [...],
"psnr_spread": [...] (max - min over seeds), "gap_share_mean": [...], "unroll_psnr": u,
"oracle_psnr": o}}, "wall_s": s}.  ``--quick``: 2 stretches of at most 5 steps.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jcd import checkpoint  # noqa: E402
from jcd.config import load_config, to_toml  # noqa: E402
from jcd.correctors import build_model  # noqa: E402
from jcd.evaluate import evaluate  # noqa: E402
from jcd.train import build_loader, train  # noqa: E402

KEPT = ("psnr", "unroll_psnr", "oracle_psnr", "gap_share")


def parse_test(text: str) -> tuple[str, str, str]:
    """NAME=ROOT[:SPLIT] -> (name, root, split)."""
    name, sep, rest = text.partition("=")
    if not sep or not name or not rest:
        raise SystemExit(f"--test {text!r}: want NAME=ROOT[:SPLIT]")
    root, _, split = rest.partition(":")
    return name, root, split or "test"


def score(ckpt: Path, tests: list[tuple[str, str, str]]) -> dict:
    out = {}
    for name, root, split in tests:
        with tempfile.TemporaryDirectory() as tmp:
            summary = evaluate(ckpt, root, split, out=tmp)
        out[name] = {k: summary[k] for k in KEPT}
    return out


def curve(config: Path, folder: Path, stops: list[int], tests) -> list[tuple[int, dict]]:
    """[(step, {set: scores})] of one seed's run in ``folder``, continuing a rerun."""
    folder.mkdir(parents=True, exist_ok=True)
    done_path = folder / "scores.json"
    done = (
        {int(k): v for k, v in json.loads(done_path.read_text()).items()}
        if done_path.is_file()
        else {}
    )
    if 0 not in done:
        cfg = load_config(config)
        fresh = folder / "fresh.pt"
        checkpoint.save_weights(fresh, build_model(cfg.model, cfg.corrector), torch.float32)
        done[0] = score(fresh, tests)
        done_path.write_text(json.dumps(done))
    for stop in stops:
        if stop in done:
            continue
        run = folder / "run"
        resume = (run / "checkpoint.pt").is_file()
        ckpt = train(
            config, run, resume=resume, max_steps=stop, progress=False, overwrite=not resume
        )
        done[stop] = score(ckpt, tests)
        done_path.write_text(json.dumps(done))
        print(
            f"{folder.name} step {stop}: "
            + ", ".join(
                f"{n} {s['psnr']:.2f} dB (gap share {s['gap_share'] or 0:+.0%})"
                for n, s in done[stop].items()
            ),
            file=sys.stderr,
            flush=True,
        )
    return sorted((s, v) for s, v in done.items() if s == 0 or s in stops)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--every", type=int, default=200, help="steps between scores")
    ap.add_argument("--until", type=int, default=0, help="the last step scored (0: the run's end)")
    ap.add_argument("--test", action="append", required=True, help="NAME=ROOT[:SPLIT]")
    ap.add_argument("--seeds", default="", help="comma-separated [train] seeds (default: CFG's)")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    tests = [parse_test(t) for t in a.test]
    cfg = load_config(a.config)
    seeds = [int(s) for s in a.seeds.split(",") if s] or [cfg.train.seed]
    total = cfg.train.epochs * len(build_loader(cfg, 0, 1)[2])
    last = min(total, a.until) if a.until > 0 else total
    every = min(a.every, 5) if a.quick else a.every
    stops = list(range(every, last + 1, every))[: 2 if a.quick else None] or [last]
    t0 = time.perf_counter()
    a.out.mkdir(parents=True, exist_ok=True)
    runs = {}
    for seed in seeds:
        config = a.out / f"seed_{seed}.toml"
        config.write_text(
            to_toml(dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, seed=seed)))
        )
        runs[seed] = curve(config, a.out / f"seed_{seed}", stops, tests)
    steps = [s for s, _ in runs[seeds[0]]]
    with open(a.out / "curve.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["seed", "step", "set", *KEPT])
        for seed, rows in runs.items():
            for step, sets in rows:
                for n, s in sets.items():
                    w.writerow([seed, step, n, *(s[k] for k in KEPT)])
    result: dict = {"seeds": seeds, "steps": steps, "sets": {}}
    for n, _, _ in tests:
        psnr = np.array([[sets[n]["psnr"] for _, sets in rows] for rows in runs.values()])
        share = np.array(
            [[sets[n]["gap_share"] or 0.0 for _, sets in rows] for rows in runs.values()]
        )
        first = runs[seeds[0]][0][1][n]
        result["sets"][n] = {
            "psnr_mean": [round(float(v), 3) for v in psnr.mean(0)],
            "psnr_spread": [round(float(v), 3) for v in psnr.max(0) - psnr.min(0)],
            "gap_share_mean": [round(float(v), 4) for v in share.mean(0)],
            "unroll_psnr": round(first["unroll_psnr"], 3),
            "oracle_psnr": round(first["oracle_psnr"], 3),
        }
    plot(
        steps,
        result,
        a.out / "curve.png",
        f"{a.config.name}, seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}",
        runs,
    )
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(result))


def plot(steps, result: dict, png: Path, title: str, runs: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(result["sets"])
    fig, axes = plt.subplots(1, len(names), figsize=(4.4 * len(names), 3.3), dpi=100, squeeze=False)
    for ax, n in zip(axes[0], names):
        psnr = np.array([[sets[n]["psnr"] for _, sets in rows] for rows in runs.values()])
        ax.fill_between(steps, psnr.min(0), psnr.max(0), alpha=0.25, label="range over seeds")
        ax.plot(steps, psnr.mean(0), "o-", ms=3, label="corrector (mean)")
        ax.axhline(
            result["sets"][n]["unroll_psnr"], color="grey", ls="--", label="classical unroll"
        )
        ax.axhline(
            result["sets"][n]["oracle_psnr"], color="grey", ls=":", label="oracle (a measurement)"
        )
        ax.set_xlabel("step")
        ax.set_ylabel("PSNR (dB)")
        ax.set_title(n)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)


if __name__ == "__main__":
    main()
