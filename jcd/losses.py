"""The published training loss, at every output scale:

    10 x Charbonnier(eps=1e-3) + 1 x perceptual (L1 on VGG19 features up to conv3_3)
    + 0.1 x total variation of the displacement fields,

coarse targets by 2x2 average pooling.  VGG19 weights come from torchvision's local
cache only; without them `VGGPerceptual` raises `WeightsUnavailable` and the config must
set the perceptual weight to 0 explicitly -- never a randomly initialised VGG.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
VGG19_CONV3_3 = 16  # torchvision vgg19().features[:16] ends with conv3_3's ReLU


class WeightsUnavailable(RuntimeError):
    pass


def charbonnier(x: torch.Tensor, y: torch.Tensor, eps: float = 1e-3) -> torch.Tensor:
    return torch.sqrt((x - y) ** 2 + eps * eps).mean()


def total_variation(d: torch.Tensor) -> torch.Tensor:
    """Mean absolute difference between neighbouring pixels of (B, C, H, W)."""
    return (d[..., 1:, :] - d[..., :-1, :]).abs().mean() + (d[..., :, 1:] - d[..., :, :-1]).abs().mean()


class VGGPerceptual(nn.Module):
    """L1 between VGG19 conv3_3 features of two (B, 3, H, W) images in [0, 1]."""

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
                f"in the config to train without the perceptual term") from None
        model = vgg19()
        model.load_state_dict(state)
        self.features = model.features[:VGG19_CONV3_3].eval()
        for p in self.features.parameters():
            p.requires_grad_(False)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1))

    def forward(self, x, y):
        return F.l1_loss(self.features((x - self.mean) / self.std), self.features((y - self.mean) / self.std))


@dataclass(frozen=True)
class LossConfig:
    charbonnier_weight: float = 10.0
    perceptual_weight: float = 1.0
    tv_weight: float = 0.1


class JCDLoss(nn.Module):
    """outputs: the model's dict; target: (B, 3, H, W).  Returns (total, parts dict)."""

    def __init__(self, cfg: LossConfig = LossConfig()):
        super().__init__()
        self.cfg = cfg
        self.perceptual = VGGPerceptual() if cfg.perceptual_weight > 0 else None

    def forward(self, outputs: dict, target: torch.Tensor):
        parts = {"charbonnier": 0.0, "perceptual": 0.0, "tv": 0.0}
        t = target
        for i, img in enumerate(outputs["images"]):
            if i:
                t = F.avg_pool2d(t, 2)
            parts["charbonnier"] = parts["charbonnier"] + charbonnier(img, t)
            if self.perceptual is not None:
                parts["perceptual"] = parts["perceptual"] + self.perceptual(img, t)
        for d in outputs["displacements"]:
            parts["tv"] = parts["tv"] + total_variation(d)
        total = (self.cfg.charbonnier_weight * parts["charbonnier"]
                 + self.cfg.perceptual_weight * parts["perceptual"] + self.cfg.tv_weight * parts["tv"])
        return total, {k: float(v.detach() if torch.is_tensor(v) else v) for k, v in parts.items()}
