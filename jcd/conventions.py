"""On-disk conventions jcd reads (docs/conventions.md), without importing torch."""

from __future__ import annotations

import math

#: dataset layouts: BS-RSCD (which rssim writes), Fastec-RS, pairs; auto detects them
LAYOUTS = ("bsrscd", "fastec", "pairs", "auto")
#: scan directions of a rolling shutter
DIRECTIONS = ("top_to_bottom", "bottom_to_top", "left_to_right", "right_to_left")
#: a pairs sequence: two RS frames and the GS target of the second
PAIR_FILES = ("rs_0.png", "rs_1.png", "gs_1.png")
#: readout span / frame period of a camera (the classical unroll's r): 0 (global shutter)
#: up to 2 (a readout as long as two frames)
MAX_READOUT_RATIO = 2.0


def is_readout_ratio(r: float) -> bool:
    return math.isfinite(r) and 0 <= r <= MAX_READOUT_RATIO
