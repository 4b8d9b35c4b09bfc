"""The published loss terms, against their closed forms (official train/loss.py)."""

import math

import pytest
import torch

from jcd.losses import CHARBONNIER_EPS, VGG19_CONV3_3, JCDLoss, LossConfig, charbonnier, variation


def test_charbonnier_averages_the_squared_error_over_colour_first():
    x = torch.zeros(2, 3, 4, 5)
    assert float(charbonnier(x, x)) == pytest.approx(CHARBONNIER_EPS)
    y = x.clone()
    y[:, 0] = 0.3  # one channel off: sqrt(0.09 / 3 + eps^2) at every pixel
    assert float(charbonnier(x, y)) == pytest.approx(
        math.sqrt(0.09 / 3 + CHARBONNIER_EPS**2), rel=1e-6
    )


def test_variation_of_a_plane_is_its_squared_slope_inside():
    h, w, a, b = 6, 8, 0.5, -2.0
    ys, xs = torch.meshgrid(
        torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij"
    )
    d = torch.stack([a * xs + b * ys, torch.zeros_like(xs)])[None]  # (1, 2, H, W)
    # forward differences are 0 on the replicated last column/row; the mean runs over both channels
    expected = (a * a * (w - 1) / w + b * b * (h - 1) / h) / 2
    assert float(variation(d)) == pytest.approx(expected)
    assert float(variation(torch.ones(1, 2, 5, 5))) == 0.0


def test_perceptual_cut_is_conv3_3_before_its_relu():
    from torchvision.models import vgg19

    layers = vgg19().features[:VGG19_CONV3_3]
    convs = [m for m in layers if isinstance(m, torch.nn.Conv2d)]
    assert len(convs) == 7 and layers[-1] is convs[-1] and convs[-1].out_channels == 256


def test_loss_sums_the_terms_with_the_published_weights():
    assert LossConfig() == LossConfig(
        charbonnier_weight=10.0, perceptual_weight=1.0, variation_weight=0.1
    )
    loss = JCDLoss(LossConfig(perceptual_weight=0.0))
    target = torch.rand(1, 3, 8, 8)
    images = [
        target,
        torch.nn.functional.avg_pool2d(target, 2),
        torch.nn.functional.avg_pool2d(target, 4),
    ]
    d = torch.zeros(1, 2, 8, 8)
    d[..., 3:] = 1.0  # a step in both channels: 8 rows x 2 channels of dx = -1, over 1 x 2 x 8 x 8
    total, parts = loss({"images": images, "displacements": [d]}, target)
    assert parts["charbonnier"] == pytest.approx(3 * CHARBONNIER_EPS)
    assert parts["variation"] == pytest.approx(16 / 128)
    assert float(total) == pytest.approx(10 * 3 * CHARBONNIER_EPS + 0.1 * 16 / 128)
