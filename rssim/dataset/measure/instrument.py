"""The instrument of `rssim calibrate`: how far RS frames are from their GS targets, in real pairs and rssim data.

The instrument is dense optical flow from each RS frame to its GS frame (`FLOW_METHODS`):
for a pair it gives, per pixel, the displacement d with RS(p) ~ GS(p + d) -- what rssim's
``rs_to_gs`` ground truth is exactly -- kept where the flow passes a forward-backward
check.  Per frame, the median and 95th percentile of |d| (scaled to `WIDTH` pixels wide)
summarise it; over frames, their quantiles (`QUANTILES`) describe a dataset.  OpenCV's DIS
flow is the default instrument: on rssim pairs with exact ground truth it recovered the
median per-frame p95 better than scikit-image's TV-L1, in a sixteenth to a twentieth of the time
(docs/calibration.md has the comparison; `benchmarks/calibration_instrument.py`
re-measures it).

Inputs: any layout of docs/conventions.md -- BS-RSCD (``<split>/rolling|global/<seq>/``,
which rssim writes), Fastec-RS (``<split>/<seq>/NNN_rolling.png`` with
``NNN_global_middle.png``) or ``pairs`` (``<seq>/rs_1.png`` with ``gs_1.png``).  For an
rssim dataset the same instrument runs on its PNGs and its ground truth is reported
beside it (and blur from ``generator.motion_stats``).

The fit (`rssim calibrate --fit`) lives in `rssim.dataset.measure.fit`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import RssimError
from ...layout import SPLITS, DatasetLayout

WIDTH = 640  # displacements are reported as if the frames were this wide
QUANTILES = (5, 25, 50, 75, 95)
FLOW_METHODS = ("dis", "tvl1")
LAYOUTS = ("bsrscd", "fastec", "pairs", "auto")


@dataclass(frozen=True)
class Pair:
    """One RS frame and its GS target; ``gt`` the rssim rs_to_gs EXR when there is one."""

    name: str
    rs: Path
    gs: Path
    gt: Path | None = None
    #: the RS frame before ``rs`` (the readout-ratio estimate needs it), when there is one
    prev: Path | None = None
    #: readout span / frame period, where the data records it (rssim's meta.json)
    readout_ratio: float | None = None


# --------------------------------------------------------------------------- reading pairs
def find_pairs(root: Path, layout: str = "auto") -> list[Pair]:
    """Every pair under ``root`` (all splits), sorted; one-line errors for empty or
    mismatched folders."""
    root = Path(root)
    if layout not in LAYOUTS:
        raise RssimError(f"--layout {layout!r}: choose one of {', '.join(LAYOUTS)}")
    if not root.is_dir():
        raise RssimError(f"{root}: no such folder")
    if layout == "auto":
        layout = _detect(root)
    pairs = {"bsrscd": _bsrscd, "fastec": _fastec, "pairs": _pairs}[layout](root)
    if not pairs:
        raise RssimError(f"{root}: no RS/GS pairs in the {layout} layout")
    return pairs


def _detect(root: Path) -> str:
    if any((root / s / "rolling").is_dir() for s in SPLITS):
        return "bsrscd"
    if any(root.glob("*/*/*_rolling.png")):
        return "fastec"
    if any(root.glob("*/rs_1.png")):
        return "pairs"
    raise RssimError(f"{root}: neither the BS-RSCD, the Fastec-RS nor the pairs layout")


def _frames(folder: Path, suffix: str) -> dict[int, Path]:
    out = {}
    for p in folder.glob(f"*{suffix}"):
        stem = p.name[: -len(suffix)]
        if stem.isdigit():
            out[int(stem)] = p
    return out


def _bsrscd(root: Path) -> list[Pair]:
    layout, pairs = DatasetLayout(root), []
    for split in SPLITS:
        rolling = root / split / layout.ROLLING
        if not rolling.is_dir():
            continue
        for seq in sorted(p.name for p in rolling.iterdir() if p.is_dir()):
            rs = _frames(rolling / seq, ".png")
            gs = _frames(layout.sequence(split, layout.GLOBAL, seq), ".png")
            if sorted(rs) != sorted(gs):
                raise RssimError(
                    f"{rolling / seq}: its frames do not match {layout.sequence(split, layout.GLOBAL, seq)}"
                )
            gt_dir = layout.render_folder(split, seq)
            ratio = _recorded_readout_ratio(gt_dir.meta)
            for k in sorted(rs):
                gt = gt_dir.gt("rs_to_gs", k)
                pairs.append(
                    Pair(
                        f"{split}/{seq}/{k}",
                        rs[k],
                        gs[k],
                        gt if gt.is_file() else None,
                        rs.get(k - 1),
                        ratio,
                    )
                )
    return pairs


def _recorded_readout_ratio(meta: Path) -> float | None:
    """readout_time x frame_rate of an rssim meta.json (None: no such file or entry)."""
    try:
        timing = json.loads(meta.read_text())["timing"]
        return float(timing["readout_time"]) * float(timing["frame_rate"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _fastec(root: Path) -> list[Pair]:
    pairs = []
    for seq in sorted(p for p in root.glob("*/*") if p.is_dir()):
        rs, gs = _frames(seq, "_rolling.png"), _frames(seq, "_global_middle.png")
        if sorted(rs) != sorted(gs):
            raise RssimError(f"{seq}: NNN_rolling.png and NNN_global_middle.png do not pair up")
        pairs += [
            Pair(f"{seq.parent.name}/{seq.name}/{k}", rs[k], gs[k], prev=rs.get(k - 1))
            for k in sorted(rs)
        ]
    return pairs


def _pairs(root: Path) -> list[Pair]:
    pairs = []
    for seq in sorted(p for p in root.iterdir() if p.is_dir()):
        rs, gs = seq / "rs_1.png", seq / "gs_1.png"
        if not (rs.is_file() and gs.is_file()):
            raise RssimError(f"{seq}: a pairs sequence needs rs_1.png and gs_1.png")
        prev = seq / "rs_0.png"
        pairs.append(Pair(seq.name, rs, gs, prev=prev if prev.is_file() else None))
    return pairs


# --------------------------------------------------------------------------- the instrument
#: the smallest frame side calibrate measures
MIN_SIDE = 16


def _grey(path: Path) -> np.ndarray:
    """(H, W) grey in [0, 1] of a PNG frame."""
    from .image_figures import to_grey

    return to_grey(_frame(path))


def _frame(path: Path) -> np.ndarray:
    """A PNG frame as read, (H, W) or (H, W, C), encoded values in [0, 1] by bit depth."""
    from ...io import read_png

    raw = read_png(path)
    if min(raw.shape[:2]) < MIN_SIDE:  # DIS flow needs 12 px; a 16 px frame leaves a border
        raise RssimError(
            f"{path}: {raw.shape[1]}x{raw.shape[0]} px: calibrate needs frames of at least {MIN_SIDE} px a side"
        )
    return raw.astype(np.float64) / (
        65535.0 if raw.dtype == np.uint16 else 255.0
    )  # by bit depth, not content


#: forward-backward consistency: a pixel's flow counts when the flow back from where it
#: lands returns within this many pixels per 160 px of width (+5 % of its length)
CONSISTENCY_PX = 1.0


def _dis(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    import cv2

    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)  # type: ignore[attr-defined]
    dis.setVariationalRefinementIterations(20)
    to8 = lambda x: np.clip(np.round(x * 255), 0, 255).astype(np.uint8)  # noqa: E731
    return dis.calc(to8(a), to8(b), None)


def _tvl1(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    from skimage.registration import optical_flow_tvl1

    v, u = optical_flow_tvl1(a, b)  # rows, columns: a(p) ~ b(p + (u, v))
    return np.stack([u, v], -1).astype(np.float32)


def flow(rs: np.ndarray, gs: np.ndarray, method: str = "dis") -> tuple[np.ndarray, np.ndarray]:
    """(H, W) grey images in [0, 1] -> ((H, W, 2) displacement d with rs(p) ~ gs(p + d),
    (H, W) bool: d passed the forward-backward check `CONSISTENCY_PX`).  The check drops
    the flat and occluded regions where a flow field is guesswork (on motion-blurred RS
    frames DIS's raw p95 doubled there)."""
    import cv2

    if method not in FLOW_METHODS:
        raise RssimError(f"--flow {method!r}: choose one of {', '.join(FLOW_METHODS)}")
    estimate = _dis if method == "dis" else _tvl1
    fwd, bwd = estimate(rs, gs), estimate(gs, rs)
    h, w = rs.shape
    yy, xx = np.mgrid[:h, :w].astype(np.float32)
    back = cv2.remap(
        bwd,
        xx + fwd[..., 0],
        yy + fwd[..., 1],
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=np.nan,
    )
    length = np.hypot(fwd[..., 0], fwd[..., 1])
    error = np.hypot(*(fwd + back).transpose(2, 0, 1))
    valid = error < CONSISTENCY_PX * w / 160 + 0.05 * length  # NaN (left the frame) fails
    return fwd.astype(np.float64), valid


def readout_terms(
    d: np.ndarray, d_valid: np.ndarray, f: np.ndarray, f_valid: np.ndarray
) -> tuple[float, float]:
    """One pair's least-squares terms (sum d.m, sum m.m) of the readout ratio r in
    d(p) = r m(p), m(p) = F(p) (y / (H - 1) - 1/2): under constant image velocity the
    RS->GS displacement d of a row read at r (y / (H - 1) - 1/2) frame periods from the
    middle line is r times that fraction of the flow F to the previous RS frame (a
    top-to-bottom scan).  (H, W, 2) fields and (H, W) validity masks."""
    h = d.shape[0]
    t = (np.arange(h, dtype=np.float64) / max(h - 1, 1) - 0.5)[:, None, None]
    m = f * t
    keep = d_valid & f_valid
    return float((d * m)[keep].sum()), float((m * m)[keep].sum())


def frame_stats(magnitude: np.ndarray, width: int) -> dict:
    """Per-frame p50 and p95 of |d|, scaled to `WIDTH` pixels wide."""
    m = magnitude[np.isfinite(magnitude)] * (WIDTH / width)
    return {"p50": float(np.percentile(m, 50)), "p95": float(np.percentile(m, 95))}


def summarize(frames: list[dict]) -> dict:
    """Quantiles over frames of the per-frame p50 and p95."""
    out: dict = {"frames": len(frames)}
    for stat in ("p50", "p95"):
        values = np.array([f[stat] for f in frames])
        out[f"per_frame_{stat}"] = {
            f"q{q}": round(float(np.percentile(values, q)), 3) for q in QUANTILES
        }
    return out


def measure(
    pairs: list[Pair], method: str = "dis", progress=None, readout_ratio: float = 1.0
) -> dict:
    """The instrument's figures for ``pairs`` (and the ground truth's, where present), the
    pairs' picture figures (`metrics.image_figures`) and, where pairs have a previous RS
    frame, the unroll figures (`unroll_figures`, with each pair's recorded readout ratio or
    else ``readout_ratio``)."""
    from ...io import read_gt
    from .image_figures import image_figures, summarize_figures, to_grey
    from .unroll_figures import pair_psnrs, summarize_unroll

    measured, truth, pictures, unrolled, ratios = [], [], [], [], set()
    dm, mm, with_prev = 0.0, 0.0, 0
    for pair in pairs:
        rs_frame, gs_frame = _frame(pair.rs), _frame(pair.gs)
        rs, gs = to_grey(rs_frame), to_grey(gs_frame)
        if rs.shape != gs.shape:
            raise RssimError(
                f"{pair.rs}: {rs.shape[1]}x{rs.shape[0]}, but its GS frame {pair.gs} is "
                f"{gs.shape[1]}x{gs.shape[0]}"
            )
        d, valid = flow(rs, gs, method)
        magnitude = np.where(valid, np.hypot(d[..., 0], d[..., 1]), np.nan)
        if valid.mean() < 0.05:
            raise RssimError(
                f"{pair.rs}: the flow to {pair.gs.name} is consistent on {valid.mean():.0%} of "
                f"the pixels: not a pair of the same view?"
            )
        measured.append(frame_stats(magnitude, rs.shape[1]))
        pictures.append(image_figures(rs, gs_frame))
        if pair.prev is not None:
            prev_frame = _frame(pair.prev)
            prev = to_grey(prev_frame)
            if prev.shape == rs.shape:
                a, b = readout_terms(d, valid, *flow(rs, prev, method))
                dm, mm, with_prev = dm + a, mm + b, with_prev + 1
                r = readout_ratio if pair.readout_ratio is None else pair.readout_ratio
                unrolled.append(pair_psnrs(prev_frame, rs_frame, gs_frame, r, WIDTH))
                ratios.add(r)
        if pair.gt is not None:
            g = read_gt(pair.gt, "rs_to_gs")
            truth.append(frame_stats(np.hypot(g[..., 0], g[..., 1]), rs.shape[1]))
        if progress is not None:
            progress(1)
    result = {
        "instrument": {"flow": method, "width": WIDTH},
        "measured": summarize(measured),
        "per_frame_measured": measured,
        "image": summarize_figures(pictures),
    }
    if truth:
        result.update(ground_truth=summarize(truth), per_frame_ground_truth=truth)
    if unrolled:
        result["unroll"] = summarize_unroll(unrolled, ratios, WIDTH)
    if with_prev and mm > 0:
        result["readout_ratio"] = {
            "estimate": round(dm / mm, 4),
            "pairs": with_prev,
            "note": "least squares over every pair with a previous RS frame: RS->GS "
            "displacement = r x flow to the previous RS frame x (y/(H-1) - 1/2), a "
            "top-to-bottom scan under constant velocity",
        }
    return result


def blur_stats(root: Path) -> dict | None:
    """Per-frame p95 blur length of an rssim dataset (generator.motion_stats), scaled."""
    values = blur_values(root)
    if not values:
        return None
    return {
        "frames": len(values),
        "per_frame_p95": {f"q{q}": round(float(np.percentile(values, q)), 3) for q in QUANTILES},
    }


def blur_values(root: Path) -> list[float]:
    layout = DatasetLayout(Path(root))
    values = []
    for split, name in layout.complete_sequences():
        meta = json.loads(layout.render_folder(split, name).meta.read_text())
        width = meta["film"]["crop_size"][0]
        values += [
            f["blur_px"]["p95"] * WIDTH / width
            for f in meta.get("generator", {}).get("motion_stats", [])
        ]
    return values


def histogram(sets: dict[str, dict], path: Path) -> None:
    """PNG: per-frame p50 and p95 displacement of every set (and blur where known)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ...io import atomic_path

    panels = [
        ("p50", "per-frame median |RS->GS| (px @ 640)"),
        ("p95", "per-frame p95 |RS->GS| (px @ 640)"),
    ]
    if any("blur" in s for s in sets.values()):
        panels.append(("blur", "per-frame p95 blur (px @ 640, ground truth)"))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.3 * len(panels), 3.4))
    for ax, (stat, title) in zip(np.atleast_1d(axes), panels):
        series = {
            name: s["blur"] if stat == "blur" else [f[stat] for f in s["frames"]]
            for name, s in sets.items()
            if stat != "blur" or "blur" in s
        }
        hi = max([max(v) for v in series.values() if len(v)] + [1.0])
        bins = np.linspace(0, hi * 1.05, 30)
        for name, values in series.items():
            ax.hist(values, bins=bins, alpha=0.55, density=True, label=f"{name} ({len(values)})")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("pixels")
        ax.legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
