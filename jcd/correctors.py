"""rssim's correctors: the published JCD (`jcd.model`) around a base image or a prior field.

Each corrector but one is a subclass of `jcd.model.JCD` with the same parameters (so the
same state dict, the same init order and the official checkpoints' shapes) that overrides
the model's corrector hooks; ``line_profile`` (`jcd.line_profile`) is the classical
unroll's field and a small net over lines, without JCD's layers.  Which one a run trains
is the ``[corrector]`` table of a `jcd train` config (`CorrectorConfig`):

    [corrector]  base ("published": no corrector, JCD as published; or a name of `BASES`),
                 max_displacement, time_in_frame_periods, displacement_weight,
                 detrend_lines, image_order_lines

`OPTIONS` (each option's text) and `BASES` (each base's class) are the one list the docs
(docs/jcd.md) and the CLI help are checked against.  Every base but "published" starts
its output heads at zero, so a fresh corrector *is* its base image.

Shapes: as `jcd.model.JCD`: frames (B, n, 3, H, W), time_map (B, 1, H, W), readout_ratio
(B,) or None (1.0).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

from .line_profile import LineProfileUnroll
from .model import JCD, MAX_DISP, FlowDecoder, JCDConfig
from .ops import backward_warp

PUBLISHED = "published"
#: the widest cost volume jcd builds ((2 * 16 + 1)^2 channels)
MAX_DISP_LIMIT = 16


@dataclass(frozen=True)
class CorrectorConfig:
    """The ``[corrector]`` table; ``CorrectorConfig()`` is no corrector (JCD as published).
    Each field is described in `OPTIONS`."""

    base: str = PUBLISHED
    max_displacement: int = MAX_DISP
    time_in_frame_periods: bool = False
    displacement_weight: float = 0.0
    detrend_lines: bool = False
    image_order_lines: bool = False

    def problem(self) -> str | None:
        """What makes this corrector unbuildable (checked before any layer is built), or None."""
        if self.base != PUBLISHED and self.base not in BASES:
            return f"base {self.base!r}: choose one of {', '.join(base_names())}"
        if not 1 <= self.max_displacement <= MAX_DISP_LIMIT:
            return f"max_displacement must be in [1, {MAX_DISP_LIMIT}], got {self.max_displacement}"
        if self.base == PUBLISHED and self != CorrectorConfig():
            return 'the corrector options need a base other than "published"'
        for name in ("detrend_lines", "image_order_lines"):
            if getattr(self, name) and self.base != "line_profile":
                return f'{name} is read by base = "line_profile" only'
        if self.displacement_weight < 0:
            return "displacement_weight must be >= 0"
        if self.displacement_weight > 0 and not _geometric(BASES.get(self.base, JCD)):
            return (
                "displacement_weight supervises a warped base's field: set base to one of "
                + ", ".join(n for n, c in BASES.items() if _geometric(c))
            )
        return None


#: every [corrector] option, with what it does (docs/jcd.md's table is checked against it)
OPTIONS = {
    "base": 'the image the output heads add to: "published" (none: JCD as published) or a '
    "name of BASES",
    "max_displacement": "the 1/4-scale cost volume's range in cells (published 4: +-16 px); "
    "the 1/2-scale one keeps 4",
    "time_in_frame_periods": "the displacement is velocity x the time map in frame periods "
    "(the published map x the sample's readout ratio), one unit whatever the camera",
    "displacement_weight": "adds the Charbonnier distance between every displacement field "
    "and rssim's rs_to_gs where the data has it (warped bases only)",
    "detrend_lines": "line_profile reads each line's median flow minus its least-squares line "
    "over the frame's lines: a flow that changes linearly down the frame (a forward "
    "motion's expansion, or a constant acceleration) is not read as shake",
    "image_order_lines": "line_profile reads the lines top to bottom in the image whatever "
    "the scan direction, so a mirrored window's profile runs backwards in time (a "
    "time-reversal augmentation); off, each sample is read in its own scan order",
}


class Corrector(JCD):
    """The published JCD with its output heads at zero: each image is a base image plus a
    residual, so a fresh model returns its base.  Subclasses say what the base is."""

    #: whether the base reads each sample's readout ratio
    reads_readout_ratio = False

    def __init__(self, config: JCDConfig, options: CorrectorConfig):
        if options.problem():
            raise ValueError(f"CorrectorConfig: {options.problem()}")
        self.options = options  # read by flow_decoder() during JCD's construction
        super().__init__(config)
        for head in (self.out4, self.out2, self.out1):
            nn.init.zeros_(head.weight)
            nn.init.zeros_(head.bias)  # type: ignore[arg-type]  # conv() always has one

    def flow_decoder(self) -> FlowDecoder:
        return FlowDecoder(self.config.width, self.options.max_displacement)

    def displacement_time(self, time_map, readout_ratio):
        if self.options.time_in_frame_periods and readout_ratio is not None:
            return time_map * readout_ratio.to(time_map).view(-1, 1, 1, 1)
        return time_map

    def base_images(self, frames, time_map, disps, readout_ratio) -> tuple:
        return _pyramid(self.base_image(frames, time_map, readout_ratio))

    def base_image(self, frames, time_map, readout_ratio) -> torch.Tensor:
        """The full-scale base: (B, 3, H, W)."""
        raise NotImplementedError


class IdentityResidual(Corrector):
    """Each image is the current RS frame (average-pooled to its scale) plus a residual: a
    fresh model is the identity (a fresh published model starts several dB below it)."""

    def base_image(self, frames, time_map, readout_ratio):
        return frames[:, 1]


class UnrollResidual(Corrector):
    """Each image is the classical unroll (`jcd.unroll`, with each sample's readout ratio)
    of the current frame plus a residual: a fresh model is the classical unroll."""

    reads_readout_ratio = True

    def base_image(self, frames, time_map, readout_ratio):
        from .unroll import unroll_batch

        return unroll_batch(frames[:, 0], frames[:, 1], time_map, readout_ratio)


class WarpFlowDecoder(FlowDecoder):
    """`FlowDecoder` whose fields are geometric at every scale (the full-scale one is the
    1/2 field upsampled bilinearly and doubled) and that can refine a prior.

    forward(a2, b2, a4, b4, prior=None): ``prior`` a full-scale velocity (B, 2, H, W), the
    flow from b to a, refined as PWC-Net refines a coarser level's: a's features are
    warped by it before the cost volumes (which then hold the residual motion) and it is
    added to each output (pooled and scaled to its level), so zero heads return the prior.
    """

    def forward(self, a2, b2, a4, b4, prior: torch.Tensor | None = None):
        p1: torch.Tensor | float = 0.0
        p2: torch.Tensor | float = 0.0
        p4: torch.Tensor | float = 0.0
        if prior is not None:
            p1, p2, p4 = prior, F.avg_pool2d(prior, 2) / 2, F.avg_pool2d(prior, 4) / 4
            # a(x + p) lines up with b(x): backward_warp samples at x - d
            a2, a4 = backward_warp(a2, -p2), backward_warp(a4, -p4)
        v2, v4 = self.half_and_quarter(a2, b2, a4, b4)
        v1 = 2.0 * F.interpolate(v2, scale_factor=2, mode="bilinear")
        return v1 + p1, v2 + p2, v4 + p4

    def zero_(self) -> None:
        """Zero the velocity heads: a zero field (or the prior) until training moves them."""
        for head in (self.flow4, self.flow2, self.upflow4):
            nn.init.zeros_(head.weight)
            nn.init.zeros_(head.bias)  # type: ignore[arg-type]  # all three have one


class OwnWarpResidual(Corrector):
    """Each image is the current RS frame (pooled to its scale) backward-warped by the
    model's own displacement field (the neighbours' mean), plus a residual.  Velocity and
    residual heads start at zero, so a fresh model is the identity; the field can be
    supervised by rssim's ``rs_to_gs`` (``displacement_weight``)."""

    #: its fields are the RS -> GS displacement at every scale (rs_to_gs can supervise them)
    geometric_field = True

    def flow_decoder(self) -> FlowDecoder:
        decoder = WarpFlowDecoder(self.config.width, self.options.max_displacement)
        decoder.zero_()
        return decoder

    def velocities(self, frames, f2, f4, a, nb):
        return self.flow(f2[:, a], f2[:, nb], f4[:, a], f4[:, nb], self.prior(frames, a, nb))

    def prior(self, frames, a: int, nb: int) -> torch.Tensor | None:
        """The velocity the decoder refines (None: from zero)."""
        return None

    def base_images(self, frames, time_map, disps, readout_ratio):
        per_scale = len(disps) // 3
        fields = [sum(disps[k::3]) / per_scale for k in range(3)]  # neighbours' mean
        return tuple(backward_warp(img, d) for img, d in zip(_pyramid(frames[:, 1]), fields))


