"""Learning curve: does a corrector's score on held-out data rise as it trains?

    python benchmarks/learning_curve.py --config CFG --out DIR --every K \
        --test NAME=ROOT[:SPLIT] [--test ...] [--quick]

Trains ``CFG`` (`jcd train`) in stretches of K steps (a stretch resumes the last: the same
weights as one uninterrupted run, `jcd.train`) and scores the checkpoint after each
stretch, and the fresh model at step 0, on every test set by the published protocol
(`jcd.evaluate`): PSNR, the classical unroll's and the oracle warp's PSNR on the same
frames, and the share of the unroll-to-oracle gap the corrector closes
(`jcd.oracle.gap_share`).  Writes DIR/curve.csv and DIR/curve.png; the last line is one
JSON object {"steps": [...], "sets": {name: {"psnr": [...], "gap_share": [...],
"unroll_psnr": u, "oracle_psnr": o}}, "wall_s": s}.  ``--quick`` trains 2 stretches of
at most 5 steps.  A learner learns when its held-out curve rises beyond the spread of its
seeds (run it once per seed: ``[train] seed``).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import torch  # noqa: E402

from jcd import checkpoint  # noqa: E402
from jcd.config import load_config  # noqa: E402
from jcd.correctors import build_model  # noqa: E402
from jcd.evaluate import evaluate  # noqa: E402
from jcd.train import build_loader, train  # noqa: E402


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
            out[name] = evaluate(ckpt, root, split, out=tmp)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--every", type=int, default=200, help="steps between scores")
    ap.add_argument("--test", action="append", required=True, help="NAME=ROOT[:SPLIT]")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    tests = [parse_test(t) for t in a.test]
    cfg = load_config(a.config)
    total = cfg.train.epochs * len(build_loader(cfg, 0, 1)[2])
    every = min(a.every, 5) if a.quick else a.every
    stops = list(range(every, total + 1, every))[: 2 if a.quick else None] or [total]
    t0 = time.perf_counter()
    a.out.mkdir(parents=True, exist_ok=True)
    fresh = a.out / "fresh.pt"
    checkpoint.save_weights(fresh, build_model(cfg.model, cfg.corrector), torch.float32)
    rows = [(0, score(fresh, tests))]
    for k, stop in enumerate(stops):
        ckpt = train(
            a.config, a.out / "run", resume=k > 0, max_steps=stop, progress=False, overwrite=k == 0
        )
        rows.append((stop, score(ckpt, tests)))
        print(
            f"step {stop}: "
            + ", ".join(
                f"{n} {s['psnr']:.2f} dB (gap share {s['gap_share'] or 0:+.0%})"
                for n, s in rows[-1][1].items()
            ),
            file=sys.stderr,
            flush=True,
        )
    with open(a.out / "curve.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step", "set", "psnr", "unroll_psnr", "oracle_psnr", "gap_share"])
        for step, sets in rows:
            for n, s in sets.items():
                w.writerow([step, n, s["psnr"], s["unroll_psnr"], s["oracle_psnr"], s["gap_share"]])
    plot(rows, a.out / "curve.png", a.config.name)
    result = {
        "steps": [s for s, _ in rows],
        "sets": {
            n: {
                "psnr": [round(sets[n]["psnr"], 3) for _, sets in rows],
                "gap_share": [sets[n]["gap_share"] for _, sets in rows],
                "unroll_psnr": round(rows[0][1][n]["unroll_psnr"], 3),
                "oracle_psnr": round(rows[0][1][n]["oracle_psnr"], 3),
            }
            for n, _, _ in tests
        },
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(result))


def plot(rows, png: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(rows[0][1])
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.2), dpi=100, squeeze=False)
    for ax, n in zip(axes[0], names):
        steps = [s for s, _ in rows]
        ax.plot(steps, [sets[n]["psnr"] for _, sets in rows], "o-", label="corrector")
        ax.axhline(rows[0][1][n]["unroll_psnr"], color="grey", ls="--", label="classical unroll")
        ax.axhline(
            rows[0][1][n]["oracle_psnr"], color="grey", ls=":", label="oracle (a measurement)"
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
