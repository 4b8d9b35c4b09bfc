"""correlation and forward_warp against references."""

import pytest

torch = pytest.importorskip("torch")
import torch.nn.functional as F  # noqa: E402

from jcd.ops import correlation, forward_warp  # noqa: E402


def test_correlation_equals_brute_force():
    g = torch.Generator().manual_seed(0)
    f1, f2 = torch.randn(2, 5, 7, 6, generator=g), torch.randn(2, 5, 7, 6, generator=g)
    d = 2
    out = correlation(f1, f2, d)
    assert out.shape == (2, 25, 7, 6)
    for b in range(2):
        for y in range(7):
            for x in range(6):
                for dy in range(-d, d + 1):
                    for dx in range(-d, d + 1):
                        yy, xx = y + dy, x + dx
                        ref = (
                            (f1[b, :, y, x] * f2[b, :, yy, xx]).mean()
                            if 0 <= yy < 7 and 0 <= xx < 6
                            else 0.0
                        )
                        assert out[b, (dy + d) * 5 + dx + d, y, x] == pytest.approx(
                            float(ref), abs=1e-6
                        )


def test_constant_map_stays_constant():
    f = torch.full((1, 3, 12, 12), 0.7)
    disp = torch.randn(1, 2, 12, 12, generator=torch.Generator().manual_seed(1)) * 0.3
    out = forward_warp(f, disp)
    assert torch.allclose(
        out[..., 3:-3, 3:-3], torch.full_like(out[..., 3:-3, 3:-3], 0.7), atol=1e-6
    )


def test_affine_ramp_shifted_by_integer_displacement():
    h, w = 16, 20
    ys, xs = torch.meshgrid(
        torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij"
    )
    ramp = (0.3 * xs - 0.2 * ys + 1.0)[None, None]
    disp = torch.zeros(1, 2, h, w, dtype=torch.float64)
    disp[:, 0], disp[:, 1] = 2.0, -1.0
    out = forward_warp(ramp, disp)
    expected = 0.3 * (xs - 2) - 0.2 * (ys + 1) + 1.0
    assert torch.allclose(out[0, 0, 4:-4, 5:-5], expected[4:-4, 5:-5], atol=1e-9)


def test_general_map_is_shift_convolved_with_normalised_kernel():
    g = torch.Generator().manual_seed(2)
    f = torch.rand(1, 2, 18, 18, generator=g, dtype=torch.float64)
    disp = torch.zeros(1, 2, 18, 18, dtype=torch.float64)
    disp[:, 0], disp[:, 1] = 1.0, 2.0
    out = forward_warp(f, disp)
    shifted = torch.roll(f, shifts=(2, 1), dims=(2, 3))
    k = torch.arange(-2, 3, dtype=torch.float64)
    k2 = torch.exp(-(k[:, None] ** 2 + k[None] ** 2))
    k2 = (k2 / k2.sum()).expand(2, 1, 5, 5)
    blurred = F.conv2d(shifted, k2, padding=2, groups=2)
    assert torch.allclose(out[..., 6:-3, 5:-3], blurred[..., 6:-3, 5:-3], atol=1e-9)
    assert not torch.allclose(out[..., 6:-3, 5:-3], shifted[..., 6:-3, 5:-3], atol=1e-3)  # it blurs


def test_gradcheck():
    g = torch.Generator().manual_seed(3)
    f = torch.rand(1, 2, 5, 6, generator=g, dtype=torch.float64, requires_grad=True)
    # keep q away from .5 boundaries, where round() switches the 5x5 window
    disp = (torch.rand(1, 2, 5, 6, generator=g, dtype=torch.float64) * 0.6 - 0.3).requires_grad_(
        True
    )
    assert torch.autograd.gradcheck(forward_warp, (f, disp), eps=1e-6, atol=1e-5)


def test_batching_invariance():
    g = torch.Generator().manual_seed(4)
    f = torch.rand(3, 4, 9, 11, generator=g)
    disp = torch.randn(3, 2, 9, 11, generator=g) * 2
    together = forward_warp(f, disp)
    alone = torch.cat([forward_warp(f[i : i + 1], disp[i : i + 1]) for i in range(3)])
    assert torch.allclose(together, alone, atol=1e-6)


def test_deform_conv3x3_is_torchvisions_maths():
    """jcd's deformable convolution equals torchvision.ops.deform_conv2d (forward and every
    gradient), including offsets that sample outside the image."""
    from torchvision.ops import deform_conv2d

    from jcd.ops import deform_conv3x3

    torch.manual_seed(0)
    b, c, h, w, g = 2, 16, 11, 9, 8
    x = torch.randn(b, c, h, w, dtype=torch.float64, requires_grad=True)
    off = (torch.randn(b, 2 * g * 9, h, w, dtype=torch.float64) * 3).requires_grad_()
    mask = torch.rand(b, g * 9, h, w, dtype=torch.float64, requires_grad=True)
    weight = torch.randn(c, c, 3, 3, dtype=torch.float64, requires_grad=True)
    bias = torch.randn(c, dtype=torch.float64, requires_grad=True)
    ref = deform_conv2d(x, off, weight, bias, padding=1, mask=mask)
    ours = deform_conv3x3(x, off, mask, weight, bias, g)
    torch.testing.assert_close(ours, ref, rtol=1e-10, atol=1e-10)
    params = [x, off, mask, weight, bias]
    for a, r in zip(
        torch.autograd.grad(ours.square().sum(), params),
        torch.autograd.grad(ref.square().sum(), params),
    ):
        torch.testing.assert_close(a, r, rtol=1e-9, atol=1e-9)


def test_non_finite_displacements_splat_nothing():
    """A diverged model's NaN or infinite field must not become an out-of-range index: those
    pixels splat nothing, exactly as if moved far off the image."""
    from jcd.ops import forward_warp

    f = torch.rand(1, 2, 6, 6)
    d = torch.rand(1, 2, 6, 6) - 0.5
    bad, far = d.clone(), d.clone()
    bad[0, 0, 2, 3], bad[0, 1, 4, 1] = float("nan"), float("inf")
    far[0, :, 2, 3], far[0, :, 4, 1] = -100.0, -100.0
    out = forward_warp(f, bad)
    assert torch.isfinite(out).all()
    assert torch.equal(out, forward_warp(f, far))
    assert not torch.equal(out, forward_warp(f, d))
