"""JCD's two custom operators, in pure PyTorch (CPU and GPU, autograd throughout).

* `correlation`: PWC-style cost volume, kernel 1, max displacement d -> (2d+1)^2 channels,
  averaged over feature channels.
* `forward_warp`: differentiable forward warping by Gaussian splatting (the paper's DFW):
  every source pixel p moves to q = p + D(p) and adds its feature to the 5x5 target
  pixels around round(q) with weight exp(-|t - q|^2 / (2 * 0.5)); the output is
  sum(w f) / (sum(w) + 1e-8).  Splatting blurs: an integer shift is reproduced only up to
  the normalised kernel.

Coordinates are pixel indices (x right, y down); displacements are in pixels.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

SIGMA2 = 0.5
EPS = 1e-8


def correlation(f1: torch.Tensor, f2: torch.Tensor, max_disp: int = 4) -> torch.Tensor:
    """Cost volume between f1 and f2 shifted by every (dx, dy) in [-d, d]^2.

    f1, f2: (B, C, H, W).  Returns (B, (2d+1)^2, H, W); channel (dy + d) * (2d+1) + (dx + d)
    holds mean_c f1[c, y, x] * f2[c, y + dy, x + dx] (zero outside f2).
    """
    b, c, h, w = f1.shape
    padded = F.pad(f2, (max_disp,) * 4)
    out = []
    for dy in range(2 * max_disp + 1):
        for dx in range(2 * max_disp + 1):
            out.append((f1 * padded[:, :, dy:dy + h, dx:dx + w]).mean(1))
    return torch.stack(out, 1)


def forward_warp(features: torch.Tensor, displacement: torch.Tensor, radius: int = 2) -> torch.Tensor:
    """Splat ``features`` forward along ``displacement``.

    features: (B, C, H, W).  displacement: (B, 2, H, W), (dx, dy) in pixels.
    Returns (B, C, H, W); target pixels that receive nothing are 0.
    """
    b, c, h, w = features.shape
    ys, xs = torch.meshgrid(torch.arange(h, device=features.device, dtype=features.dtype),
                            torch.arange(w, device=features.device, dtype=features.dtype),
                            indexing="ij")
    qx = xs + displacement[:, 0]  # (B, H, W)
    qy = ys + displacement[:, 1]
    rx, ry = torch.round(qx).detach(), torch.round(qy).detach()
    num = features.new_zeros(b, c, h * w)
    den = features.new_zeros(b, 1, h * w)
    flat = features.reshape(b, c, h * w)
    for oy in range(-radius, radius + 1):
        for ox in range(-radius, radius + 1):
            tx, ty = rx + ox, ry + oy
            inside = (tx >= 0) & (tx <= w - 1) & (ty >= 0) & (ty <= h - 1)
            weight = torch.exp(-((tx - qx) ** 2 + (ty - qy) ** 2) / (2 * SIGMA2)) * inside
            index = (ty.clamp(0, h - 1) * w + tx.clamp(0, w - 1)).long().reshape(b, 1, h * w)
            weight = weight.reshape(b, 1, h * w)
            num = num.scatter_add(2, index.expand(b, c, h * w), flat * weight)
            den = den.scatter_add(2, index, weight)
    return (num / (den + EPS)).reshape(b, c, h, w)
