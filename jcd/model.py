"""JCD (Zhong et al., CVPR 2021): joint rolling-shutter correction and deblurring.

``JCD()`` is the model of the authors' code (``model/JCD.py`` of the official RSCD
repository; docs/jcd.md sums it up): a shared encoder for the three RS frames; one flow
decoder, shared by both neighbours, whose flow (a velocity) times the row-time map gives
the displacement field; forward warping of the *current* frame's features by Gaussian
splatting; a residual-dense deblurring stream on the current frame; deformable-attention
fusion and a coarse-to-fine decoder with images at 1/4, 1/2 and full scale.  Parameter
shapes equal the official ones (`jcd.official` converts its checkpoints).

`JCDConfig` holds the paper's three ablations and ``width`` (every channel count scaled,
for tiny models; 1 is published).  rssim's correctors (a residual on a base image, a
field that starts at the classical unroll, ...) are subclasses in `jcd.correctors`; they
override the four methods under "corrector hooks" (`JCD.flow_decoder`,
`displacement_time`, `velocities`, `base_images`) and nothing else, so this module reads
line by line against the authors' ``model/JCD.py``.

Shapes: B batch, H x W the input size (multiples of 4), c = (32, 64, 128) * width.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import torch
import torch.nn as nn
import torch.nn.functional as F

from .ops import correlation, deform_conv3x3, forward_warp

M = TypeVar("M", bound=nn.Module)

MAX_DISP = 4
DCN_GROUPS = 8
#: the widest model jcd builds (4x the published channels, ~120 M parameters)
MAX_WIDTH = 4.0
#: the flow decoder's densely connected widths at 1/4 and at 1/2 scale (official FlowDecoder)
FLOW_WIDTHS_4 = (128, 128, 96, 64, 32)
FLOW_WIDTHS_2 = (64, 64, 48, 32, 16)


def conv(cin: int, cout: int, k: int = 3, stride: int = 1) -> nn.Conv2d:
    return nn.Conv2d(cin, cout, k, stride, k // 2)


def _xavier(module: M, normal: bool = False) -> M:
    """The official code's init of its conv blocks: Xavier weights, zero biases."""
    for m in module.modules():
        if isinstance(m, nn.Conv2d):
            (nn.init.xavier_normal_ if normal else nn.init.xavier_uniform_)(m.weight)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
    return module


class ResBlock(nn.Module):
    """conv-ReLU-conv + identity: (B, n, h, w) -> (B, n, h, w)."""

    def __init__(self, n: int):
        super().__init__()
        self.body = nn.Sequential(conv(n, n), nn.ReLU(inplace=True), conv(n, n))

    def forward(self, x):
        return x + self.body(x)


def res_stack(n: int, count: int = 3) -> nn.Sequential:
    return _xavier(nn.Sequential(*[ResBlock(n) for _ in range(count)]), normal=True)


class Encoder(nn.Module):
    """(B, 3, H, W) -> features at 1, 1/2, 1/4: (B, c0, H, W), (B, c1, H/2, W/2), (B, c2, H/4, W/4)."""

    def __init__(self, c: tuple[int, int, int]):
        super().__init__()
        self.s1 = nn.Sequential(_xavier(conv(3, c[0], 7)), nn.ReLU(inplace=True), res_stack(c[0]))
        self.s2 = nn.Sequential(
            _xavier(conv(c[0], c[1], 3, 2)), nn.ReLU(inplace=True), res_stack(c[1])
        )
        self.s4 = nn.Sequential(
            _xavier(conv(c[1], c[2], 3, 2)), nn.ReLU(inplace=True), res_stack(c[2])
        )

    def forward(self, x):
        f1 = self.s1(x)
        f2 = self.s2(f1)
        return f1, f2, self.s4(f2)


class DenseStack(nn.Module):
    """PWC-style densely connected 3x3 conv + ReLU layers, each layer's output put in
    front of its input: (B, cin, h, w) -> (B, cin + sum(widths), h, w)."""

    def __init__(self, cin: int, widths: tuple[int, ...]):
        super().__init__()
        self.layers = nn.ModuleList()
        for w in widths:
            self.layers.append(_xavier(nn.Sequential(conv(cin, w), nn.ReLU(inplace=True))))
            cin += w
        self.channels = cin

    def forward(self, x):
        for layer in self.layers:
            x = torch.cat([layer(x), x], 1)
        return x


