"""The shake fit (`rssim calibrate --fit`'s last stage): the camera's high-frequency
rotation set so that rendered probes leave the classical unroll the same *kind* of error
as the pairs.

Constant velocity misplaces each line by its own amount when the rotation rate changes
within the frame (hand tremor, a vehicle's vibration: `SHAKE_FIELDS`), and locally where
depth, occlusions and movers differ.  The unroll figures' ``per_line_share``
(`unroll_figures`) tells the two apart; a learner trained on data with too much shake
learns to correct lines that real footage does not misplace (issue 38: rssim's
Fastec-like data read 50 % against 16 % and 3 % for the real fastec and carla pairs, and a
line-wise corrector trained on it lost 0.3 and 2.8 dB on them).  The fit scales the shake
ranges by one factor until the probes read the pairs' share: the share grows with the
factor, so each round moves the factor by the secant through the last two rounds (the
first step halves or doubles it).  The probes render the same streets every round (fixed
seeds), so a round's change is the shake's alone.

Where no shake reaches the pairs' share (the factor at its bound 0), the stage goes on to
the *swings* (`SWING_FIELDS`: a hand's sway, a car's suspension), which the angle caps of
`rssim.description.ego_motion.AXIS_ANGLE_RMS` make quick: a second factor in [0, 1]
scales them, and every round restores the image motion the probes had before (the median
p95 of the ground-truth displacement, `fit.fit_motion_scale` over every speed), so the
motion the swings give up comes back as pans and translation, whose constant rates leave
the unroll no line-wise error.  What it trades is the issue's own lever: shake against
translation.
"""

from __future__ import annotations

import dataclasses

#: the [ego] ranges of high-frequency rotation the shake factor multiplies
SHAKE_FIELDS = ("tremor", "vibration")
#: the factor's bounds: none, to four times the config's
SHAKE_BOUNDS = (0.0, 4.0)
#: the [ego] ranges of the capped swings the second factor multiplies
SWING_FIELDS = ("sway", "suspension")
#: its bounds: none, to the config's (faster swings only add line-wise error)
SWING_BOUNDS = (0.0, 1.0)
#: a round is on target when its share is within this of the pairs'
SHARE_TOLERANCE = 0.04


def _scaled(config, fields: tuple[str, ...], factor: float):
    """``config`` with the [ego] ranges ``fields`` multiplied by ``factor``."""
    ego = config.ego
    scaled = {f: tuple(round(v * factor, 4) for v in getattr(ego, f)) for f in fields}
    return dataclasses.replace(config, ego=dataclasses.replace(ego, **scaled))


def with_shake(config, factor: float):
    """``config`` with its `SHAKE_FIELDS` ranges multiplied by ``factor``."""
    return _scaled(config, SHAKE_FIELDS, factor)


def closest_round(history: list[dict], target_share: float) -> int:
    """The index of the (first) round whose per-line share is nearest ``target_share``
    (a round without one counts as 0)."""
    return min(
        range(len(history)),
        key=lambda i: abs((history[i]["per_line_share"] or 0.0) - target_share),
    )


def _fit_factor(configure, target_share: float, probe, key: str, bounds, rounds: int):
    """The factor whose ``probe(configure(factor))`` reads ``target_share`` (module
    docstring: secant steps from 1, halving or doubling first) -> (the closest round's
    factor, each round's {key, per_line_share, oracle_gain_db, unroll_gain_db})."""
    history: list[dict] = []
    tried: list[float] = []  # unrounded: configure's own factors
    factor = 1.0
    for i in range(rounds + 1):
        got = probe(configure(factor))
        tried.append(factor)
        history.append(
            {
                key: round(factor, 4),
                "per_line_share": got["per_line_share"],
                "oracle_gain_db": got["oracle_gain_db"],
                "unroll_gain_db": got.get("unroll_gain_db"),
            }
        )
        share = got["per_line_share"]
        if share is None or abs(share - target_share) <= SHARE_TOLERANCE or i == rounds:
            break
        if len(history) == 1 or history[-2]["per_line_share"] == share:
            new = factor * (0.5 if share > target_share else 2.0)
        else:
            f0, s0 = history[-2][key], history[-2]["per_line_share"]
            new = factor + (target_share - share) * (factor - f0) / (share - s0)
        new = min(max(new, bounds[0]), bounds[1])
        if new == factor:  # at a bound: this lever alone cannot reach the target
            break
        factor = new
    return tried[closest_round(history, target_share)], history


