"""`rssim calibrate`: how far RS frames are from their GS targets, in real pairs and in rssim data.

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

`fit_motion_scale` turns a target distribution into generator ranges: it probes the
config's ground-truth motion on small sequences (geometry only, no path tracing) and
scales every speed-like range so that the median per-frame p95 lands on the target.
`fit_exposure` then sets the RS exposure of that motion so that rendered probe pairs
have the pairs' median RS/GS sharpness ratio (`metrics.image_figures`): displacement
fixes speed x readout, blur fixes speed x exposure.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..colour import LUMA
from ..errors import RssimError
from ..layout import SPLITS, DatasetLayout

WIDTH = 640  # displacements are reported as if the frames were this wide
QUANTILES = (5, 25, 50, 75, 95)
FLOW_METHODS = ("dis", "tvl1")
LAYOUTS = ("bsrscd", "fastec", "pairs", "auto")
#: the generator ranges a motion scale multiplies (everything that sets an image speed)
SPEED_FIELDS = {
    "ego": (
        "driving_speed",
        "walking_speed",
        "pan_rate",
        "sway",
        "suspension",
        "tremor",
        "vibration",
        "bob",
    ),
    "objects": ("vehicle_speed", "pedestrian_speed", "cyclist_speed", "turn_rate", "spin_rate"),
}


@dataclass(frozen=True)
class Pair:
    """One RS frame and its GS target; ``gt`` the rssim rs_to_gs EXR when there is one."""

    name: str
    rs: Path
    gs: Path
    gt: Path | None = None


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
            for k in sorted(rs):
                gt = gt_dir.gt("rs_to_gs", k)
                pairs.append(Pair(f"{split}/{seq}/{k}", rs[k], gs[k], gt if gt.is_file() else None))
    return pairs


def _fastec(root: Path) -> list[Pair]:
    pairs = []
    for seq in sorted(p for p in root.glob("*/*") if p.is_dir()):
        rs, gs = _frames(seq, "_rolling.png"), _frames(seq, "_global_middle.png")
        if sorted(rs) != sorted(gs):
            raise RssimError(f"{seq}: NNN_rolling.png and NNN_global_middle.png do not pair up")
        pairs += [Pair(f"{seq.parent.name}/{seq.name}/{k}", rs[k], gs[k]) for k in sorted(rs)]
    return pairs


def _pairs(root: Path) -> list[Pair]:
    pairs = []
    for seq in sorted(p for p in root.iterdir() if p.is_dir()):
        rs, gs = seq / "rs_1.png", seq / "gs_1.png"
        if not (rs.is_file() and gs.is_file()):
            raise RssimError(f"{seq}: a pairs sequence needs rs_1.png and gs_1.png")
        pairs.append(Pair(seq.name, rs, gs))
    return pairs


# --------------------------------------------------------------------------- the instrument
#: the smallest frame side calibrate measures
MIN_SIDE = 16


def _grey(path: Path) -> np.ndarray:
    from ..io import read_png

    raw = read_png(path)
    if min(raw.shape[:2]) < MIN_SIDE:  # DIS flow needs 12 px; a 16 px frame leaves a border
        raise RssimError(
            f"{path}: {raw.shape[1]}x{raw.shape[0]} px: calibrate needs frames of at least {MIN_SIDE} px a side"
        )
    a = raw.astype(np.float64) / (
        65535.0 if raw.dtype == np.uint16 else 255.0
    )  # by bit depth, not content
    if a.ndim == 3:
        a = a[..., :3] @ np.array(LUMA)
    return a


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


def measure(pairs: list[Pair], method: str = "dis", progress=None) -> dict:
    """The instrument's figures for ``pairs`` (and the ground truth's, where present), and
    the pairs' picture figures (`metrics.image_figures`)."""
    from ..io import read_gt
    from .metrics import image_figures, summarize_figures

    measured, truth, pictures = [], [], []
    for pair in pairs:
        rs, gs = _grey(pair.rs), _grey(pair.gs)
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
        pictures.append(image_figures(rs, gs))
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
    return result


def blur_stats(root: Path) -> dict | None:
    """Per-frame p95 blur length of an rssim dataset (generator.motion_stats), scaled."""
    values = _blur_values(root)
    if not values:
        return None
    return {
        "frames": len(values),
        "per_frame_p95": {f"q{q}": round(float(np.percentile(values, q)), 3) for q in QUANTILES},
    }


