"""The written outcome of a `jcd study`: tables, charts, training curves, example sheets.

* ``results.md``: one table per metric (PSNR dB, SSIM, LPIPS when its weights are local),
  rows the arms and the identity (input vs target), columns the test sets; then, for
  each arm, what it loses off its own recipe (mean over the other generated/dataset test
  sets of its PSNR drop relative to that set's own arm).
* ``results.csv``: one row per (arm, test set) with frames and every metric.
* ``bars.png``: PSNR per test set, one bar per arm and the identity.
* ``curves.png``: training PSNR against step of every arm (and of the identity-init
  ablation when the study has one).
* ``sheets/<test>.png``: the first scored frame of each test set: input, each arm's
  output, target.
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


def write_report(study, scores: dict, ablation: Path | None) -> Path:
    out = study.out
    arms = [a.name for a in study.scored_arms]
    tests = study.test_targets()
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["arm", "test", "frames", "psnr", "ssim", "lpips"])
        for t in tests:
            s = scores[(arms[0], t.name)]
            w.writerow(
                [
                    "identity",
                    t.name,
                    s["frames"],
                    s["input_psnr"],
                    s["input_ssim"],
                    s["input_lpips"],
                ]
            )
            w.writerow(
                ["oracle", t.name, s["frames"], s.get("oracle_psnr"), s.get("oracle_ssim"), None]
            )
            for a in arms:
                s = scores[(a, t.name)]
                w.writerow([a, t.name, s["frames"], s["psnr"], s["ssim"], s["lpips"]])
    lines = [
        "# Study results",
        "",
        f"Every arm: the same model ({_model_line(study)}), {study.cfg.study.steps} steps (finetune arms: "
        f"their own), seed {study.cfg.study.seed}.  Scored with the published protocol (jcd test).",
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
                + " | ".join(_fmt(scores[(a, t.name)][key], digits) for t in tests)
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
        shares = [scores[(a, t.name)].get("gap_share") for t in tests]
        lines.append(
            f"| {a} | "
            + " | ".join("n/a" if v is None else f"{100 * v:.0f} %" for v in shares)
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
        ax.bar(np.arange(len(tests)) + (i - (len(rows) - 1) / 2) * width, vals, width, label=r)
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
    runs = [(a.name, study.arm_folder(a)) for a in study.scored_arms if a.kind != "classical"]
    if ablation is not None:
        runs.append((f"{study.cfg.arms[0].name}, default init", ablation))
    for name, folder in runs:
        rows = list(csv.DictReader(open(folder / "scalars.csv")))
        if rows:
            ax.plot(
                [int(r["step"]) for r in rows],
                [float(r["psnr"]) for r in rows],
                label=name,
                ls="--" if "default init" in name else "-",
            )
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
