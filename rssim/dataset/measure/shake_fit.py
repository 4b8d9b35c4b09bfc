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
"""

from __future__ import annotations

import dataclasses

#: the [ego] ranges of high-frequency rotation the shake factor multiplies
SHAKE_FIELDS = ("tremor", "vibration")
#: the factor's bounds: none, to four times the config's
SHAKE_BOUNDS = (0.0, 4.0)
#: a round is on target when its share is within this of the pairs'
SHARE_TOLERANCE = 0.04


def with_shake(config, factor: float):
    """``config`` with its `SHAKE_FIELDS` ranges multiplied by ``factor``."""
    ego = config.ego
    scaled = {f: tuple(round(v * factor, 4) for v in getattr(ego, f)) for f in SHAKE_FIELDS}
    return dataclasses.replace(config, ego=dataclasses.replace(ego, **scaled))


def fit_shake(config, target_share: float, probe, rounds: int = 4):
    """(``config`` with its shake scaled so that probes read ``target_share``, each round's
    {factor, per_line_share, oracle_gain_db}).  ``probe(config)`` -> the unroll figures of
    probes rendered from it (`calibrate --fit`: `fit.probe_measure`'s, 8 streets x 3
    frames at 320x240, 2 spp)."""
    history: list[dict] = []
    factor = 1.0
    for i in range(rounds + 1):
        got = probe(with_shake(config, factor))
        history.append(
            {
                "shake_factor": round(factor, 4),
                "per_line_share": got["per_line_share"],
                "oracle_gain_db": got["oracle_gain_db"],
            }
        )
        share = got["per_line_share"]
        if share is None or abs(share - target_share) <= SHARE_TOLERANCE or i == rounds:
            break
        if len(history) == 1 or history[-2]["per_line_share"] == share:
            new = factor * (0.5 if share > target_share else 2.0)
        else:
            f0, s0 = history[-2]["shake_factor"], history[-2]["per_line_share"]
            new = factor + (target_share - share) * (factor - f0) / (share - s0)
        new = min(max(new, SHAKE_BOUNDS[0]), SHAKE_BOUNDS[1])
        if new == factor:  # at a bound: shake alone cannot reach the target
            break
        factor = new
    best = min(history, key=lambda h: abs((h["per_line_share"] or 0.0) - target_share))
    return with_shake(config, best["shake_factor"]), history


def shake_stage(config, target_share: float, probe) -> tuple:
    """(the fitted config, the fit's report entry): `fit_shake` as `rssim calibrate --fit`
    runs and reports it."""
    fitted, rounds = fit_shake(config, target_share, probe)
    return fitted, {
        "target_per_line_share": target_share,
        "rounds": rounds,
        "fields": {f: list(getattr(fitted.ego, f)) for f in SHAKE_FIELDS},
        "note": "fourth stage: rendered probes (8 sequences x 3 frames at 320x240, 2 spp) "
        "read by the unroll figures; the [ego] shake ranges scaled by one factor until the "
        "probes' per-line share of the unroll-to-oracle gap is the pairs' "
        "(rssim.dataset.measure.shake_fit)",
    }
