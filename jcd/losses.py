"""The published training loss (official ``train/loss.py``, loss string
``10*L1_Charbonnier_loss_color|1*Perceptual|0.1*Variation``), summed over the output scales:

    10 x Charbonnier over colour: mean over pixels of sqrt(mean_c (x - y)^2 + 1e-6)
    + 1 x perceptual: L1 between VGG19 features[:15] (up to conv3_3, before its ReLU) of
      the images as they are in [0, 1] -- no ImageNet normalisation, as published
    + 0.1 x variation of each displacement field: mean of dx^2 + dy^2, forward
      differences with the last row and column replicated (0 there)

and rssim's term, off by default: ``displacement_weight`` x the Charbonnier distance
between each displacement field and rssim's ``rs_to_gs`` ground truth at its scale
(average-pooled, divided by the scale), over the pixels where the ground truth is known.
Its weight is a corrector option (`jcd.correctors`: only warped bases' fields are
geometric at every scale).

coarse targets by 2x2 average pooling.  VGG19 weights come from torchvision's local
cache only; without them `VGGPerceptual` raises `WeightsUnavailable` and the config must
set the perceptual weight to 0 explicitly -- never a randomly initialised VGG.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

#: torchvision vgg19().features[:15] ends with conv3_3, before its ReLU (the official layer 14)
VGG19_CONV3_3 = 15
CHARBONNIER_EPS = 1e-3


class WeightsUnavailable(RuntimeError):
    pass


def charbonnier(x: torch.Tensor, y: torch.Tensor, eps: float = CHARBONNIER_EPS) -> torch.Tensor:
    """Charbonnier of the colour-mean squared error: (B, 3, H, W) x 2 -> scalar."""
    return torch.sqrt(((x - y) ** 2).mean(1) + eps * eps).mean()


def displacement_error(d: torch.Tensor, truth: torch.Tensor) -> torch.Tensor:
    """Charbonnier distance of a (B, 2, h, w) field to the (B, 2, H, W) full-scale truth
    (NaN: unknown), pooled to h x w (a pooled pixel counts where all of its truth is known);
    0 where no pixel is known."""
    s = truth.shape[-1] // d.shape[-1]
    known = torch.isfinite(truth).all(1, keepdim=True).float()
    t = torch.nan_to_num(truth, nan=0.0, posinf=0.0, neginf=0.0)
    if s > 1:
        t, known = F.avg_pool2d(t, s) / s, F.avg_pool2d(known, s)
    mask = (known > 0.999).float()
    err = torch.sqrt(((d - t) ** 2).sum(1, keepdim=True) + CHARBONNIER_EPS**2)
    return (err * mask).sum() / mask.sum().clamp(min=1.0)


def variation(d: torch.Tensor) -> torch.Tensor:
    """Squared variation of a (B, C, H, W) field: mean of dx^2 + dy^2 over every element,
    forward differences against the replicated last row/column."""
    p = F.pad(d, (0, 1, 0, 1), mode="replicate")
    dx = p[..., :-1, :-1] - p[..., :-1, 1:]
    dy = p[..., :-1, :-1] - p[..., 1:, :-1]
    return (dx * dx + dy * dy).mean()


class VGGPerceptual(nn.Module):
    """L1 between VGG19 conv3_3 (pre-ReLU) features of two (B, 3, H, W) images in [0, 1]."""

    def __init__(self):
        super().__init__()
        from torchvision.models import VGG19_Weights, vgg19

        weights = VGG19_Weights.IMAGENET1K_V1
        try:
            state = torch.hub.load_state_dict_from_url(weights.url, progress=False, check_hash=True)
        except Exception as e:  # no network, no cache
            raise WeightsUnavailable(
                f"VGG19 ImageNet weights are not in the torch hub cache ({torch.hub.get_dir()}) and "
                f"cannot be downloaded here ({type(e).__name__}); set loss.perceptual_weight = 0 "
                f"in the config to train without the perceptual term"
            ) from None
        model = vgg19()
        model.load_state_dict(state)
        self.features = model.features[:VGG19_CONV3_3].eval()
        for p in self.features.parameters():
            p.requires_grad_(False)

    def forward(self, x, y):
        return F.l1_loss(self.features(x), self.features(y).detach())


@dataclass(frozen=True)
class LossConfig:
    charbonnier_weight: float = 10.0
    perceptual_weight: float = 1.0
    variation_weight: float = 0.1


class JCDLoss(nn.Module):
    """outputs: the model's dict; target: (B, 3, H, W); rs_to_gs: (B, 2, H, W) or None.
    ``displacement_weight``: the corrector's (`jcd.correctors.CorrectorConfig`).
    Returns (total, parts dict)."""

    def __init__(self, cfg: LossConfig = LossConfig(), displacement_weight: float = 0.0):
        super().__init__()
        self.cfg, self.displacement_weight = cfg, displacement_weight
        self.perceptual = VGGPerceptual() if cfg.perceptual_weight > 0 else None

    def forward(self, outputs: dict, target: torch.Tensor, rs_to_gs: torch.Tensor | None = None):
        parts: dict[str, torch.Tensor | float] = {
            "charbonnier": 0.0,
            "perceptual": 0.0,
            "variation": 0.0,
            "displacement": 0.0,
        }
        t = target
        for i, img in enumerate(outputs["images"]):
            if i:
                t = F.avg_pool2d(t, 2)
            parts["charbonnier"] = parts["charbonnier"] + charbonnier(img, t)
            if self.perceptual is not None:
                parts["perceptual"] = parts["perceptual"] + self.perceptual(img, t)
        for d in outputs["displacements"]:
            parts["variation"] = parts["variation"] + variation(d)
            if self.displacement_weight > 0 and rs_to_gs is not None:
                parts["displacement"] = parts["displacement"] + displacement_error(d, rs_to_gs)
        total = (
            self.cfg.charbonnier_weight * parts["charbonnier"]
            + self.cfg.perceptual_weight * parts["perceptual"]
            + self.cfg.variation_weight * parts["variation"]
            + self.displacement_weight * parts["displacement"]
        )
        return total, {k: float(v.detach() if torch.is_tensor(v) else v) for k, v in parts.items()}
