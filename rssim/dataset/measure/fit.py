"""`rssim calibrate`: the command, and fitting the generator to what the instrument
(`rssim.dataset.calibrate`) measures on real pairs.

`fit_motion_scale` turns a target distribution into generator ranges: it probes the
config's ground-truth motion on small sequences (geometry only, no path tracing) and
scales every speed-like range so that the median per-frame p95 lands on the target.
`fit_timing` then renders probe pairs and sets speed, readout ratio and RS exposure
until the same instrument reads them as it reads the pairs: displacement fixes speed x
readout, the readout estimate (`readout_terms`) the readout ratio, and blur (the RS/GS
sharpness ratio, `metrics.image_figures`) speed x exposure.  `fit_tone` last sets the
camera pipeline's metering target and saturation until the probes' brightness and
colourfulness are the pairs'; `shake_fit` (when the pairs give the unroll figures) scales
the camera's shake until the probes' per-line share of the unroll's error is theirs.

This module sits above `rssim.dataset.generate` (the timing fit renders probes), which
itself reads `rssim.dataset.calibrate`'s figures; the instrument stays below both.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...errors import RssimError
from .instrument import (
    QUANTILES,
    WIDTH,
    blur_stats,
    blur_values,
    find_pairs,
    frame_stats,
    histogram,
    measure,
    summarize,
)

if TYPE_CHECKING:
    from ..config import GenerateConfig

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


# --------------------------------------------------------------------------- fitting the generator
def probe_motion(
    config, seeds: list[int], size: tuple[int, int] = (160, 120), frames: int = 3
) -> list[dict]:
    """Ground-truth per-frame stats of |rs_to_gs| (scaled to `WIDTH`) of streets built from
    ``config`` with ``seeds``: geometry only (ray casts), no path tracing."""
    import tempfile

    from ...description.scene import load_scene_description
    from ...variant import select_variant
    from ..procedural.street import build_street, write_street

    select_variant()
    from ...backend.ground_truth import GroundTruth
    from ...backend.renderer import Renderer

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


def keep_motion_of(config, seeds: tuple[int, ...] = tuple(range(16))):
    """A function config -> that config with every speed rescaled (`fit_motion_scale`)
    so that its ground-truth probes move as ``config``'s do (their median per-frame p95);
    ``config``'s own probes are measured at the first call."""
    held: list[float] = []

    def keep(changed):
        if not held:
            held.append(float(np.median([p["p95"] for p in probe_motion(config, list(seeds))])))
        return scaled_config(changed, fit_motion_scale(changed, held[0], list(seeds))[0])

    return keep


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


def probe_figures(config, *probes, **options) -> dict:
    """The instrument's figures on rendered probes (`probe_measure`, whose arguments these
    are): ``p95`` (median per-frame p95 displacement, px at `WIDTH`), ``readout_ratio``
    (the estimate; None without it) and ``sharpness_ratio`` (median).  What the pairs
    measure, measured alike, instrument bias included."""
    return figures_of(probe_measure(config, *probes, **options))


def probe_measure(
    config,
    sequences: int = 6,
    size: tuple[int, int] = (320, 240),
    frames: int = 3,
    spp: int = 2,
    method: str = "dis",
) -> dict:
    """`measure` on ``sequences`` small sequences rendered from ``config`` through its
    camera pipeline (no ground truth), in a temporary folder."""
    import tempfile

    from ..generate import GenerateSettings, generate

    r = dataclasses.replace(config.render, frames=frames, width=size[0], height=size[1], spp=spp)
    settings = GenerateSettings(
        sequences=sequences,
        config=dataclasses.replace(config, render=r),
        splits=(("train", 1.0),),
        gt=(),
    )
    with tempfile.TemporaryDirectory(prefix="rssim-probe-") as tmp:
        generate(tmp, settings, progress=False)
        return measure(find_pairs(Path(tmp), "bsrscd"), method)


