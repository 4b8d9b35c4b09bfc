"""Metric conventions: uint8 quantisation, PSNR over RGB, scikit-image SSIM."""

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from jcd.metrics import psnr, ssim, to_uint8  # noqa: E402


def test_to_uint8_clamps_scales_rounds():
    img = (
        torch.tensor([-0.5, 0.0, 0.5 / 255, 0.6 / 255, 0.5, 1.0, 2.0]).view(1, 1, 7).expand(3, 1, 7)
    )
    assert to_uint8(img)[0, :, 0].tolist() == [0, 0, 0, 1, 128, 255, 255]


def test_psnr_identical_and_known_mse():
    a = np.random.default_rng(0).integers(0, 256, (8, 9, 3), dtype=np.uint8)
    assert psnr(a, a) == math.inf
    a = np.clip(a, 0, 253)
    b = (a.astype(np.int16) + 2).astype(np.uint8)  # every value off by 2: MSE exactly 4
    assert psnr(a, b) == pytest.approx(10 * math.log10(255**2 / 4))


def test_ssim_identical_is_one_and_drops_with_noise():
    y, x = np.mgrid[:32, :32]
    a = np.stack([x * 6, y * 6, (x + y) * 3], -1).astype(np.uint8)  # smooth ramps
    assert ssim(a, a) == pytest.approx(1.0)
    noisy = np.clip(a + np.random.default_rng(2).normal(0, 20, a.shape), 0, 255).astype(np.uint8)
    assert ssim(a, noisy) < 0.9