# --------------------------------------------------------------------------- fitting the generator
def probe_motion(
    config, seeds: list[int], size: tuple[int, int] = (160, 120), frames: int = 3
) -> list[dict]:
    """Ground-truth per-frame stats of |rs_to_gs| (scaled to `WIDTH`) of streets built from
    ``config`` with ``seeds``: geometry only (ray casts), no path tracing."""
    import tempfile

    from ..description.scene import load_scene_description
    from ..variant import select_variant
    from .procedural.street import build_street, write_street

    select_variant()
    from ..backend.ground_truth import GroundTruth
    from ..backend.renderer import Renderer

    r = dataclasses.replace(config.render, frames=frames, width=size[0], height=size[1])
    cfg = dataclasses.replace(config, render=r)
    out = []
    with tempfile.TemporaryDirectory(prefix="rssim-probe-") as tmp:
        for seed in seeds:
            path = write_street(build_street(cfg, seed), Path(tmp) / str(seed))
            truth = GroundTruth(Renderer(load_scene_description(path, {})))
            for k in range(frames):
                rs_to_gs = truth.frame(k, ("rs_to_gs",))["rs_to_gs"]
                out.append(frame_stats(np.hypot(rs_to_gs[..., 0], rs_to_gs[..., 1]), size[0]))
    return out


def scaled_config(config, scale: float):
    """``config`` with every speed-like range (`SPEED_FIELDS`) multiplied by ``scale``."""
    sections = {}
    for section, fields in SPEED_FIELDS.items():
        current = getattr(config, section)
        sections[section] = dataclasses.replace(
            current, **{f: tuple(round(v * scale, 4) for v in getattr(current, f)) for f in fields}
        )
    return dataclasses.replace(config, **sections)


def fit_motion_scale(
    config, target_p95: float, seeds: list[int], size=(160, 120), frames: int = 3, rounds: int = 3
) -> tuple[float, list[dict]]:
    """The scale of `scaled_config` whose probes' median per-frame p95 |rs_to_gs| is
    ``target_p95`` (px at `WIDTH`) within 5 %, and the probes measured at that scale.
    Image speeds grow about linearly with every speed, so each round multiplies the scale
    by the ratio still missing; at most ``rounds`` + 1 probe rounds."""
    if not target_p95 > 0:
        raise RssimError(f"cannot fit a motion to a median p95 displacement of {target_p95} px")
    scale = 1.0
    for i in range(rounds + 1):
        probes = probe_motion(scaled_config(config, scale), seeds, size, frames)
        median = float(np.median([p["p95"] for p in probes]))
        if median <= 0:
            raise RssimError("the probe sequences do not move: nothing to scale")
        if abs(median / target_p95 - 1) <= 0.05 or i == rounds:
            break
        scale *= target_p95 / median
    return scale, probes


#: the shortest RS exposure the blur fit tries (s): below it no street motion blurs visibly
MIN_EXPOSURE = 2.5e-4


def with_exposure(config, exposure: float):
    """``config`` with the RS exposure time ``exposure`` (s)."""
    return dataclasses.replace(
        config, render=dataclasses.replace(config.render, exposure_time=round(exposure, 6))
    )


def probe_sharpness(
    config, sequences: int, size: tuple[int, int] = (320, 240), frames: int = 2, spp: int = 2
) -> list[float]:
    """RS/GS sharpness ratios (`metrics.image_figures`) of every pair of ``sequences`` small
    sequences rendered from ``config`` through its camera pipeline (no ground truth)."""
    import tempfile

    from .generate import GenerateSettings, generate
    from .metrics import image_figures

    r = dataclasses.replace(config.render, frames=frames, width=size[0], height=size[1], spp=spp)
    settings = GenerateSettings(
        sequences=sequences,
        config=dataclasses.replace(config, render=r),
        splits=(("train", 1.0),),
        gt=(),
    )
    with tempfile.TemporaryDirectory(prefix="rssim-blur-probe-") as tmp:
        generate(tmp, settings, progress=False)
        return [
            image_figures(_grey(p.rs), _grey(p.gs))["sharpness_ratio"]
            for p in find_pairs(Path(tmp), "bsrscd")
        ]


def fit_exposure(
    config,
    target_ratio: float,
    sequences: int = 6,
    size: tuple[int, int] = (320, 240),
    frames: int = 2,
    rounds: int = 3,
    tolerance: float = 0.02,
) -> tuple[float, list[float]]:
    """The RS exposure (s) whose probe pairs' median sharpness ratio is ``target_ratio``
    within ``tolerance``, and the probes' ratios at it (at most ``rounds`` + 1 probe rounds).

    Each round reads the ratio S measured at exposure e through a one-parameter model of
    the mean gradient under motion blur, S = sqrt((1 + (k g)^2) / (1 + (k e)^2)) with g the
    GS exposure, solves it for k and then for the exposure that gives the target.  Where a
    probe does not pin k (no blur yet, or S on the wrong side of 1) the exposure moves by 4x.
    It stays within [`MIN_EXPOSURE`, the frame period]."""
    if not 0 < target_ratio < 2:
        raise RssimError(f"cannot fit an exposure to a sharpness ratio of {target_ratio}")
    period = 1.0 / config.render.frame_rate
    g = config.render.gs_exposure_time
    e = min(max(config.render.exposure_time, MIN_EXPOSURE), period)
    for i in range(rounds + 1):
        ratios = probe_sharpness(with_exposure(config, e), sequences, size, frames)
        s = float(np.median(ratios))
        if abs(s - target_ratio) <= tolerance or i == rounds:
            break
        k2 = (1 - s * s) / (s * s * e * e - g * g) if s * s * e * e != g * g else -1.0
        if k2 > 0 and np.isfinite(k2):
            nxt = np.sqrt(max((1 + k2 * g * g) / target_ratio**2 - 1, 0.0) / k2)
        else:
            nxt = e * 4 if s > target_ratio else e / 4
        nxt = float(min(max(nxt, MIN_EXPOSURE), period))
        if nxt == e:  # at a bound, still off: the camera cannot reach the target
            break
        e = nxt
    return round(e, 6), ratios


