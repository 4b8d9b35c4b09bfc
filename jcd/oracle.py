"""The oracle warp: how far a corrector that only warps could go.  A measurement of the
headroom, never a method -- it reads the target.

* On rssim data (the sequence has its exact ``rs_to_gs`` ground truth, `jcd.data`): the
  current RS frame backward-warped by that field (``gs(q) = rs(q - d(q))``, the field
  taken at the GS position: exact for smooth fields).
* Elsewhere (real pairs): the current RS frame warped by OpenCV's DIS flow estimated from
  the target to it (``gs(x) ~ rs(x + f(x))``).

Every table labels its row with `LABELS`, so an oracle is never read as a method.  A
corrector's share of the gap is (its PSNR - the unroll's) / (the oracle's - the unroll's).

Shapes: current, target (3, H, W) in [0, 1]; rs_to_gs (2, H, W), NaN where unknown.
"""

from __future__ import annotations

import math

import torch

from .ops import backward_warp

#: how each kind of oracle is named in every table
LABELS = {
    "rs_to_gs": "oracle: warp by the exact rs_to_gs (a measurement)",
    "target_flow": "oracle: warp by DIS flow from the target (a measurement)",
}
#: the share of pixels with ground truth above which the exact field is used
KNOWN = 0.99


def oracle(
    current: torch.Tensor, target: torch.Tensor, rs_to_gs: torch.Tensor | None
) -> tuple[torch.Tensor, str]:
    """(the oracle's image (3, H, W), its kind: a key of `LABELS`)."""
    if rs_to_gs is not None:
        known = torch.isfinite(rs_to_gs).all(0)
        if float(known.float().mean()) > KNOWN:
            field = torch.nan_to_num(rs_to_gs, nan=0.0, posinf=0.0, neginf=0.0)
            return backward_warp(current[None], field[None])[0].clamp(0, 1), "rs_to_gs"
    from .unroll import flow_batch

    flow = flow_batch(target[None], current[None])  # target(x) ~ current(x + f)
    return backward_warp(current[None], -flow)[0].clamp(0, 1), "target_flow"


def gap_share(psnr: float, unroll: float, oracle_psnr: float) -> float | None:
    """The share of the unroll-to-oracle gap a corrector closes (None without a gap)."""
    if not all(math.isfinite(v) for v in (psnr, unroll, oracle_psnr)):
        return None
    gap = oracle_psnr - unroll
    return (psnr - unroll) / gap if gap > 1e-6 else None