class FlowDecoder(nn.Module):
    """Velocity between two frames from cost volumes alone, one module for both neighbours.

    forward(a2, b2, a4, b4): frame a's and b's features at 1/2 (B, c1, H/2, W/2) and 1/4
    (B, c2, H/4, W/4); the cost volumes correlate b with a shifted.  Returns velocities
    (B, 2, H, W), (B, 2, H/2, W/2), (B, 2, H/4, W/4) in pixels of their scale per unit of
    the time map, except the full-scale one: as published it is the 1/2-scale field
    upsampled (nearest) and *not* doubled, so it is half the geometric motion at full
    scale; the network learns its warps with that field.  ``max_disp``: the 1/4-scale cost
    volume's range in cells (published 4: +-16 px); the 1/2 level keeps the published 4
    (it refines the upsampled coarse field locally).
    """

    def __init__(self, width: float, max_disp: int = MAX_DISP):
        super().__init__()
        self.max_disp = max_disp
        self.dense4 = DenseStack((2 * max_disp + 1) ** 2, _scaled(FLOW_WIDTHS_4, width))
        self.flow4 = conv(self.dense4.channels, 2)
        self.upflow4 = nn.ConvTranspose2d(2, 2, 4, 2, 1)
        self.upfeat4 = nn.ConvTranspose2d(self.dense4.channels, 2, 4, 2, 1)
        self.dense2 = DenseStack((2 * MAX_DISP + 1) ** 2 + 2 + 2, _scaled(FLOW_WIDTHS_2, width))
        self.flow2 = conv(self.dense2.channels, 2)

    def forward(self, a2, b2, a4, b4):
        v2, v4 = self.half_and_quarter(a2, b2, a4, b4)
        return F.interpolate(v2, scale_factor=2, mode="nearest"), v2, v4

    def half_and_quarter(self, a2, b2, a4, b4) -> tuple[torch.Tensor, torch.Tensor]:
        """The 1/4 level's velocity, then the 1/2 level's refinement of it upsampled."""
        x = self.dense4(_cost(b4, a4, self.max_disp))
        v4 = self.flow4(x)
        up = self.upflow4(v4)
        x = self.dense2(torch.cat([_cost(b2, a2, MAX_DISP), self.upfeat4(x), up], 1))
        return self.flow2(x) + 2.0 * up, v4


def _cost(a: torch.Tensor, b: torch.Tensor, max_disp: int) -> torch.Tensor:
    return F.leaky_relu(correlation(a, b, max_disp), 0.1)


def _scaled(widths: tuple[int, ...], width: float) -> tuple[int, ...]:
    return tuple(max(8, int(round(v * width))) for v in widths)


class ResidualDenseBlock(nn.Module):
    """3 dense 3x3 layers (growth g), 1x1 back to n, local residual: (B, n, h, w) -> same."""

    def __init__(self, n: int, growth: int, layers: int = 3):
        super().__init__()
        self.layers = nn.ModuleList(
            nn.Sequential(conv(n + i * growth, growth), nn.ReLU(inplace=True))
            for i in range(layers)
        )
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
        self.fuse = nn.Sequential(
            conv(blocks * n, n, 1), nn.ReLU(inplace=True), conv(n, n), nn.ReLU(inplace=True)
        )

    def forward(self, x):
        outs = []
        for block in self.blocks:
            x = block(x)
            outs.append(x)
        return self.fuse(torch.cat(outs, 1))


class ModulatedDeformConv(nn.Module):
    """DCNv2 3x3 (`jcd.ops.deform_conv3x3`, torchvision.ops.deform_conv2d's maths) whose
    offsets (the first 2/3 of a 3x3 conv's channels) and mask (sigmoid of the last third)
    come from its own input, as the official ModulatedDeformLayer."""

    def __init__(self, n: int, groups: int = DCN_GROUPS):
        super().__init__()
        self.groups = groups
        self.offset_mask = conv(n, 3 * groups * 9)
        self.weight = nn.Parameter(torch.empty(n, n, 3, 3))
        self.bias = nn.Parameter(torch.zeros(n))
        nn.init.kaiming_uniform_(
            self.weight, nonlinearity="relu"
        )  # detectron2's ModulatedDeformConv

    def forward(self, x):
        om = self.offset_mask(x)
        k = 2 * self.groups * 9
        return deform_conv3x3(
            x, om[:, :k], torch.sigmoid(om[:, k:]), self.weight, self.bias, self.groups
        )


