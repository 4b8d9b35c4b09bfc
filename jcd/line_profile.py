"""The line-profile corrector (``[corrector] base = "line_profile"``): the classical
unroll's field plus a learned correction that is the same all along each line.

Why this shape: within a frame, camera rotation (shake) moves every pixel of a line
alike, and constant velocity (`jcd.unroll`) gets exactly that wrong when the rotation
rate changes inside the frame.  On rssim's Fastec-like data most of the unroll's error is
of this kind (issue 38: a per-line fit takes the field error from 1.01 to 0.46 px), so a
few numbers a line are what there is to learn, with far fewer unknowns than a dense field
and no image residual that could learn rssim's look.

What it computes (frames: previous, current[, next]; lines in scan order):

    F = DIS flow current -> previous (px per frame period, `jcd.unroll.dis_flow`, cached)
    d0 = F * r * tm                  the classical unroll's field (r: readout ratio,
                                     tm: the time map), so a fresh model is the unroll
    profile: per line in scan order (with ``image_order_lines``, top to bottom as the
             lines lie: a mirrored window's runs backwards in time), the median of F and
             the median absolute deviation
             around it (and of the flow current -> next with three frames), in 1/100 of
             the frame width, with tm and r * tm: resampled to `LINES` lines, so the same
             weights serve any frame size; with ``detrend_lines`` each median profile
             less its least-squares line over the lines (a forward motion's expansion
             changes the flow linearly down the frame, which is not shake)
    c = net(profile) * W / 100       (B, 2, LINES): a 1-D convolution stack over the lines
                                     (dilations 1..16, 63 lines of context), its head at 0
    d = d0 + c (interpolated to every line, the same along it)
    image = current backward-warped by d (`jcd.ops.backward_warp`, differentiable in d)

The flows carry no gradient (OpenCV); the net learns from the image loss through the
warp and, on rssim data, from ``rs_to_gs`` (``displacement_weight``).  Shapes: frames
(B, n, 3, H, W), time_map (B, 1, H, W), readout_ratio (B,) or None (1.0).  Returns
{"images": [(B, 3, H, W)], "displacements": [(B, 2, H, W)], "line_correction":
(B, 2, H) the correction per line in pixels}.
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

from .model import JCDConfig
from .ops import backward_warp

#: lines the profile is resampled to (240-line frames: about 4 lines each)
LINES = 64
#: the profile's unit: 1/100 of the frame's width (flows of 1-50 px at 320 px read 0.3-15)
PROFILE_UNITS = 100
#: the dilations of the stack over lines: 1 + 2 * (1 + 2 + 4 + 8 + 16) = 63 lines seen
DILATIONS = (1, 2, 4, 8, 16)


class LineProfileUnroll(nn.Module):
    """See the module docstring.  ``config.width`` scales the channels (0.25: 32);
    ``config.single_warp`` chooses two-frame windows (pairs) over three."""

    reads_readout_ratio = True
    #: its field is geometric (the RS -> GS displacement), so rs_to_gs can supervise it
    geometric_field = True

    def __init__(self, config: JCDConfig, options):
        super().__init__()
        if config.no_middle_stream or config.no_dcn:
            raise ValueError(
                "JCDConfig: no_middle_stream and no_dcn are JCD's ablations; the line_profile "
                "corrector has neither"
            )
        self.config, self.options = config, options
        channels = max(8, int(round(128 * config.width)))
        inputs = 4 * (self.frames_needed - 1) + 2
        layers: list[nn.Module] = []
        for i, d in enumerate(DILATIONS):
            layers += [
                nn.Conv1d(inputs if i == 0 else channels, channels, 3, padding=d, dilation=d),
                nn.ReLU(),
            ]
        self.body = nn.Sequential(*layers)
        self.head = nn.Conv1d(channels, 2, 1)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)  # type: ignore[arg-type]

    @property
    def frames_needed(self) -> int:
        return 2 if self.config.single_warp else 3

    def forward(self, frames: torch.Tensor, time_map: torch.Tensor, readout_ratio=None) -> dict:
        from .unroll import flow_batch

        b, n, _, h, w = frames.shape
        if n < self.frames_needed:
            raise ValueError(f"line_profile wants {self.frames_needed} frames, got {n}")
        ratio = torch.ones(b) if readout_ratio is None else torch.as_tensor(readout_ratio)
        ratio = ratio.to(frames).reshape(-1).expand(b).view(b, 1, 1, 1)
        columns = _scans_columns(time_map)
        if columns:  # lines are columns: work on the transposed frame, lines as rows
            frames, time_map = frames.transpose(-1, -2), time_map.transpose(-1, -2)
            h, w = w, h
        # the net reads each sample's lines in scan order (a bottom-to-top scan upwards;
        # a batch of mirrored windows holds both)
        upward = time_map[:, 0, 0, 0] > time_map[:, 0, -1, 0]  # (B,)
        if self.options.image_order_lines:
            upward = torch.zeros_like(upward)
        frames = _where(upward, frames.flip(-2), frames)
        time_map = _where(upward, time_map.flip(-2), time_map)
        current = frames[:, 1]
        flows = [flow_batch(current, frames[:, 0])]  # in the (transposed) frame's axes
        if self.frames_needed == 3:
            flows.append(flow_batch(current, frames[:, 2]))
        d0 = flows[0] * ratio * time_map
        unit = w / PROFILE_UNITS  # px per profile unit
        stats = [feature for f in flows for feature in _line_statistics(f / unit)]
        if self.options.detrend_lines:  # the medians (every other statistic) less their line
            stats = [
                _detrended(s, time_map[:, 0, :, 0]) if k % 2 == 0 else s
                for k, s in enumerate(stats)
            ]
        profile = torch.cat(
            stats + [time_map[..., 0], (ratio * time_map)[..., 0]],
            1,
        )  # (B, C, H)
        coarse = F.interpolate(profile, size=LINES, mode="linear", align_corners=True)
        correction = self.head(self.body(coarse)) * unit  # (B, 2, LINES) px
        per_line = F.interpolate(correction, size=h, mode="linear", align_corners=True)
        field = d0 + per_line[..., None]
        image = backward_warp(current, field)
        image = _where(upward, image.flip(-2), image)
        field = _where(upward, _flip_y(field.flip(-2)), field)
        per_line = _where(upward, _flip_y(per_line.flip(-1)), per_line)
        if columns:
            image, field = image.transpose(-1, -2), _xy_for(field.transpose(-1, -2), True)
        return {
            "images": [image],
            "displacements": [field],
            "line_correction": _xy_for(per_line, columns),
        }


def _scans_columns(time_map: torch.Tensor) -> bool:
    """Whether the lines of this (B, 1, H, W) time map are columns (left/right scans)."""
    along_rows = (time_map[..., :1, :] - time_map[..., :1, :1]).abs().amax()
    return bool(along_rows > 0)


def _xy_for(field: torch.Tensor, columns: bool) -> torch.Tensor:
    """(B, 2, ...) (dx, dy) swapped when the frame is transposed (lines as rows)."""
    return field.flip(1) if columns else field


def _where(per_sample: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """a where the (B,) mask holds, else b (tensors of B samples)."""
    return torch.where(per_sample.view(-1, *[1] * (a.dim() - 1)), a, b)


def _flip_y(field: torch.Tensor) -> torch.Tensor:
    """A (B, 2, ...) field of a frame flipped up-down: its dy changes sign."""
    return torch.cat([field[:, :1], -field[:, 1:]], 1)


def _detrended(profile: torch.Tensor, tm: torch.Tensor) -> torch.Tensor:
    """(B, 2, H) less its least-squares line in tm (B, H): what a linear change down the
    frame does not explain."""
    t = tm - tm.mean(-1, keepdim=True)
    mean = profile.mean(-1, keepdim=True)
    slope = ((profile - mean) * t[:, None]).sum(-1, keepdim=True) / (t * t).sum(-1)[
        :, None, None
    ].clamp(min=1e-12)
    return profile - mean - slope * t[:, None]


def _line_statistics(flow: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, 2, H, W) -> the median along each line (B, 2, H) and the median absolute
    deviation around it (B, 2, H): the line's common motion and how much its pixels
    differ (parallax, movers)."""
    median = flow.median(-1).values
    spread = (flow - median[..., None]).abs().median(-1).values
    return median, spread
