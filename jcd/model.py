"""JCD (Zhong et al., CVPR 2021): joint rolling-shutter correction and deblurring.

Structure as published (docs/jcd.md sums up the paper and its protocol): a shared encoder for
the three RS frames, correlation-based motion estimation (current<->previous and
current<->next) whose flow, a velocity, times the row-time map gives the displacement
field; forward warping of the *current* frame's features by Gaussian splatting; a
residual-dense deblurring stream on the current frame; deformable-attention fusion and a
coarse-to-fine decoder with outputs at 1/4, 1/2 and full scale.

Shapes: B batch, H x W the input size (multiples of 4), c = (32, 64, 128) * width.
Each output image is predicted as a residual on the current RS frame at its scale
(a choice the paper does not spell out), and the residual heads start at zero
(``identity_init``), so a fresh model returns its input exactly and training starts from
the identity's score instead of below it.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F
from .ops import correlation, deform_conv3x3, forward_warp

MAX_DISP = 4
DCN_GROUPS = 8


def conv(cin: int, cout: int, k: int = 3, stride: int = 1) -> nn.Conv2d:
    return nn.Conv2d(cin, cout, k, stride, k // 2)


class ResBlock(nn.Module):
    """conv-ReLU-conv + identity: (B, n, h, w) -> (B, n, h, w)."""

    def __init__(self, n: int):
        super().__init__()
        self.body = nn.Sequential(conv(n, n), nn.ReLU(inplace=True), conv(n, n))

    def forward(self, x):
        return x + self.body(x)


def res_stack(n: int, count: int = 3) -> nn.Sequential:
    return nn.Sequential(*[ResBlock(n) for _ in range(count)])


class Encoder(nn.Module):
    """(B, 3, H, W) -> features at 1, 1/2, 1/4: (B, c0, H, W), (B, c1, H/2, W/2), (B, c2, H/4, W/4)."""

    def __init__(self, c: tuple[int, int, int]):
        super().__init__()
        self.s1 = nn.Sequential(conv(3, c[0], 7), nn.ReLU(inplace=True), res_stack(c[0]))
        self.s2 = nn.Sequential(conv(c[0], c[1], 3, 2), nn.ReLU(inplace=True), res_stack(c[1]))
        self.s4 = nn.Sequential(conv(c[1], c[2], 3, 2), nn.ReLU(inplace=True), res_stack(c[2]))

    def forward(self, x):
        f1 = self.s1(x)
        f2 = self.s2(f1)
        return f1, f2, self.s4(f2)


class DenseFlowHead(nn.Module):
    """PWC-style densely connected conv stack: (B, cin, h, w) -> flow (B, 2, h, w)."""

    def __init__(self, cin: int, widths: tuple[int, ...]):
        super().__init__()
        self.layers = nn.ModuleList()
        for w in widths:
            self.layers.append(nn.Sequential(conv(cin, w), nn.LeakyReLU(0.1, inplace=True)))
            cin += w
        self.out = conv(cin, 2)

    def forward(self, x):
        for layer in self.layers:
            x = torch.cat([x, layer(x)], 1)
        return self.out(x)


class MotionEstimator(nn.Module):
    """Velocity of the current frame relative to a neighbour at 1/4 and 1/2 scale.

    Inputs: current and neighbour features at 1/2 (B, c1, H/2, W/2) and 1/4
    (B, c2, H/4, W/4).  Returns velocities (B, 2, H/4, W/4) and (B, 2, H/2, W/2), in
    pixels of their own scale per unit of the time map.
    """

    def __init__(self, c: tuple[int, int, int], width: float):
        super().__init__()
        ncorr = (2 * MAX_DISP + 1) ** 2
        # dense widths are not published; 96/64/32 puts JCD() near the reference 7.5 M count
        widths = tuple(max(8, int(round(v * width))) for v in (96, 64, 32))
        self.head4 = DenseFlowHead(ncorr + c[2], widths)
        self.head2 = DenseFlowHead(ncorr + c[1] + 2, widths)

    @staticmethod
    def _cost(a, b):
        return F.leaky_relu(correlation(a, b, MAX_DISP), 0.1)

    def forward(self, cur2, nb2, cur4, nb4):
        v4 = self.head4(torch.cat([self._cost(cur4, nb4), cur4], 1))
        up = 2.0 * F.interpolate(v4, scale_factor=2, mode="bilinear", align_corners=False)
        v2 = up + self.head2(torch.cat([self._cost(cur2, nb2), cur2, up], 1))
        return v4, v2


class ResidualDenseBlock(nn.Module):
    """3 dense 3x3 layers (growth g), 1x1 back to n, local residual: (B, n, h, w) -> same."""

    def __init__(self, n: int, growth: int, layers: int = 3):
        super().__init__()
        self.layers = nn.ModuleList(
            nn.Sequential(conv(n + i * growth, growth), nn.ReLU(inplace=True)) for i in range(layers))
        self.fuse = conv(n + layers * growth, n, 1)

    def forward(self, x):
        feats = x
        for layer in self.layers:
            feats = torch.cat([feats, layer(feats)], 1)
        return x + self.fuse(feats)


class DeblurStream(nn.Module):
    """The middle stream: residual dense network on the current frame's 1/4 features."""

    def __init__(self, n: int, growth: int, blocks: int = 5):
        super().__init__()
        self.blocks = nn.ModuleList(ResidualDenseBlock(n, growth) for _ in range(blocks))
        self.fuse = nn.Sequential(conv(blocks * n, n, 1), nn.ReLU(inplace=True),
                                  conv(n, n), nn.ReLU(inplace=True))

    def forward(self, x):
        outs = []
        for block in self.blocks:
            x = block(x)
            outs.append(x)
        return self.fuse(torch.cat(outs, 1))


