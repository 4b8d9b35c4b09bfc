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
`fit_timing` then renders probe pairs and sets speed, readout ratio and RS exposure
until the same instrument reads them as it reads the pairs: displacement fixes speed x
readout, the readout estimate (`readout_terms`) the readout ratio, and blur (the RS/GS
sharpness ratio, `metrics.image_figures`) speed x exposure.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..colour import LUMA
from ..errors import RssimError
from ..layout import SPLITS, DatasetLayout

if TYPE_CHECKING:
    from .procedural.config import GenerateConfig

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
    #: the RS frame before ``rs`` (the readout-ratio estimate needs it), when there is one
    prev: Path | None = None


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
                pairs.append(
                    Pair(
                        f"{split}/{seq}/{k}",
                        rs[k],
                        gs[k],
                        gt if gt.is_file() else None,
                        rs.get(k - 1),
                    )
                )
    return pairs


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


def measure(pairs: list[Pair], method: str = "dis", progress=None) -> dict:
    """The instrument's figures for ``pairs`` (and the ground truth's, where present), and
    the pairs' picture figures (`metrics.image_figures`)."""
    from ..io import read_gt
    from .metrics import image_figures, summarize_figures

    measured, truth, pictures = [], [], []
    dm, mm, with_prev = 0.0, 0.0, 0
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
        if pair.prev is not None:
            prev = _grey(pair.prev)
            if prev.shape == rs.shape:
                a, b = readout_terms(d, valid, *flow(rs, prev, method))
                dm, mm, with_prev = dm + a, mm + b, with_prev + 1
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


#: the shortest RS exposure the timing fit tries (s): below it no street motion blurs visibly
MIN_EXPOSURE = 2.5e-4
#: the smallest readout ratio the timing fit tries (a near-global shutter)
MIN_READOUT_RATIO = 0.02
#: when a probe round counts as on target: median p95 within 5 %, the readout-ratio
#: estimate within 0.03 and the sharpness ratio within 0.02 of the pairs'
TOLERANCE = {"p95": 0.05, "readout_ratio": 0.03, "sharpness_ratio": 0.02}


def with_timing(config, readout_ratio: float, exposure: float):
    """``config`` with readout time ``readout_ratio`` / frame rate and RS exposure
    ``exposure`` (s); frame rate and GS exposure stay."""
    r = config.render
    ns = lambda t: math.floor(t * 1e9) / 1e9  # noqa: E731  (down: a full frame stays within it)
    return dataclasses.replace(
        config,
        render=dataclasses.replace(
            r, readout_time=ns(readout_ratio / r.frame_rate), exposure_time=ns(exposure)
        ),
    )


def probe_figures(
    config,
    sequences: int = 6,
    size: tuple[int, int] = (320, 240),
    frames: int = 3,
    spp: int = 2,
    method: str = "dis",
) -> dict:
    """The instrument's figures (`measure`) on ``sequences`` small sequences rendered from
    ``config`` through its camera pipeline: ``p95`` (median per-frame p95 displacement, px
    at `WIDTH`), ``readout_ratio`` (the estimate; None without it) and ``sharpness_ratio``
    (median).  What the pairs measure, measured alike, instrument bias included."""
    import tempfile

    from .generate import GenerateSettings, generate

    r = dataclasses.replace(config.render, frames=frames, width=size[0], height=size[1], spp=spp)
    settings = GenerateSettings(
        sequences=sequences,
        config=dataclasses.replace(config, render=r),
        splits=(("train", 1.0),),
        gt=(),
    )
    with tempfile.TemporaryDirectory(prefix="rssim-timing-probe-") as tmp:
        generate(tmp, settings, progress=False)
        return figures_of(measure(find_pairs(Path(tmp), "bsrscd"), method))


def figures_of(measured: dict) -> dict:
    """`measure`'s result -> the three figures the timing fit matches."""
    return {
        "p95": measured["measured"]["per_frame_p95"]["q50"],
        "readout_ratio": measured.get("readout_ratio", {}).get("estimate"),
        "sharpness_ratio": measured["image"]["sharpness_ratio"]["q50"],
    }


def _exposure_for(s: float, e: float, g: float, target: float, speed: float) -> float | None:
    """The RS exposure that gives sharpness ratio ``target`` after the image speed is
    multiplied by ``speed``, from ``s`` measured at exposure ``e`` (GS exposure ``g``),
    through S = sqrt((1 + (k g)^2) / (1 + (k e)^2)), k proportional to the speed (a box
    blur's toll on the mean gradient); None where ``s`` does not pin k."""
    den = s * s * e * e - g * g
    k2 = (1 - s * s) / den if den != 0 else -1.0
    if not (k2 > 0 and np.isfinite(k2)):
        return None
    k2 *= speed * speed
    return float(np.sqrt(max((1 + k2 * g * g) / target**2 - 1, 0.0) / k2))