class Fusion(nn.Module):
    """Deformable attention fusion: (B, s*n, h, w) -> (B, n, h, w).

    Squeeze-excitation over the s streams' channels (pool, FC s*n -> 2*s*n, ReLU, FC back,
    sigmoid), a 1x1 "condense" to n + ReLU, then a modulated deformable 3x3 conv (a plain
    conv with ``use_dcn=False``) + ReLU.
    """

    def __init__(self, n: int, streams: int, use_dcn: bool):
        super().__init__()
        m = streams * n
        self.se = nn.Sequential(
            nn.Linear(m, 2 * m), nn.ReLU(inplace=True), nn.Linear(2 * m, m), nn.Sigmoid()
        )
        self.condense = conv(m, n, 1)
        self.align = ModulatedDeformConv(n) if use_dcn else conv(n, n)

    def forward(self, x):
        w = self.se(x.mean((2, 3)))[..., None, None]
        return F.relu(self.align(F.relu(self.condense(x * w))))


@dataclass(frozen=True)
class JCDConfig:
    """Architecture switches.  ``JCDConfig()`` is the published model.

    no_middle_stream, no_dcn, single_warp: the paper's ablations (w/o ms, w/o dcn, w/o bs).
    width: every channel count scaled (1: published).
    """

    width: float = 1.0
    no_middle_stream: bool = False
    no_dcn: bool = False
    single_warp: bool = False

    def problem(self) -> str | None:
        """What makes this config unbuildable (checked before any layer is built), or None."""
        if not 0 < self.width <= MAX_WIDTH:
            return f"width must be in (0, {MAX_WIDTH:g}], got {self.width}"
        return None

    def channels(self) -> tuple[int, int, int]:
        # multiples of DCN_GROUPS so that every fusion width splits into 8 groups
        c0, c1, c2 = (
            max(DCN_GROUPS, int(round(c * self.width / DCN_GROUPS)) * DCN_GROUPS)
            for c in (32, 64, 128)
        )
        return c0, c1, c2