class ModulatedDeformConv(nn.Module):
    """DCNv2 3x3 (`jcd.ops.deform_conv3x3`, torchvision.ops.deform_conv2d's maths) with
    offsets and mask from a 3x3 conv on its own input; offsets start at zero, i.e. as a
    plain convolution."""

    def __init__(self, n: int, groups: int = DCN_GROUPS):
        super().__init__()
        self.groups = groups
        self.weight = nn.Parameter(torch.empty(n, n, 3, 3))
        self.bias = nn.Parameter(torch.zeros(n))
        nn.init.kaiming_uniform_(self.weight, a=1)
        self.offset_mask = conv(n, 3 * groups * 9)
        nn.init.zeros_(self.offset_mask.weight)
        nn.init.zeros_(self.offset_mask.bias)

    def forward(self, x):
        om = self.offset_mask(x)
        k = 2 * self.groups * 9
        return deform_conv3x3(x, om[:, :k], torch.sigmoid(om[:, k:]), self.weight, self.bias, self.groups)


class Fusion(nn.Module):
    """Deformable attention fusion: (B, s*n, h, w) -> (B, n, h, w).

    Squeeze-excitation over the s streams' channels, 1x1 to n + ReLU, then a modulated
    deformable 3x3 conv (or a plain conv with ``use_dcn=False``) + ReLU.
    """

    def __init__(self, n: int, streams: int, use_dcn: bool):
        super().__init__()
        m = streams * n
        self.se = nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Conv2d(m, 2 * m, 1), nn.ReLU(inplace=True),
                                nn.Conv2d(2 * m, m, 1), nn.Sigmoid())
        self.squeeze = nn.Sequential(conv(m, n, 1), nn.ReLU(inplace=True))
        self.align = ModulatedDeformConv(n) if use_dcn else conv(n, n)

    def forward(self, x):
        x = self.squeeze(x * self.se(x))
        return F.relu(self.align(x))


@dataclass(frozen=True)
class JCDConfig:
    """Architecture switches.  ``JCDConfig()`` is the published configuration."""

    width: float = 1.0
    no_middle_stream: bool = False
    no_dcn: bool = False
    single_warp: bool = False
    #: residual heads start at zero (a fresh model is the identity); false: PyTorch's default init
    identity_init: bool = True

    def channels(self) -> tuple[int, int, int]:
        # multiples of DCN_GROUPS so that every fusion width splits into 8 groups
        return tuple(max(DCN_GROUPS, int(round(c * self.width / DCN_GROUPS)) * DCN_GROUPS)
                     for c in (32, 64, 128))


