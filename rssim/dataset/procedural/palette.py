"""Colours of what a street is made of (no drjit): car paint, clothes, bare ground.

Uniform RGB draws made pink gravel, purple people and pastel cars -- what gave the
frames away at a glance (docs/realism_glance_sheet.jpg).  Each palette is a list of
(weight, linear RGB albedo); `pick` turns three uniform numbers into one colour, so a
call site that drew ``rng.uniform(lo, hi, 3)`` before draws ``rng.random(3)`` now and
every later draw of the street stays where it was.

* `CAR_PAINT`: the shares of the world's cars by colour in Axalta's Global Automotive
  Color Popularity Report 2022 (white 34 %, black 21 %, grey 19 %, blue 8 %, red 5 %,
  green 1 %; silver the rest of the four neutrals' 82 %, 8 %; the remaining 4 % split
  here between beige/brown and yellow/orange); albedos are rssim's estimates of each
  paint's diffuse base (the clear coat is the BSDF's).
* `CLOTHES`: street wear is mostly dark and neutral (rssim's estimate: no survey);
  `HAIR` likewise.
* `STREET_PAINT`: bins, bollards and boards: municipal dark green, black and grey, and
  the traffic colours (rssim's estimate).
* `GROUND`: a grey photograph tinted as gravel, soil or grass.
"""

from __future__ import annotations

import numpy as np

Palette = list[tuple[float, tuple[float, float, float]]]

CAR_PAINT: Palette = [
    (34, (0.75, 0.75, 0.73)),  # white
    (21, (0.025, 0.025, 0.028)),  # black
    (19, (0.16, 0.16, 0.17)),  # grey
    (8, (0.42, 0.43, 0.45)),  # silver
    (8, (0.03, 0.07, 0.22)),  # blue
    (5, (0.38, 0.03, 0.03)),  # red
    (2, (0.30, 0.22, 0.14)),  # beige / brown
    (1, (0.04, 0.14, 0.06)),  # green
    (2, (0.60, 0.45, 0.05)),  # yellow, orange, gold
]

CLOTHES: Palette = [
    (30, (0.03, 0.03, 0.035)),  # black
    (15, (0.10, 0.10, 0.10)),  # charcoal
    (12, (0.03, 0.05, 0.12)),  # navy
    (12, (0.10, 0.16, 0.28)),  # denim
    (10, (0.30, 0.30, 0.30)),  # grey
    (8, (0.40, 0.33, 0.22)),  # beige, khaki
    (5, (0.16, 0.10, 0.06)),  # brown
    (4, (0.70, 0.70, 0.68)),  # white
    (2, (0.35, 0.05, 0.05)),  # red
    (2, (0.08, 0.16, 0.08)),  # green
]

HAIR: Palette = [
    (35, (0.02, 0.015, 0.012)),  # black
    (30, (0.06, 0.035, 0.02)),  # dark brown
    (15, (0.15, 0.08, 0.04)),  # brown
    (10, (0.40, 0.30, 0.15)),  # blond
    (10, (0.35, 0.35, 0.35)),  # grey
]

STREET_PAINT: Palette = [
    (20, (0.03, 0.08, 0.05)),  # dark green
    (20, (0.03, 0.03, 0.03)),  # black
    (20, (0.25, 0.26, 0.27)),  # grey, galvanised
    (10, (0.45, 0.04, 0.03)),  # traffic red
    (8, (0.70, 0.50, 0.02)),  # traffic yellow
    (7, (0.03, 0.12, 0.40)),  # traffic blue
    (5, (0.65, 0.18, 0.02)),  # orange
    (10, (0.70, 0.70, 0.68)),  # white
]

GROUND: dict[str, Palette] = {
    "gravel": [(3, (0.72, 0.70, 0.66)), (2, (0.66, 0.60, 0.52)), (1, (0.60, 0.62, 0.64))],
    "grass": [(3, (0.42, 0.55, 0.25)), (2, (0.50, 0.52, 0.28)), (1, (0.58, 0.52, 0.34))],
}


def pick(palette: Palette, u) -> np.ndarray:
    """The colour three uniforms ``u`` in [0, 1) choose: ``u[0]`` an entry by weight,
    ``u[1]`` its brightness (0.8-1.2x), ``u[2]`` a slight warm-cool shift (+-5 %), so that
    no two picks are quite the same; (3,) linear RGB in [0, 1]."""
    u = np.asarray(u, dtype=np.float64)
    weights = np.array([w for w, _ in palette], dtype=np.float64)
    k = int(np.searchsorted(np.cumsum(weights) / weights.sum(), u[0], side="right"))
    base = np.array(palette[min(k, len(palette) - 1)][1])
    shift = 1 + 0.05 * (2 * u[2] - 1) * np.array([1.0, 0.0, -1.0])
    return np.clip(base * (0.8 + 0.4 * u[1]) * shift, 0.0, 1.0)