def config_toml(config, exposure: float | None = None) -> str:
    """The [ego] and [objects] motion ranges of ``config`` (and, given ``exposure``, its
    [render] timing with that RS exposure) as a generate config file."""
    lines = ["# rssim calibrate: generator motion ranges fitted to the measured distribution", ""]
    if exposure is not None:
        r = config.render
        lines += [
            "# and the RS exposure fitted to the pairs' RS/GS sharpness ratio",
            "[render]",
            f"frame_rate = {r.frame_rate:g}",
            f"readout_time = {r.readout_time:g}",
            f"exposure_time = {exposure:g}",
            f"gs_exposure_time = {r.gs_exposure_time:g}",
            "",
        ]
    for section, fields in SPEED_FIELDS.items():
        lines.append(f"[{section}]")
        for f in fields:
            lo, hi = getattr(getattr(config, section), f)
            lines.append(f"{f} = [{lo:g}, {hi:g}]")
        lines.append("")
    return "\n".join(lines)


# --------------------------------------------------------------------------- the command
def histogram(sets: dict[str, dict], path: Path) -> None:
    """PNG: per-frame p50 and p95 displacement of every set (and blur where known)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io import atomic_path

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


def calibrate(
    pairs_root: Path,
    layout: str = "auto",
    rssim: Path | None = None,
    method: str = "dis",
    fit: bool = False,
    config_path: Path | None = None,
    out: Path = Path("calibration"),
) -> list[Path]:
    """`rssim calibrate`: figures of the pairs (and of an rssim dataset, with the same
    instrument and its ground truth); with ``fit`` a config whose motion reproduces the
    pairs.  Everything is validated and measured before the first file is written."""
    from ..io import write_json, write_text
    from ..render_job import check_path
    from .procedural.config import load_config

    check_path(out, "--out")
    if out.exists() and not out.is_dir():
        raise RssimError(f"--out {out}: is a file")
    config = load_config(config_path)
    sets: dict[str, dict] = {}
    report: dict = {"instrument": {"flow": method, "width": WIDTH, "quantiles": list(QUANTILES)}}
    for name, root, lay in (("pairs", pairs_root, layout), ("rssim", rssim, "bsrscd")):
        if root is None:
            continue
        figures = measure(find_pairs(root, lay), method)
        report[name] = {
            "root": str(Path(root).resolve()),
            "measured": figures["measured"],
            "image": figures["image"],
        }
        sets[f"{name} ({method})"] = {"frames": figures["per_frame_measured"]}
        if "ground_truth" in figures:
            report[name]["ground_truth"] = figures["ground_truth"]
            sets[f"{name} (ground truth)"] = {"frames": figures["per_frame_ground_truth"]}
        blur = blur_stats(root) if lay in ("bsrscd", "auto") else None
        if blur is not None:
            report[name]["blur_ground_truth"] = blur
            sets[f"{name} (ground truth)"]["blur"] = _blur_values(root)
    toml = None
    if fit:
        target = report["pairs"]["measured"]["per_frame_p95"]["q50"]
        scale, probes = fit_motion_scale(config, target, seeds=list(range(16)))
        fitted = scaled_config(config, scale)
        report["fit"] = {
            "target_median_p95": target,
            "scale": round(scale, 4),
            "probes": summarize(probes),
            "note": "every speed-like range of [ego] and [objects] times scale; probes: 16 "
            "sequences x 3 frames at 160x120, ground truth",
        }
        sets["fitted config (ground truth)"] = {"frames": probes}
        target_ratio = report["pairs"]["image"]["sharpness_ratio"]["q50"]
        exposure, ratios = fit_exposure(fitted, target_ratio)
        report["fit"]["exposure"] = {
            "target_median_sharpness_ratio": target_ratio,
            "exposure_time": exposure,
            "probe_median_sharpness_ratio": round(float(np.median(ratios)), 4),
            "note": "the RS exposure (s) of the fitted motion whose rendered probes (6 "
            "sequences x 2 frames at 320x240, 2 spp, through the camera pipeline) have the "
            "pairs' median RS/GS sharpness ratio; frame rate, readout and GS exposure are "
            "the config's",
        }
        toml = config_toml(fitted, exposure)
    written = [out / "calibration.json", out / "calibration.png"]
    write_json(written[0], report)
    histogram(sets, written[1])
    if toml is not None:
        written.append(out / "calibrated.toml")
        write_text(written[2], toml)
    return written


def _blur_values(root: Path) -> list[float]:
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