class JCD(nn.Module):
    """Joint RS correction and deblurring.

    forward(frames, time_map):
      frames: (B, 3, 3, H, W) RS frames (previous, current, next), RGB in [0, 1]; with
      ``single_warp`` also (B, 2, 3, H, W) (previous, current): the next frame is unused;
      time_map: (B, 1, H, W) each row's readout time normalised over the full frame,
      ``row / (H_full - 1) - 0.5`` for a top-to-bottom scan, built before cropping.
    Returns a dict:
      "images": [(B, 3, H, W), (B, 3, H/2, W/2), (B, 3, H/4, W/4)], the GS sharp estimate
      of the current frame, finest first;
      "displacements": list of (B, 2, h, w) fields (pixels of their scale) used for warping.
    """

    def __init__(self, config: JCDConfig | None = None, **switches):
        super().__init__()
        self.config = config or JCDConfig(**switches)
        cfg = self.config
        c = cfg.channels()
        self.streams = 2 if cfg.single_warp else 3
        self.encoder = Encoder(c)
        self.motion_prev = MotionEstimator(c, cfg.width)
        self.motion_next = None if cfg.single_warp else MotionEstimator(c, cfg.width)
        self.deblur = None if cfg.no_middle_stream else DeblurStream(c[2], max(8, int(round(64 * cfg.width))))
        use_dcn = not cfg.no_dcn
        self.fuse4 = Fusion(c[2], self.streams, use_dcn)
        self.fuse2 = Fusion(c[1], self.streams, use_dcn)
        self.fuse1 = Fusion(c[0], self.streams, use_dcn)
        self.dec4 = res_stack(c[2])
        self.out4 = conv(c[2], 3)
        self.up42 = nn.ConvTranspose2d(c[2], c[1], 4, 2, 1)
        self.mix2 = nn.Sequential(conv(c[1] + 3, c[1]), nn.ReLU(inplace=True))
        self.dec2 = res_stack(c[1])
        self.out2 = conv(c[1], 3)
        self.up21 = nn.ConvTranspose2d(c[1], c[0], 4, 2, 1)
        self.mix1 = nn.Sequential(conv(c[0] + 3, c[0]), nn.ReLU(inplace=True))
        self.dec1 = res_stack(c[0])
        self.out1 = conv(c[0], 3)
        if cfg.identity_init:  # start at the identity
            for head in (self.out4, self.out2, self.out1):
                nn.init.zeros_(head.weight)
                nn.init.zeros_(head.bias)

    @property
    def frames_needed(self) -> int:
        """Input frames per window: 2 (previous, current) with ``single_warp``, else 3."""
        return 2 if self.config.single_warp else 3

    def forward(self, frames: torch.Tensor, time_map: torch.Tensor) -> dict:
        b, n, _, h, w = frames.shape
        if n not in (self.frames_needed, 3) or h % 4 or w % 4:
            raise ValueError(f"JCD wants (B, {'2 or 3' if self.frames_needed == 2 else 3}, 3, H, W) with H, W "
                             f"multiples of 4, got {tuple(frames.shape)}")
        # encode only the frames used: a single-warp model never sees the next frame
        n = self.frames_needed
        frames = frames[:, :n]
        f1, f2, f4 = self.encoder(frames.reshape(b * n, 3, h, w))
        f1, f2, f4 = (f.reshape(b, n, *f.shape[1:]) for f in (f1, f2, f4))
        tm2 = F.avg_pool2d(time_map, 2)
        tm4 = F.avg_pool2d(time_map, 4)

        warps1, warps2, warps4, disps = [], [], [], []
        estimators = [(self.motion_prev, 0)] + ([] if self.motion_next is None else [(self.motion_next, 2)])
        for est, nb in estimators:
            v4, v2 = est(f2[:, 1], f2[:, nb], f4[:, 1], f4[:, nb])
            d4, d2 = v4 * tm4, v2 * tm2
            d1 = 2.0 * F.interpolate(v2, scale_factor=2, mode="bilinear", align_corners=False) * time_map
            warps4.append(forward_warp(f4[:, 1], d4))
            warps2.append(forward_warp(f2[:, 1], d2))
            warps1.append(forward_warp(f1[:, 1], d1))
            disps += [d1, d2, d4]

        cur = frames[:, 1]
        cur2, cur4 = F.avg_pool2d(cur, 2), F.avg_pool2d(cur, 4)
        middle4 = f4[:, 1] if self.deblur is None else self.deblur(f4[:, 1])

        x4 = self.dec4(self.fuse4(_streams(warps4, middle4)))
        img4 = cur4 + self.out4(x4)
        x2 = self.fuse2(_streams(warps2, self.up42(x4)))
        x2 = self.dec2(self.mix2(torch.cat([x2, _up(img4)], 1)))
        img2 = cur2 + self.out2(x2)
        x1 = self.fuse1(_streams(warps1, self.up21(x2)))
        x1 = self.dec1(self.mix1(torch.cat([x1, _up(img2)], 1)))
        img1 = cur + self.out1(x1)
        return {"images": [img1, img2, img4], "displacements": disps}


def _streams(warps: list[torch.Tensor], middle: torch.Tensor) -> torch.Tensor:
    """[warp_prev, middle, warp_next] (or [warp_prev, middle]) along channels."""
    return torch.cat([warps[0], middle, *warps[1:]], 1)


def _up(x: torch.Tensor) -> torch.Tensor:
    return F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=False)


def parameter_count(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
