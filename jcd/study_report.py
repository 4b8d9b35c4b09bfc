"""The written outcome of a `jcd study`: tables, charts, training curves, example sheets.

* ``results.md``: one table per metric (PSNR dB, SSIM, LPIPS when its weights are local),
  rows the arms and the identity (input vs target), columns the test sets; then, for
  each arm, what it loses off its own recipe (mean over the other generated/dataset test
  sets of its PSNR drop relative to that set's own arm).  Trained over several seeds, a
  learned arm's cell is the mean over its seeds and, in brackets, their range (max - min):
  a difference between two arms is only worth calling when it exceeds both ranges.
* ``results.csv``: one row per (arm, seed, test set) with frames and every metric; over
  several seeds also a ``mean`` row per (arm, test set) (the identity, the oracle and the
  classical arm have no seed).
* ``bars.png``: PSNR per test set, one bar per arm (its seeds' mean, the range as an
  error bar) and the identity.
* ``curves.png``: training PSNR against step of every run (and of the identity-init
  ablation when the study has one).
* ``sheets/<test>.png``: the first scored frame of each test set: input, each arm's
  output (its first seed), target.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

METRICS = (("psnr", "PSNR (dB)", 2), ("ssim", "SSIM", 3), ("lpips", "LPIPS", 3))


def _fmt(v, digits: int) -> str:
    if v is None:
        return "n/a"
    return "inf" if math.isinf(v) else f"{v:.{digits}f}"


SEEDED = ("psnr", "ssim", "lpips", "gap_share")


def over_seeds(runs: list[dict]) -> dict:
    """One arm's summaries on one test set, one per seed -> the first with each metric of
    `SEEDED` the seeds' mean (None where a seed has none), and ``<metric>_min`` /
    ``_max`` and ``seeds`` added."""
    out = dict(runs[0], seeds=len(runs))
    for key in SEEDED:
        vals = [r.get(key) for r in runs]
        if any(v is None for v in vals):
            out[key] = None
            continue
        x = np.array(vals, dtype=np.float64)
        out.update(
            {key: float(x.mean()), f"{key}_min": float(x.min()), f"{key}_max": float(x.max())}
        )
    return out


def _cell(s: dict, key: str, digits: int, scale: float = 1.0, unit: str = "") -> str:
    """A table cell: the value, and over several seeds their range (max - min) in brackets."""
    v = s.get(key)
    if v is None:
        return "n/a"
    text = _fmt(scale * v, digits) + unit
    if s.get("seeds", 1) > 1 and f"{key}_min" in s:
        text += f" ({_fmt(scale * (s[f'{key}_max'] - s[f'{key}_min']), digits)})"
    return text


def write_report(study, runs: dict, ablation: Path | None) -> Path:
    """``runs``: (arm, seed, test) -> summary (`jcd.evaluate.evaluate`); seed None for the
    classical arm."""
    out = study.out
    arms = [a.name for a in study.scored_arms]
    tests = study.test_targets()
    # each arm's seeds in the config's order (the classical arm has one run, seed None)
    seeds_of = {a: [k for k in (None, *study.seeds) if (a, k, tests[0].name) in runs] for a in arms}
    scores = {
        (a, t.name): over_seeds([runs[(a, k, t.name)] for k in seeds_of[a]])
        for a in arms
        for t in tests
    }
    several = len(study.seeds) > 1
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["arm", "seed", "test", "frames", "psnr", "ssim", "lpips"])
        for t in tests:
            s = scores[(arms[0], t.name)]
            w.writerow(
                [
                    "identity",
                    "",
                    t.name,
                    s["frames"],
                    s["input_psnr"],
                    s["input_ssim"],
                    s["input_lpips"],
                ]
            )
            w.writerow(
                [
                    "oracle",
                    "",
                    t.name,
                    s["frames"],
                    s.get("oracle_psnr"),
                    s.get("oracle_ssim"),
                    None,
                ]
            )
            for a in arms:
                rows = [(k, runs[(a, k, t.name)]) for k in seeds_of[a]]
                if several and seeds_of[a] != [None]:
                    rows.append(("mean", scores[(a, t.name)]))
                for k, s in rows:
                    w.writerow(
                        [
                            a,
                            "" if k is None else k,
                            t.name,
                            s["frames"],
                            s["psnr"],
                            s["ssim"],
                            s["lpips"],
                        ]
                    )
    seed_text = (
        f"seeds {', '.join(map(str, study.seeds))} (each cell: the mean over the seeds and, "
        "in brackets, their range)"
        if several
        else f"seed {study.seeds[0]}"
    )
    lines = [
        "# Study results",
        "",
        f"Every arm: the same model ({_model_line(study)}), {study.cfg.study.steps} steps (finetune arms: "
        f"their own), {seed_text}.  Scored with the published protocol (jcd test).",
        "",
        *_own_tables(study),
    ]
    for key, title, digits in METRICS:
        if all(scores[(a, t.name)][key] is None for a in arms for t in tests):
            note = scores[(arms[0], tests[0].name)].get("lpips_note", "")
            lines += [f"{title}: not available ({note}).", ""]
            continue
        lines += [
            f"## {title}",
            "",
            "| arm | " + " | ".join(t.name for t in tests) + " |",
            "|---|" + "---|" * len(tests),
        ]
        lines.append(
            "| identity (input) | "
            + " | ".join(_fmt(scores[(arms[0], t.name)][f"input_{key}"], digits) for t in tests)
            + " |"
        )
        if f"oracle_{key}" in scores[(arms[0], tests[0].name)]:
            lines.append(
                "| oracle warp (a measurement: it reads the target) | "
                + " | ".join(
                    _fmt(scores[(arms[0], t.name)][f"oracle_{key}"], digits) for t in tests
                )
                + " |"
            )
        for a in arms:
            lines.append(
                f"| {a} | "
                + " | ".join(_cell(scores[(a, t.name)], key, digits) for t in tests)
                + " |"
            )
        lines.append("")
    lines += [
        "## Share of the unroll-to-oracle gap closed (PSNR)",
        "",
        "(arm - classical unroll) / (oracle - classical unroll), each on its test set; the "
        "oracle warps the current RS frame by rssim's exact rs_to_gs where the set has it, "
        "else by DIS flow from the target (jcd/oracle.py).",
        "",
        "| arm | " + " | ".join(t.name for t in tests) + " |",
        "|---|" + "---|" * len(tests),
    ]
    for a in arms:
        lines.append(
            f"| {a} | "
            + " | ".join(_cell(scores[(a, t.name)], "gap_share", 0, 100, " %") for t in tests)
            + " |"
        )
    lines.append("")
    own = {t.name for t in tests if t.name in arms}
    if len(own) > 1:
        lines += [
            "## Off its own recipe",
            "",
            "Mean PSNR drop (dB) of each arm against the arm trained on that test set's own recipe, "
            "over the other arms' test splits:",
            "",
            "| arm | mean drop (dB) |",
            "|---|---|",
        ]
        for a in arms:
            drops = [scores[(t, t)]["psnr"] - scores[(a, t)]["psnr"] for t in own if t != a]
            lines.append(f"| {a} | {np.mean(drops):.2f} |" if drops else f"| {a} | n/a |")
        lines.append("")
    frames = {t.name: scores[(arms[0], t.name)]["frames"] for t in tests}
    lines.append("Frames scored: " + ", ".join(f"{k} {v}" for k, v in frames.items()) + ".")
    (out / "results.md").write_text("\n".join(lines) + "\n")
    _bars(scores, arms, tests, out / "bars.png")
    _curves(study, ablation, out / "curves.png")
    _sheets(study, tests, out / "sheets")
    return out / "results.md"


def _model_line(study) -> str:
    m, d = study.cfg.training.model, study.cfg.training.data
    base = study.cfg.training.corrector.base
    return (
        f"JCD width {m.width:g}{', single warp' if m.single_warp else ''}, corrector base {base}, "
        f"{d.crop[0]}x{d.crop[1]} crops, batch {d.batch_size}"
    )


def _own_tables(study) -> list[str]:
    """One line per arm whose [[arms]] entry sets its own training keys."""
    lines = [
        f"- {a.name}: "
        + ", ".join(f"{k} = {v}" for table in a.own_tables().values() for k, v in table.items())
        for a in study.scored_arms
        if any(a.own_tables().values())
    ]
    return ["Arms with their own training keys:", "", *lines, ""] if lines else []


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _bars(scores, arms, tests, path: Path) -> None:
    plt = _plt()
    rows = ["identity"] + arms
    fig, ax = plt.subplots(figsize=(max(5, 1.6 * len(tests) * len(rows) / 3), 3.4), dpi=100)
    width = 0.8 / len(rows)
    for i, r in enumerate(rows):
        vals = [
            scores[(arms[0] if r == "identity" else r, t.name)][
                "input_psnr" if r == "identity" else "psnr"
            ]
            for t in tests
        ]
        # over seeds: from the lowest seed's score to the highest
        spread = np.array(
            [
                [0.0, 0.0]
                if r == "identity" or scores[(r, t.name)].get("psnr") is None
                else [
                    scores[(r, t.name)]["psnr"] - scores[(r, t.name)]["psnr_min"],
                    scores[(r, t.name)]["psnr_max"] - scores[(r, t.name)]["psnr"],
                ]
                for t in tests
            ]
        ).T
        ax.bar(
            np.arange(len(tests)) + (i - (len(rows) - 1) / 2) * width,
            vals,
            width,
            yerr=spread if spread.any() else None,
            label=r,
        )
    ax.set_xticks(np.arange(len(tests)), [t.name for t in tests])
    ax.set_ylabel("PSNR (dB)")
    lo = min(scores[(arms[0], t.name)]["input_psnr"] for t in tests)
    ax.set_ylim(max(0, lo - 3), None)
    ax.set_title("test set (columns) x arm (bars)", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _curves(study, ablation: Path | None, path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.4), dpi=100)
    learned = [a for a in study.scored_arms if a.kind != "classical"]
    # one colour an arm; its seeds' runs share it (the first labelled with the arm)
    runs = [
        (a.name if j == 0 else None, f"C{i % 10}", "-", study.arm_folder(a, k))
        for i, a in enumerate(learned)
        for j, k in enumerate(study.seeds)
    ]
    if ablation is not None:
        runs.append((f"{study.cfg.arms[0].name}, default init", "C0", "--", ablation))
    for name, colour, style, folder in runs:
        rows = list(csv.DictReader(open(folder / "scalars.csv")))
        if rows:
            ax.plot(
                [int(r["step"]) for r in rows],
                [float(r["psnr"]) for r in rows],
                label=name,
                color=colour,
                ls=style,
                lw=0.8,
                alpha=0.8,
            )
    if len(study.seeds) > 1:
        ax.set_title(f"seeds {', '.join(map(str, study.seeds))}: one colour an arm", fontsize=9)
    ax.set_xlabel("step")
    ax.set_ylabel("training batch PSNR (dB)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _sheets(study, tests, folder: Path) -> None:
    """Input | each arm | target on the first scored frame of every test set."""
    from PIL import Image, ImageDraw

    from . import checkpoint
    from .data import RSCDWindows, scan
    from .evaluate import restore
    from .metrics import to_uint8
    from .unroll import ClassicalUnroll

    folder.mkdir(exist_ok=True)
    trained = {
        a.name: checkpoint.model_from(checkpoint.load(study.arm_folder(a) / "weights.pt")).eval()
        for a in study.scored_arms
        if a.kind != "classical"
    }
    for t in tests:
        item = RSCDWindows(
            scan(t.root, t.split, t.layout, t.readout_direction, t.readout_ratio),
            frames=study.window,
        )[0]
        models = {
            a.name: trained.get(a.name) or ClassicalUnroll(t.readout_ratio, study.window)
            for a in study.scored_arms
        }
        tiles = [("input", to_uint8(item["frames"][1]))]
        tiles += [
            (
                name,
                to_uint8(
                    restore(m, item["frames"], item["time_map"], float(item["readout_ratio"]))
                ),
            )
            for name, m in models.items()
        ]
        tiles.append(("target", to_uint8(item["target"])))
        h, w = tiles[0][1].shape[:2]
        sheet = Image.new("RGB", (w * len(tiles), h + 14), "white")
        draw = ImageDraw.Draw(sheet)
        for i, (name, img) in enumerate(tiles):
            sheet.paste(Image.fromarray(img), (i * w, 14))
            draw.text((i * w + 3, 1), name, fill="black")
        sheet.save(folder / f"{t.name}.png")