def figures_of(measured: dict) -> dict:
    """`measure`'s result -> the figures the timing and tone fits match (medians; a
    readout estimate or colourfulness the pairs do not give is None)."""
    image = measured["image"]
    return {
        "p95": measured["measured"]["per_frame_p95"]["q50"],
        "readout_ratio": measured.get("readout_ratio", {}).get("estimate"),
        "sharpness_ratio": image["sharpness_ratio"]["q50"],
        "brightness": image["brightness"]["q50"],
        "colourfulness": image.get("colourfulness", {}).get("q50"),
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


#: how close the tone fit brings the probes' median brightness (grey levels) and
#: colourfulness (Hasler-Suesstrunk units) to the pairs'
TONE_TOLERANCE = {"brightness": 3.0, "colourfulness": 1.0}
#: the bounds of the fitted settings (`camera_pipeline.exposure_target`, the profiles' saturation)
TONE_BOUNDS = {"auto_exposure": (0.05, 4.0), "saturation": (0.0, 2.0)}


def tone_of(config) -> tuple[float, float]:
    """(the [camera] auto_exposure target, the cameras' saturation) of ``config``."""
    from ..camera_pipeline import camera_profiles, exposure_target

    profiles, _ = camera_profiles(config.camera)
    return exposure_target(config.camera), profiles["gs"].saturation


def with_tone(config, target: float, saturation: float):
    """``config`` with the rig's metering target and both cameras' saturation."""
    camera = dict(config.camera)
    camera["auto_exposure"] = float(target)
    for c in ("rs", "gs"):
        camera[c] = {**dict(camera.get(c, {})), "saturation": float(saturation)}
    return dataclasses.replace(config, camera=camera)


def tone_probe(config) -> dict:
    """`probe_figures` as the tone fit reads them: 12 streets of one frame (320x240, 2
    spp).  Tone differs far more between streets than between a street's frames or with
    the probes' size: nearly the same camera read colourfulness 21.5 and 21.1 on the same
    six streets at 320x240, 2 spp and at 640x480, 16 spp, and 14.5 on six others
    (docs/calibration.md), so the probes spend their frames on streets."""
    return probe_figures(config, 12, (320, 240), 1, 2)


def fit_tone(
    config: GenerateConfig, target: dict, rounds: int = 4, probe=None
) -> tuple[GenerateConfig, list[dict]]:
    """``config`` with its metering target (``[camera] auto_exposure``) and the cameras'
    saturation set so that rendered probes (`tone_probe`) measure the pairs' median
    ``brightness`` and ``colourfulness``, and each round's figures.  Per round: encoded
    brightness goes about as exposure^(1/2.2) (the response's gamma; clipping and the
    filmic shoulder make it less, and the next round corrects), colourfulness about as
    the saturation.  Geometry and light stay: only the camera pipeline changes."""
    probe = probe or tone_probe
    history: list[dict] = []
    cfg = config
    for i in range(rounds + 1):
        got = probe(cfg)
        t_now, s_now = tone_of(cfg)
        history.append(
            {
                "auto_exposure_set": round(t_now, 4),
                "saturation_set": round(s_now, 4),
                **{k: got[k] for k in TONE_TOLERANCE},
            }
        )
        t_new, s_new = t_now, s_now
        done = True
        if abs(got["brightness"] - target["brightness"]) > TONE_TOLERANCE["brightness"]:
            t_new = t_now * (target["brightness"] / max(got["brightness"], 1.0)) ** 2.2
            done = False
        if (
            target.get("colourfulness") is not None
            and abs(got["colourfulness"] - target["colourfulness"])
            > TONE_TOLERANCE["colourfulness"]
        ):
            s_new = s_now * target["colourfulness"] / max(got["colourfulness"], 0.1)
            done = False
        t_new = float(np.clip(t_new, *TONE_BOUNDS["auto_exposure"]))
        s_new = float(np.clip(s_new, *TONE_BOUNDS["saturation"]))
        if done or i == rounds or (t_new, s_new) == (t_now, s_now):  # on target, or at a bound
            break
        cfg = with_tone(cfg, t_new, s_new)
    return cfg, history


def config_toml(config, timing: bool = False, tone: bool = False) -> str:
    """The [ego] and [objects] motion ranges of ``config`` (with ``timing``, its [render]
    frame rate, readout and exposures too; with ``tone``, its [camera] metering target and
    saturation) as a generate config file."""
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
    if tone:
        target, saturation = tone_of(config)
        lines += [
            "# and the camera's metering and colour fitted to the pairs' brightness and colourfulness",
            "[camera]",
            f"auto_exposure = {target:.4g}",
            f"rs = {{ saturation = {saturation:.4g} }}",
            f"gs = {{ saturation = {saturation:.4g} }}",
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
def calibrate(
    pairs_root: Path,
    layout: str = "auto",
    rssim: Path | None = None,
    method: str = "dis",
    fit: bool = False,
    config_path: Path | None = None,
    out: Path = Path("calibration"),
    readout_ratio: float = 1.0,
) -> list[Path]:
    """`rssim calibrate`: figures of the pairs (and of an rssim dataset, with the same
    instrument and its ground truth), the unroll figures of both (`unroll_figures`, with
    ``readout_ratio`` for pairs that record none); with ``fit`` a config whose motion and
    timing reproduce the pairs.  Everything is validated and measured before the first file is written."""
    from ...io import check_path, write_json, write_text
    from ..config import load_config

    check_path(out, "--out")
    if not 0 <= readout_ratio <= 2:  # NaN fails too
        raise RssimError(f"--readout-ratio {readout_ratio}: must be in [0, 2]")
    if out.exists() and not out.is_dir():
        raise RssimError(f"--out {out}: is a file")
    config = load_config(config_path)
    sets: dict[str, dict] = {}
    report: dict = {"instrument": {"flow": method, "width": WIDTH, "quantiles": list(QUANTILES)}}
    for name, root, lay in (("pairs", pairs_root, layout), ("rssim", rssim, "bsrscd")):
        if root is None:
            continue
        figures = measure(find_pairs(root, lay), method, readout_ratio=readout_ratio)
        if name == "pairs":
            wanted = figures_of(figures)  # what the timing fit matches
        report[name] = {
            "root": str(Path(root).resolve()),
            "measured": figures["measured"],
            "image": figures["image"],
        }
        for key in ("readout_ratio", "unroll"):
            if key in figures:
                report[name][key] = figures[key]
        sets[f"{name} ({method})"] = {"frames": figures["per_frame_measured"]}
        if "ground_truth" in figures:
            report[name]["ground_truth"] = figures["ground_truth"]
            sets[f"{name} (ground truth)"] = {"frames": figures["per_frame_ground_truth"]}
        blur = blur_stats(root) if lay in ("bsrscd", "auto") else None
        if blur is not None:
            report[name]["blur_ground_truth"] = blur
            sets[f"{name} (ground truth)"]["blur"] = blur_values(root)
    toml = None
    if fit:
        target = wanted["p95"]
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
        fitted, tone_rounds = fit_tone(fitted, wanted)
        target_ae, saturation = tone_of(fitted)
        report["fit"]["tone"] = {
            "target": {k: wanted[k] for k in TONE_TOLERANCE},
            "rounds": tone_rounds,
            "auto_exposure": target_ae,
            "saturation": saturation,
            "note": "third stage: rendered probes (12 sequences x 1 frame at 320x240, 2 "
            "spp, through the camera pipeline) read by the same instrument; the "
            "rig's metering target and both cameras' saturation set until the probes "
            "measure the pairs' median brightness and colourfulness (grey pairs: "
            "brightness only)",
        }
        if report["pairs"].get("unroll", {}).get("per_line_share") is not None:
            from .shake_fit import shake_stage

            fitted, report["fit"]["shake"] = shake_stage(
                fitted,
                report["pairs"]["unroll"]["per_line_share"],
                lambda c: probe_measure(c, 8, (320, 240), 3, 2)["unroll"],
                keep_motion_of(fitted),
            )
        toml = config_toml(fitted, timing=True, tone=True)
    written = [out / "calibration.json", out / "calibration.png"]
    write_json(written[0], report)
    histogram(sets, written[1])
    if toml is not None:
        written.append(out / "calibrated.toml")
        write_text(written[2], toml)
    return written