class UnrollVelocityResidual(OwnWarpResidual):
    """`OwnWarpResidual` whose velocity starts at OpenCV's DIS flow between the frames (the
    classical unroll's, `jcd.unroll.flow_batch`, px per frame period, so the time map is
    in frame periods); the flow decoder learns its correction on features aligned by it.
    A fresh model is the classical unroll done by the model's own differentiable warp."""

    reads_readout_ratio = True

    def displacement_time(self, time_map, readout_ratio):
        if readout_ratio is None:
            return time_map
        return time_map * readout_ratio.to(time_map).view(-1, 1, 1, 1)

    def prior(self, frames, a, nb):
        from .unroll import flow_batch

        return flow_batch(frames[:, nb], frames[:, a])


#: every base but "published", by the name a config gives (docs/jcd.md is checked against
#: it); each is built as ``cls(JCDConfig, CorrectorConfig)``
BASES: dict[str, type[nn.Module]] = {
    "identity": IdentityResidual,
    "unroll": UnrollResidual,
    "own_warp": OwnWarpResidual,
    "unroll_velocity": UnrollVelocityResidual,
    "line_profile": LineProfileUnroll,
}


def _geometric(cls: type) -> bool:
    return bool(getattr(cls, "geometric_field", False))


def base_names() -> list[str]:
    return [PUBLISHED, *BASES]