def fit_shake(config, target_share: float, probe, rounds: int = 4):
    """(``config`` with its shake scaled so that probes read ``target_share``, each round's
    {shake_factor, per_line_share, oracle_gain_db, unroll_gain_db}).  ``probe(config)`` ->
    the unroll figures of probes rendered from it (`calibrate --fit`:
    `fit.probe_measure`'s, 8 streets x 3 frames at 320x240, 2 spp)."""
    factor, history = _fit_factor(
        lambda f: with_shake(config, f), target_share, probe, "shake_factor", SHAKE_BOUNDS, rounds
    )
    return with_shake(config, factor), history


def fit_swings(config, target_share: float, probe, keep_motion, rounds: int = 3):
    """(``config`` with its `SWING_FIELDS` scaled by a factor in `SWING_BOUNDS` and its
    image motion kept, each round's {swing_factor, ...}): as `fit_shake`, with
    ``keep_motion(config)`` -> the config with every speed rescaled so that its probes
    move as ``config``'s did (`calibrate --fit`: `fit.fit_motion_scale` to the median p95
    before the swings changed)."""

    made: dict[float, object] = {1.0: config}  # keep_motion probes: each factor once

    def configure(factor: float):
        if factor not in made:
            made[factor] = keep_motion(_scaled(config, SWING_FIELDS, factor))
        return made[factor]

    factor, history = _fit_factor(
        configure, target_share, probe, "swing_factor", SWING_BOUNDS, rounds
    )
    return configure(factor), history


def shake_stage(config, target_share: float, probe, keep_motion=None) -> tuple:
    """(the fitted config, the fit's report entry): `fit_shake` as `rssim calibrate --fit`
    runs and reports it, then -- given ``keep_motion`` and where the shake at its bound 0
    still reads above the pairs' share -- `fit_swings`."""
    readings: dict[str, dict] = {}

    def read(c):  # the swings start where the shake ended: one probe for both
        if repr(c) not in readings:
            readings[repr(c)] = probe(c)
        return readings[repr(c)]

    if all(v == 0 for f in SHAKE_FIELDS for v in getattr(config.ego, f)):
        # no shake to scale (a config fitted before): its share is the bound's
        fitted, rounds, at_bound = config, [], True
        share = read(config)["per_line_share"] if keep_motion is not None else None
    else:
        fitted, rounds = fit_shake(config, target_share, read)
        best = rounds[closest_round(rounds, target_share)]
        share, at_bound = best["per_line_share"], best["shake_factor"] == SHAKE_BOUNDS[0]
    entry: dict = {"target_per_line_share": target_share, "rounds": rounds}
    if (
        keep_motion is not None
        and share is not None
        and share > target_share + SHARE_TOLERANCE
        and at_bound
    ):
        fitted, entry["swing_rounds"] = fit_swings(fitted, target_share, read, keep_motion)
    entry["fields"] = {f: list(getattr(fitted.ego, f)) for f in (*SHAKE_FIELDS, *SWING_FIELDS)}
    entry["note"] = (
        "fourth stage: rendered probes (8 sequences x 3 frames at 320x240, 2 spp) read by "
        "the unroll figures; the [ego] shake ranges scaled by one factor until the probes' "
        "per-line share of the unroll-to-oracle gap is the pairs'; where no shake reaches "
        "it, the swings scaled by a second factor with the image motion kept (every speed "
        "rescaled to the median p95 before) (rssim.dataset.measure.shake_fit)"
    )
    return fitted, entry