def fit_timing(
    config: GenerateConfig, target: dict, rounds: int = 4, probe=None
) -> tuple[GenerateConfig, list[dict]]:
    """``config`` with its speeds (`scaled_config`), readout ratio and RS exposure set so
    that rendered probes (`probe_figures`) measure the pairs' ``target`` figures, and each
    round's figures (with the speed scale, readout ratio and exposure it probed).  The
    instrument reads probes and pairs alike, so its biases (flow under-reads blurred
    frames) cancel.  Per round, from the figures' physics: the
    readout estimate is about proportional to the readout ratio, the displacement to
    speed x readout ratio, and the blur to speed x exposure (`_exposure_for`).  A target
    figure that is None is not fitted (pairs without a previous RS frame give no readout
    estimate).  Frame rate and GS exposure stay the config's."""
    probe = probe or probe_figures
    period = 1.0 / config.render.frame_rate
    g = config.render.gs_exposure_time
    history: list[dict] = []
    cfg, total = config, 1.0
    for i in range(rounds + 1):
        got = probe(cfg)
        r_now = cfg.render.readout_time * cfg.render.frame_rate
        e_now = cfg.render.exposure_time
        history.append(
            {
                "speed_scale_set": round(total, 4),
                "readout_ratio_set": round(r_now, 4),
                "exposure_time_set": e_now,
                **got,
            }
        )
        off = {
            k: abs(got[k] - target[k]) / (target[k] if k == "p95" else 1.0)
            for k in TOLERANCE
            if target.get(k) is not None and got.get(k) is not None
        }
        # a figure the camera cannot reach (its setting at a bound, the target beyond) is done
        short = {k: got[k] < target[k] for k in off}
        beyond = {
            "p95": False,
            "readout_ratio": r_now >= 1.0
            if short.get("readout_ratio")
            else r_now <= MIN_READOUT_RATIO,
            "sharpness_ratio": e_now <= MIN_EXPOSURE
            if short.get("sharpness_ratio")
            else e_now >= period,
        }
        on = all(v <= TOLERANCE[k] or beyond[k] for k, v in off.items())
        if on or i == rounds:
            break
        r_new = r_now
        if "readout_ratio" in off and got["readout_ratio"] > 0:
            r_new = r_now * target["readout_ratio"] / got["readout_ratio"]
            r_new = float(min(max(r_new, MIN_READOUT_RATIO), 1.0))
        speed = target["p95"] / got["p95"] * r_now / r_new if got["p95"] > 0 else 1.0
        e_new = _exposure_for(got["sharpness_ratio"], e_now, g, target["sharpness_ratio"], speed)
        if e_new is None:
            e_new = e_now * 4 if got["sharpness_ratio"] > target["sharpness_ratio"] else e_now / 4
        e_new = float(min(max(e_new, MIN_EXPOSURE), period))
        cfg, total = scaled_config(with_timing(cfg, r_new, e_new), speed), total * speed
    return cfg, history


def config_toml(config, timing: bool = False) -> str:
    """The [ego] and [objects] motion ranges of ``config`` (with ``timing``, its [render]
    frame rate, readout and exposures too) as a generate config file."""
    lines = ["# rssim calibrate: generator motion ranges fitted to the measured distribution", ""]
    if timing:
        r = config.render
        lines += [
            "# and the camera's timing fitted to the pairs' readout and blur figures",
            "[render]",
            f"frame_rate = {r.frame_rate!r}",
            f"readout_time = {r.readout_time:.9g}",
            f"exposure_time = {r.exposure_time:.9g}",
            f"gs_exposure_time = {r.gs_exposure_time!r}",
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
    instrument and its ground truth); with ``fit`` a config whose motion and timing
    reproduce the pairs.  Everything is validated and measured before the first file is written."""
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
        if name == "pairs":
            wanted = figures_of(figures)  # what the timing fit matches
        report[name] = {
            "root": str(Path(root).resolve()),
            "measured": figures["measured"],
            "image": figures["image"],
        }
        if "readout_ratio" in figures:
            report[name]["readout_ratio"] = figures["readout_ratio"]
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
        sets["motion fit, first stage (ground truth)"] = {"frames": probes}
        fitted, rounds = fit_timing(fitted, wanted)
        r = fitted.render
        report["fit"]["timing"] = {
            "target": wanted,
            "rounds": rounds,
            "readout_ratio": round(r.readout_time * r.frame_rate, 4),
            "readout_time": r.readout_time,
            "exposure_time": r.exposure_time,
            "speed_scale": round(scale * rounds[-1]["speed_scale_set"], 4),
            "note": "second stage: rendered probes (6 sequences x 3 frames at 320x240, 2 "
            "spp, through the camera pipeline) measured by the same instrument as the "
            "pairs; speeds, readout ratio (when the pairs give an estimate) and RS "
            "exposure set until the probes measure the pairs' median p95 displacement, "
            "readout-ratio estimate and median RS/GS sharpness ratio; frame rate and GS "
            "exposure are the config's",
        }
        toml = config_toml(fitted, timing=True)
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
