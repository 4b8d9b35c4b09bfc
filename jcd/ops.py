"""JCD's custom operators, in pure PyTorch (CPU and GPU, autograd throughout).

* `correlation`: PWC-style cost volume, kernel 1, max displacement d -> (2d+1)^2 channels,
  averaged over feature channels.
* `forward_warp`: differentiable forward warping by Gaussian splatting (the paper's DFW):
  every source pixel p moves to q = p + D(p) and adds its feature to the 5x5 target
  pixels around round(q) with weight exp(-|t - q|^2 / (2 * 0.5)); the output is
  sum(w f) / (sum(w) + 1e-8).  Splatting blurs: an integer shift is reproduced only up to
  the normalised kernel.
* `backward_warp`: bilinear resampling of an image at ``x - D(x)`` (borders replicated):
  with D the RS -> GS displacement evaluated on the GS grid, this is the GS image to
  first order (the classical unroll's remap, differentiable).
* `deform_conv3x3`: modulated deformable convolution, torchvision's maths, faster on CPU.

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
            out.append((f1 * padded[:, :, dy : dy + h, dx : dx + w]).mean(1))
    return torch.stack(out, 1)


def forward_warp(
    features: torch.Tensor, displacement: torch.Tensor, radius: int = 2
) -> torch.Tensor:
    """Splat ``features`` forward along ``displacement``.

    features: (B, C, H, W).  displacement: (B, 2, H, W), (dx, dy) in pixels.
    Returns (B, C, H, W); target pixels that receive nothing are 0.
    """
    b, c, h, w = features.shape
    ys, xs = torch.meshgrid(
        torch.arange(h, device=features.device, dtype=features.dtype),
        torch.arange(w, device=features.device, dtype=features.dtype),
        indexing="ij",
    )
    qx = xs + displacement[:, 0]  # (B, H, W)
    qy = ys + displacement[:, 1]
    # a non-finite displacement (a diverged model) splats nothing: moved off the image, where
    # every tap is outside, instead of turning into an out-of-range index
    finite = torch.isfinite(qx) & torch.isfinite(qy)
    off = torch.full_like(qx, -3.0 - radius)
    qx, qy = torch.where(finite, qx, off), torch.where(finite, qy, off)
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


def backward_warp(image: torch.Tensor, displacement: torch.Tensor) -> torch.Tensor:
    """``image`` sampled at ``x - displacement(x)``.

    image: (B, C, H, W); displacement: (B, 2, H, W), (dx, dy) in pixels.  Returns
    (B, C, H, W); samples outside the image take the nearest border pixel.
    """
    b, c, h, w = image.shape
    ys, xs = torch.meshgrid(
        torch.arange(h, device=image.device, dtype=image.dtype),
        torch.arange(w, device=image.device, dtype=image.dtype),
        indexing="ij",
    )
    px = xs - displacement[:, 0]
    py = ys - displacement[:, 1]
    # align_corners=True: -1..1 are the centres of pixels 0..W-1
    grid = torch.stack([2 * px / max(w - 1, 1) - 1, 2 * py / max(h - 1, 1) - 1], -1)
    return F.grid_sample(image, grid, mode="bilinear", padding_mode="border", align_corners=True)


def deform_conv3x3(
    x: torch.Tensor,
    offset: torch.Tensor,
    mask: torch.Tensor,
    weight: torch.Tensor,
    bias: torch.Tensor,
    groups: int,
) -> torch.Tensor:
    """Modulated deformable 3x3 convolution (DCNv2), stride 1, padding 1: the same maths as
    ``torchvision.ops.deform_conv2d`` (tested equal within float tolerance), written with
    ``grid_sample`` and one matmul because torchvision's CPU backward took 44 % of a
    training step (benchmarks/jcd_speed.py).

    x: (B, C, H, W); offset: (B, 2 * groups * 9, H, W), (dy, dx) per group and tap, taps
    row-major; mask: (B, groups * 9, H, W); weight: (O, C, 3, 3); bias: (O,).
    Returns (B, O, H, W).  Samples outside the image read 0 (bilinear, as torchvision).
    """
    b, c, h, w = x.shape
    g = groups
    ys, xs = torch.meshgrid(
        torch.arange(h, device=x.device, dtype=x.dtype),
        torch.arange(w, device=x.device, dtype=x.dtype),
        indexing="ij",
    )
    off = offset.reshape(b, g, 9, 2, h, w)
    m = mask.reshape(b, g, 9, 1, h, w)
    taps = torch.arange(9, device=x.device)
    ky = (taps // 3 - 1).to(x.dtype).view(1, 1, 9, 1, 1)
    kx = (taps % 3 - 1).to(x.dtype).view(1, 1, 9, 1, 1)
    py = ys + ky + off[:, :, :, 0]  # (B, G, 9, H, W) sample rows
    px = xs + kx + off[:, :, :, 1]
    # grid_sample's align_corners=True maps -1..1 onto pixel centres 0..W-1
    grid = torch.stack(
        [2 * px / max(w - 1, 1) - 1, 2 * py / max(h - 1, 1) - 1], -1
    )  # (B, G, 9, H, W, 2)
    grid = grid.reshape(b * g, 9 * h, w, 2)
    sampled = F.grid_sample(
        x.reshape(b * g, c // g, h, w),
        grid,
        mode="bilinear",
        padding_mode="zeros",
        align_corners=True,
    )  # (B*G, C/G, 9*H, W)
    sampled = sampled.reshape(b, g, c // g, 9, h, w) * m.reshape(b, g, 1, 9, h, w)
    cols = sampled.reshape(b, c * 9, h * w)  # channel-major, then tap: weight's (C, 3, 3) order
    out = torch.matmul(weight.reshape(weight.shape[0], c * 9), cols)
    return (out + bias.view(1, -1, 1)).reshape(b, -1, h, w)
