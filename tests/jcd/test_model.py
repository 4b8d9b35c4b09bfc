"""JCD model: shapes, ablations, published size, and that it can learn."""

import pytest

torch = pytest.importorskip("torch")

from jcd.model import JCD, JCDConfig, parameter_count  # noqa: E402


def inputs(b, h, w, seed=0):
    g = torch.Generator().manual_seed(seed)
    frames = torch.rand(b, 3, 3, h, w, generator=g)
    rows = torch.arange(h, dtype=torch.float32) / (h - 1) - 0.5
    return frames, rows.view(1, 1, h, 1).expand(b, 1, h, w).contiguous()


@pytest.mark.parametrize("h, w", [(16, 16), (24, 32), (32, 20)])
def test_output_shapes(h, w):
    model = JCD(width=0.25)
    out = model(*inputs(2, h, w))
    assert [tuple(i.shape) for i in out["images"]] == [
        (2, 3, h, w),
        (2, 3, h // 2, w // 2),
        (2, 3, h // 4, w // 4),
    ]
    assert len(out["displacements"]) == 6 and tuple(out["displacements"][0].shape) == (2, 2, h, w)


@pytest.mark.parametrize("switch", ["no_middle_stream", "no_dcn", "single_warp"])
def test_ablations_build_and_run(switch):
    model = JCD(width=0.25, **{switch: True})
    out = model(*inputs(1, 16, 16))
    assert out["images"][0].shape == (1, 3, 16, 16)
    if switch == "single_warp":
        assert len(out["displacements"]) == 3
    full = parameter_count(JCD(width=0.25))
    assert parameter_count(model) < full


def test_published_configuration_size():
    n = parameter_count(JCD())
    assert JCD().config == JCDConfig()
    assert 7.0e6 < n < 8.5e6, n  # the reference counts about 7.5 M from the layer list


def test_rejects_bad_sizes():
    with pytest.raises(ValueError, match="multiples of 4"):
        JCD(width=0.25)(*inputs(1, 18, 16))


def test_tiny_model_overfits_one_batch():
    torch.manual_seed(0)
    model = JCD(width=0.25)
    frames, tm = inputs(1, 8, 8)
    target = torch.rand(1, 3, 8, 8, generator=torch.Generator().manual_seed(9))
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    from jcd.losses import charbonnier

    def loss_fn():
        return charbonnier(model(frames, tm)["images"][0], target)

    first = float(loss_fn().detach())
    for _ in range(60):
        opt.zero_grad()
        loss = loss_fn()
        loss.backward()
        opt.step()
    assert float(loss_fn().detach()) < first / 3  # 0.22 of it after 60 steps, 0.03 after 150
