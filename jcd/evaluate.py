"""`jcd test`: the published evaluation protocol.

Full frames, a sliding 3-frame window, the first and last frame of every sequence not
scored (single-warp models: a 2-frame window (previous, current), only the first frame
not scored, so a pair ``rs_0, rs_1 -> gs_1`` scores its second frame; a 3-frame model
refuses pairs: it has no next frame to use); output clamped to [0, 1], x 255, rounded to
uint8; PSNR over RGB with no crop,
scikit-image SSIM (Gaussian, sigma 1.5, no sample covariance, range 255), LPIPS-Alex when
its weights are local.  The identity baseline (input vs ground truth) is always reported.
Writes ``results.md`` (a table like the paper's) and ``results.csv`` (one row per frame).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from . import checkpoint
from .config import resolve_device
from .data import DataError, RSCDWindows, scan
from .metrics import LPIPS, psnr, ssim, to_uint8
from .oracle import LABELS, gap_share, oracle
from .unroll import unroll_batch


def pad_to_multiple(x: torch.Tensor, m: int = 4) -> tuple[torch.Tensor, tuple[int, int]]:
    """Replicate-pad the last two dims of x up to multiples of m; returns (padded, (h, w))."""
    h, w = x.shape[-2:]
    ph, pw = (-h) % m, (-w) % m
    if ph or pw:
        lead = x.shape[:-3]
        x = F.pad(x.reshape(-1, *x.shape[-3:]), (0, pw, 0, ph), mode="replicate").reshape(
            *lead, x.shape[-3], h + ph, w + pw
        )
    return x, (h, w)


def forward_padded(
    model, frames: torch.Tensor, time_map: torch.Tensor, readout_ratio: float = 1.0
) -> tuple[dict, tuple[int, int]]:
    """One window of any H, W through the model, padded to its multiple of 4: (n, 3, H, W)
    frames (n = model.frames_needed), (1, H, W) time map, the camera's readout ratio ->
    (the model's outputs for a batch of one, padded; (H, W) to crop them back to)."""
    (fr, size), (tm, _) = pad_to_multiple(frames), pad_to_multiple(time_map)
    with torch.no_grad():
        return model(fr[None], tm[None], torch.tensor([float(readout_ratio)])), size


def restore(
    model, frames: torch.Tensor, time_map: torch.Tensor, readout_ratio: float = 1.0
) -> torch.Tensor:
    """(n, 3, H, W) frames (n = model.frames_needed), (1, H, W) time map, the camera's
    readout ratio -> (3, H, W) restored current frame, any H, W."""
    out, size = forward_padded(model, frames, time_map, readout_ratio)
    return out["images"][0][0, :, : size[0], : size[1]]


def evaluate(
    ckpt: str | Path | None,
    data: str | Path,
    split: str = "test",
    layout: str = "auto",
    out: str | Path = "eval",
    device: str = "cpu",
    save_frames: bool = False,
    readout_direction: str = "top_to_bottom",
    unroll_ratio: float | None = None,
    unroll_window: int = 2,
    readout_ratio: float = 1.0,
) -> dict:
    """Score ``ckpt`` -- or, with ``unroll_ratio`` r, the classical unroll
    (`jcd.unroll`, scored on ``unroll_window``-frame windows as a model of that many frames
    would be) -- on ``data``; writes results.md and results.csv into ``out``.
    ``readout_direction``, ``readout_ratio``: for sequences whose files record none
    (Fastec-RS, pairs; the ratio reaches the correctors that read it, `jcd.correctors`)."""
    device = resolve_device(device)
    out, data = Path(out), Path(data)
    if out.resolve() == data.resolve() or data.resolve() in out.resolve().parents:
        raise DataError(f"--out {out}: inside --data {data} (its files would join the dataset)")
    model, name = corrector(ckpt, unroll_ratio, device, unroll_window)
    dataset = RSCDWindows(
        scan(data, split, layout, readout_direction, readout_ratio), frames=model.frames_needed
    )
    if len(dataset):
        dataset[0]  # bad frames: one line before anything is written or LPIPS loads AlexNet
    lp = LPIPS(device)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    kinds: set[str] = set()
    for n in range(len(dataset)):
        item = dataset[n]
        pred = restore(
            model,
            item["frames"].to(device),
            item["time_map"].to(device),
            float(item["readout_ratio"]),
        ).cpu()
        gt, pr, inp = (
            to_uint8(item["target"]),
            to_uint8(pred),
            to_uint8(item["frames"][1]),
        )  # [1]: current
        # the two lines every table shows beside a corrector: the classical unroll and
        # the oracle warp (a measurement that reads the target, jcd.oracle)
        un = to_uint8(
            unroll_batch(
                item["frames"][0][None],
                item["frames"][1][None],
                item["time_map"][None],
                item["readout_ratio"].reshape(1),
            )[0]
        )
        warped, kind = oracle(item["frames"][1], item["target"], item["rs_to_gs"])
        orc = to_uint8(warped)
        kinds.add(kind)
        rows.append(
            {
                "sequence": item["sequence"],
                "frame": item["index"],
                "psnr": psnr(pr, gt),
                "ssim": ssim(pr, gt),
                "lpips": lp(pr, gt),
                "input_psnr": psnr(inp, gt),
                "input_ssim": ssim(inp, gt),
                "input_lpips": lp(inp, gt),
                "unroll_psnr": psnr(un, gt),
                "unroll_ssim": ssim(un, gt),
                "oracle_psnr": psnr(orc, gt),
                "oracle_ssim": ssim(orc, gt),
            }
        )
        if save_frames:
            from PIL import Image

            folder = out / "frames" / item["sequence"]
            folder.mkdir(parents=True, exist_ok=True)
            Image.fromarray(pr).save(folder / f"{item['index']:05d}.png")
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = {k: _mean([r[k] for r in rows]) for k in rows[0] if k not in ("sequence", "frame")}
    summary["frames"] = len(rows)
    summary["window"] = model.frames_needed
    summary["oracle"] = " and ".join(LABELS[k] for k in sorted(kinds))
    summary["gap_share"] = gap_share(
        summary["psnr"], summary["unroll_psnr"], summary["oracle_psnr"]
    )
    summary["lpips_note"] = "" if lp.available else lp.reason
    (out / "results.md").write_text(markdown_table(summary, name))
    return summary


def corrector(
    ckpt: str | Path | None, unroll_ratio: float | None, device, window: int = 2
) -> tuple:
    """(model, name for tables): the checkpoint's JCD, or the classical unroll with
    readout ratio ``unroll_ratio`` taking ``window``-frame windows."""
    if unroll_ratio is not None:
        from .unroll import ClassicalUnroll

        return ClassicalUnroll(unroll_ratio, window), f"classical unroll (r = {unroll_ratio:g})"
    assert ckpt is not None
    return checkpoint.model_from(checkpoint.load(ckpt), ckpt).to(device).eval(), Path(ckpt).name


def _mean(values):
    vals = [v for v in values if v is not None]
    if not vals:
        return None
    finite = [v for v in vals if math.isfinite(v)]
    return float(np.mean(finite)) if len(finite) == len(vals) else math.inf


def skipped(window: int) -> str:
    """Which frames a window of ``window`` frames cannot score."""
    return "first and last frame" if window == 3 else "first frame"


def markdown_table(s: dict, name: str) -> str:
    def fmt(v, digits):
        return "n/a" if v is None else ("inf" if math.isinf(v) else f"{v:.{digits}f}")

    lines = [
        "| method | PSNR (dB) | SSIM | LPIPS |",
        "|---|---|---|---|",
        f"| input (identity) | {fmt(s['input_psnr'], 2)} | {fmt(s['input_ssim'], 3)} | {fmt(s['input_lpips'], 3)} |",
        f"| classical unroll | {fmt(s['unroll_psnr'], 2)} | {fmt(s['unroll_ssim'], 3)} | n/a |",
        f"| {s['oracle']} | {fmt(s['oracle_psnr'], 2)} | {fmt(s['oracle_ssim'], 3)} | n/a |",
        f"| {name} | {fmt(s['psnr'], 2)} | {fmt(s['ssim'], 3)} | {fmt(s['lpips'], 3)} |",
        "",
        f"{s['frames']} frames scored ({skipped(s.get('window', 3))} of each sequence skipped).  "
        f"Share of the unroll-to-oracle gap {name} closes: "
        + ("n/a (no gap)" if s.get("gap_share") is None else f"{100 * s['gap_share']:.0f} %")
        + ".",
    ]
    if s["lpips_note"]:
        lines.append(s["lpips_note"] + ".")
    return "\n".join(lines) + "\n"