class JCD(nn.Module):
    """Joint RS correction and deblurring.

    forward(frames, time_map, readout_ratio=None):
      frames: (B, 3, 3, H, W) RS frames (previous, current, next), RGB in [0, 1]; with
      ``single_warp`` also (B, 2, 3, H, W) (previous, current): the next frame is unused;
      time_map: (B, 1, H, W) each row's readout time normalised over the full frame,
      ``row / (H_full - 1) - 0.5`` for a top-to-bottom scan, built before cropping;
      readout_ratio: (B,) readout span / frame period of each sample's camera; the
      published model ignores it (some correctors read it; None: 1.0).
    Returns a dict:
      "images": [(B, 3, H, W), (B, 3, H/2, W/2), (B, 3, H/4, W/4)], the GS sharp estimate
      of the current frame, finest first;
      "displacements": (B, 2, h, w) fields used for warping (velocity x time map), per
      neighbour finest first: [prev 1, prev 1/2, prev 1/4, next 1, next 1/2, next 1/4].
    """

    def __init__(self, config: JCDConfig | None = None, **switches):
        super().__init__()
        self.config = config or JCDConfig(**switches)
        cfg = self.config
        if cfg.problem():
            raise ValueError(f"JCDConfig: {cfg.problem()}")
        c = cfg.channels()
        self.streams = 2 if cfg.single_warp else 3
        self.encoder = Encoder(c)
        self.flow = self.flow_decoder()
        self.deblur = (
            None if cfg.no_middle_stream else DeblurStream(c[2], max(8, int(round(64 * cfg.width))))
        )
        use_dcn = not cfg.no_dcn
        self.fuse4 = Fusion(c[2], self.streams, use_dcn)
        self.fuse2 = Fusion(c[1], self.streams, use_dcn)
        self.fuse1 = Fusion(c[0], self.streams, use_dcn)
        self.dec4 = res_stack(c[2])
        self.out4 = conv(c[2], 3)
        self.up42 = nn.Sequential(
            nn.Upsample(scale_factor=2, mode="bilinear"), _xavier(conv(c[2], c[1]))
        )
        self.dec2 = res_stack(c[1] + 3)
        self.out2 = conv(c[1] + 3, 3)
        self.up21 = nn.Sequential(
            nn.Upsample(scale_factor=2, mode="bilinear"), _xavier(conv(c[1] + 3, c[0]))
        )
        self.dec1 = res_stack(c[0] + 3)
        self.out1 = conv(c[0] + 3, 3)

    @property
    def frames_needed(self) -> int:
        """Input frames per window: 2 (previous, current) with ``single_warp``, else 3."""
        return 2 if self.config.single_warp else 3

    def forward(
        self,
        frames: torch.Tensor,
        time_map: torch.Tensor,
        readout_ratio: torch.Tensor | None = None,
    ) -> dict:
        b, n, _, h, w = frames.shape
        if n not in (self.frames_needed, 3) or h % 4 or w % 4:
            raise ValueError(
                f"JCD wants (B, {'2 or 3' if self.frames_needed == 2 else 3}, 3, H, W) with H, W "
                f"multiples of 4, got {tuple(frames.shape)}"
            )
        # encode only the frames used: a single-warp model never sees the next frame
        n = self.frames_needed
        frames = frames[:, :n]
        f1, f2, f4 = self.encoder(frames.reshape(b * n, 3, h, w))
        f1, f2, f4 = (f.reshape(b, n, *f.shape[1:]) for f in (f1, f2, f4))
        tm1 = self.displacement_time(time_map, readout_ratio)
        # the official code resizes the map bilinearly: the same as pooling a linear ramp
        tm2, tm4 = F.avg_pool2d(tm1, 2), F.avg_pool2d(tm1, 4)

        warps1, warps2, warps4, disps = [], [], [], []
        for a, nb in [(0, 1)] + ([] if self.config.single_warp else [(1, 2)]):
            # (prev, cur), (cur, next)
            v1, v2, v4 = self.velocities(frames, f2, f4, a, nb)
            d1, d2, d4 = v1 * tm1, v2 * tm2, v4 * tm4
            warps1.append(forward_warp(f1[:, 1], d1))
            warps2.append(forward_warp(f2[:, 1], d2))
            warps4.append(forward_warp(f4[:, 1], d4))
            disps += [d1, d2, d4]

        base = self.base_images(frames, time_map, disps, readout_ratio)
        middle4 = f4[:, 1] if self.deblur is None else self.deblur(f4[:, 1])
        x4 = self.dec4(self.fuse4(_streams(warps4, middle4)))
        img4 = base[2] + self.out4(x4)
        x2 = self.fuse2(_streams(warps2, self.up42(x4)))
        x2 = self.dec2(torch.cat([x2, _nearest2(img4)], 1))
        img2 = base[1] + self.out2(x2)
        x1 = self.fuse1(_streams(warps1, self.up21(x2)))
        x1 = self.dec1(torch.cat([x1, _nearest2(img2)], 1))
        img1 = base[0] + self.out1(x1)
        return {"images": [img1, img2, img4], "displacements": disps}

    # -- corrector hooks: published behaviour here, rssim's correctors override them --

    def flow_decoder(self) -> FlowDecoder:
        """The flow decoder, built between the encoder and the deblurring stream (the
        parameters' init order, so the same seed gives the same weights)."""
        return FlowDecoder(self.config.width)

    def displacement_time(self, time_map: torch.Tensor, readout_ratio) -> torch.Tensor:
        """The time a velocity is multiplied by: (B, 1, H, W), the published map."""
        return time_map

    def velocities(self, frames, f2, f4, a: int, nb: int) -> tuple:
        """Velocities (finest first) between frame ``a`` and its neighbour ``nb``."""
        return self.flow(f2[:, a], f2[:, nb], f4[:, a], f4[:, nb])

    def base_images(self, frames, time_map, disps, readout_ratio) -> tuple:
        """The images the output heads add to, finest first: none as published."""
        return 0, 0, 0


def _streams(warps: list[torch.Tensor], middle: torch.Tensor) -> torch.Tensor:
    """[warp_prev, middle, warp_next] (or [warp_prev, middle]) along channels."""
    return torch.cat([warps[0], middle, *warps[1:]], 1)


def _nearest2(x: torch.Tensor) -> torch.Tensor:
    return F.interpolate(x, scale_factor=2, mode="nearest")


def parameter_count(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