def readout_ratio_readers() -> str:
    """The models that read a readout ratio, for the CLI's help."""
    return ", ".join(
        [f"base = {n}" for n, c in BASES.items() if getattr(c, "reads_readout_ratio", False)]
        + ["time_in_frame_periods"]
    )


def build_model(config: JCDConfig, corrector: CorrectorConfig = CorrectorConfig()) -> nn.Module:
    """The published JCD, or the corrector ``corrector.base`` names (around it, but for
    line_profile, which is the unroll's field and a small net over lines)."""
    if corrector.base == PUBLISHED:
        if corrector.problem():
            raise ValueError(f"CorrectorConfig: {corrector.problem()}")
        return JCD(config)
    return BASES[corrector.base](config, corrector)


def corrector_of(model: nn.Module) -> CorrectorConfig:
    options = getattr(model, "options", None)
    return options if isinstance(options, CorrectorConfig) else CorrectorConfig()


def _pyramid(img: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(B, 3, H, W) at full, 1/2 and 1/4 scale (average-pooled)."""
    return img, F.avg_pool2d(img, 2), F.avg_pool2d(img, 4)


# -- configs and checkpoints of rssim <= 0.5, whose [model] table held the correctors --

#: rssim <= 0.5's keys and where they are now
MOVED_KEYS = {
    "model.identity_init": 'corrector.base = "identity"',
    "model.classical_base": 'corrector.base = "unroll"',
    "model.geometry": 'corrector.base = "own_warp"',
    "model.classical_velocity": 'corrector.base = "unroll_velocity"',
    "model.frame_time": "corrector.time_in_frame_periods",
    "model.max_displacement": "corrector.max_displacement",
    "loss.displacement_weight": "corrector.displacement_weight",
}


def moved_key(tables: dict) -> str | None:
    """The first key of rssim <= 0.5 in a config's tables, as a one-line hint, or None."""
    for dotted, now in MOVED_KEYS.items():
        table, key = dotted.split(".")
        if isinstance(tables.get(table), dict) and key in tables[table]:
            return f"[{table}] {key} is now {now} (docs/jcd.md)"
    return None


def split_old_model_config(old: dict) -> tuple[dict, dict]:
    """A checkpoint's ``model_config`` of rssim <= 0.5 -> (model, corrector) dicts.

    Where several old switches were on, the base that won then wins now: the classical
    velocity over geometry over the classical base over the identity start."""
    model = {k: v for k, v in old.items() if f"model.{k}" not in MOVED_KEYS}
    corrector: dict = {}
    if old.get("geometry"):
        corrector["base"] = "unroll_velocity" if old.get("classical_velocity") else "own_warp"
    elif old.get("classical_base"):
        corrector["base"] = "unroll"
    elif old.get("identity_init"):
        corrector["base"] = "identity"
    if old.get("frame_time"):
        corrector["time_in_frame_periods"] = True
    if "max_displacement" in old and old["max_displacement"] != MAX_DISP:
        corrector["max_displacement"] = old["max_displacement"]
    return model, corrector
