"""Where a corrector's headroom lies, read the same way on real pairs and on rssim data.

For a pair (previous RS frame, RS frame, GS target), each frame resampled to the
instrument's width (`instrument.WIDTH`, which `instrument.measure` passes) so that both
sides are read at one scale, and the scan top to bottom:

* identity: the RS frame itself;
* unroll: the classical constant-velocity unroll (`jcd unroll`'s model): the RS frame
  fetched at p - u(p), u = r * tm(p) * F(p), F the DIS flow from the RS frame to the
  previous one, tm the line's time (``y / (H - 1) - 1/2``), r the readout ratio;
* oracle: the RS frame fetched at p + G(p), G the DIS flow from the GS target to the RS
  frame (it reads the target: a measurement of the headroom, never a method);
* per line: the unroll's field plus the best correction that is the same along each line
  (per line, the median over the line of the oracle's field minus the unroll's): what a
  corrector of camera rotation alone (shake) could win.

Figures (PSNR on 8-bit RGB, means over pairs): ``unroll_gain_db`` = unroll - identity,
``oracle_gain_db`` = oracle - unroll, and ``per_line_share`` = (per line - unroll) /
(oracle - unroll): near 1 where the unroll's error is line-wise (shake), near 0 where it
is local (parallax, occlusions, movers).  Issue 38 measured 40 % on rssim's Fastec-like
data against 3-16 % on the real pairs; the generator is fitted until they agree.
"""

from __future__ import annotations

import numpy as np


def _dis(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(H, W, 2) DIS flow (medium preset, as `jcd unroll`) from 8-bit grey a to b.  Not
    `jcd.unroll.dis_flow` itself: rssim does not depend on the training package (torch);
    nor the instrument's `_dis`, whose variational refinement `jcd unroll` does not use."""
    import cv2

    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)  # type: ignore[attr-defined]
    return dis.calc(a, b, None)


def _to8(rgb: np.ndarray, width: int) -> np.ndarray:
    """(H, W, 3) or (H, W) values in [0, 1] -> (H, W, 3) uint8 at ``width`` px wide."""
    import cv2

    img = np.clip(np.round(rgb * 255), 0, 255).astype(np.uint8)
    img = np.repeat(img[..., None], 3, -1) if img.ndim == 2 else img[..., :3]
    h, w = img.shape[:2]
    if w == width:
        return img
    size = (width, max(1, round(h * width / w)))
    return cv2.resize(img, size, interpolation=cv2.INTER_AREA if w > width else cv2.INTER_LINEAR)


def _fetch(img: np.ndarray, field: np.ndarray) -> np.ndarray:
    """``img`` sampled at p - field(p) (bilinear, borders replicated)."""
    import cv2

    h, w = img.shape[:2]
    ys, xs = np.mgrid[:h, :w].astype(np.float32)
    return cv2.remap(
        img,
        xs - field[..., 0],
        ys - field[..., 1],
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    """8-bit PSNR as `jcd.metrics.psnr` scores (inf, without scikit-image's divide-by-zero
    warning, for identical frames: flat pairs)."""
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)


def pair_psnrs(
    prev: np.ndarray, rs: np.ndarray, gs: np.ndarray, readout_ratio: float, width: int
) -> dict:
    """One pair's PSNRs {identity, unroll, oracle, per_line}, read at ``width`` px wide.
    Frames (H, W[, 3]) in [0, 1]."""
    import cv2

    p8, r8, g8 = (_to8(x, width) for x in (prev, rs, gs))
    grey = [cv2.cvtColor(x, cv2.COLOR_RGB2GRAY) for x in (p8, r8, g8)]
    h = r8.shape[0]
    tm = (np.arange(h, dtype=np.float32) / max(h - 1, 1) - 0.5)[:, None, None]
    unroll = _dis(grey[1], grey[0]) * np.float32(readout_ratio) * tm
    oracle = -_dis(grey[2], grey[1])  # gs(p) ~ rs(p + G): fetch at p - (-G)
    per_line = unroll + np.median(oracle - unroll, axis=1, keepdims=True)
    return {
        "identity": _psnr(r8, g8),
        "unroll": _psnr(_fetch(r8, unroll), g8),
        "oracle": _psnr(_fetch(r8, oracle), g8),
        "per_line": _psnr(_fetch(r8, per_line), g8),
    }


def summarize_unroll(per_pair: list[dict], ratios: set[float], width: int) -> dict:
    """The figures over pairs (module docstring); ``ratios``: the readout ratios used,
    ``width``: the width the pairs were read at."""
    mean = {k: float(np.mean([p[k] for p in per_pair])) for k in per_pair[0]}
    gap = mean["oracle"] - mean["unroll"]
    return {
        "pairs": len(per_pair),
        "readout_ratio": sorted(round(r, 4) for r in ratios),
        **{f"{k}_psnr": round(v, 3) for k, v in mean.items()},
        "unroll_gain_db": round(mean["unroll"] - mean["identity"], 3),
        "oracle_gain_db": round(gap, 3),
        "per_line_share": round((mean["per_line"] - mean["unroll"]) / gap, 4)
        if gap > 1e-6
        else None,
        "note": f"frames at {width} px wide; DIS flows; the oracle reads the target (a "
        "measurement); per_line_share: the part of the unroll-to-oracle gap a correction "
        "constant along each line removes",
    }
