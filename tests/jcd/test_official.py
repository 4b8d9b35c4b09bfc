"""`JCD()` is the published network: the official model/JCD.py's parameter names and shapes,
written out here from its layer list, convert and load one for one (`jcd convert-official`)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch

from jcd import checkpoint
from jcd.cli import main
from jcd.model import JCD, parameter_count
from jcd.official import convert_state, jcd_name


def _conv(name, cin, cout, k=3):
    return [(f"{name}.weight", (cout, cin, k, k)), (f"{name}.bias", (cout,))]


def _resblocks(prefix, n):
    return [
        p
        for k in range(3)
        for j in range(2)
        for p in _conv(f"{prefix}.net.{k}.conv_block.{j}.net.0", n, n)
    ]


def official_shapes(init: int = 32) -> list[tuple[str, tuple[int, ...]]]:
    """model/JCD.py's ``Model().state_dict()`` (names and shapes), from its constructors."""
    c = (init, 2 * init, 4 * init)
    out = _conv("encoder.conv0.net.0", 3, c[0], 7) + _resblocks("encoder.resblocks0", c[0])
    out += _conv("encoder.conv1.net.0", c[0], c[1]) + _resblocks("encoder.resblocks1", c[1])
    out += _conv("encoder.conv2.net.0", c[1], c[2]) + _resblocks("encoder.resblocks2", c[2])
    growth = 2 * init
    for i in range(5):  # RDNet(4 * init, growth 2 * init, 3 layers, 5 blocks)
        for j in range(3):
            out += _conv(f"middle_net.RDBs.{i}.dense_layers.{j}.conv", c[2] + j * growth, growth)
        out += _conv(f"middle_net.RDBs.{i}.conv1x1", c[2] + 3 * growth, c[2], 1)
    out += _conv("middle_net.conv1x1", 5 * c[2], c[2], 1) + _conv("middle_net.conv3x3", c[2], c[2])
    od = 81
    dd = np.cumsum([128, 128, 96, 64, 32])
    for j, w in enumerate([128, 128, 96, 64, 32]):
        out += _conv(f"flow_decoder.conv2_{j}.net.0", od + (dd[j - 1] if j else 0), w)
    out += _conv("flow_decoder.predict_flow2", od + dd[4], 2)
    out += [
        ("flow_decoder.deconv2.weight", (2, 2, 4, 4)),
        ("flow_decoder.deconv2.bias", (2,)),
        ("flow_decoder.upfeat2.weight", (od + dd[4], 2, 4, 4)),
        ("flow_decoder.upfeat2.bias", (2,)),
    ]
    od = 81 + 2 + 2
    dd = np.cumsum([64, 64, 48, 32, 16])
    for j, w in enumerate([64, 64, 48, 32, 16]):
        out += _conv(f"flow_decoder.conv1_{j}.net.0", od + (dd[j - 1] if j else 0), w)
    out += _conv("flow_decoder.predict_flow1", od + dd[4], 2)
    out += _conv("img_decoder.pred_img2.conv0", c[2], 3) + _conv(
        "img_decoder.pred_img1.conv0", c[1] + 3, 3
    )
    out += _conv("img_decoder.pred_img0.conv0", c[0] + 3, 3)
    out += _resblocks("img_decoder.resblocks2", c[2]) + _conv(
        "img_decoder.upconv2.net.0.net.0", c[2], c[1]
    )
    out += _resblocks("img_decoder.resblocks1", c[1] + 3) + _conv(
        "img_decoder.upconv1.net.0.net.0", c[1] + 3, c[0]
    )
    out += _resblocks("img_decoder.resblocks0", c[0] + 3)
    for level, n in (("2", c[2]), ("1", c[1]), ("0", c[0])):
        f = f"img_decoder.fusion{level}"
        out += [
            (f"{f}.attention.F_f.0.weight", (6 * n, 3 * n)),
            (f"{f}.attention.F_f.0.bias", (6 * n,)),
            (f"{f}.attention.F_f.2.weight", (3 * n, 6 * n)),
            (f"{f}.attention.F_f.2.bias", (3 * n,)),
        ]
        out += _conv(f"{f}.attention.condense", 3 * n, n, 1) + _conv(
            f"{f}.deform.deform_offset", n, 27 * 8
        )
        out += [(f"{f}.deform.deform.weight", (n, n, 3, 3)), (f"{f}.deform.deform.bias", (n,))]
    return out


def fake_official(seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    return {
        f"module.{name}": torch.randn(shape, generator=g) * 0.01
        for name, shape in official_shapes()
    }


def test_published_parameters_one_for_one():
    shapes = official_shapes()
    model = JCD()
    assert parameter_count(model) == sum(
        int(np.prod(s)) for _, s in shapes
    )  # 7.5 M, the paper's count
    official = fake_official()
    ours = convert_state(official)
    assert len(ours) == len(official) == len(model.state_dict())
    model.load_state_dict(ours)  # strict: every name and shape
    for name, tensor in official.items():
        assert torch.equal(ours[jcd_name(name)], tensor)


def _spoiled(change) -> dict:
    """A complete official state dict whose first weight is changed by ``change``."""
    official = fake_official()
    first = next(iter(official))
    return {**official, first: change(official[first])}


def test_convert_official_cli(tmp_path, capsys):
    official = fake_official(1)
    ckpt = tmp_path / "model_best.pth.tar"
    torch.save(
        {
            "epoch": 401,
            "model": "JCD",
            "state_dict": official,
            "register_dict": {"PSNR_valid": {1: 20.0}},
            "optimizer": {"state": {}, "param_groups": []},
        },
        ckpt,
    )
    out = tmp_path / "jcd_official.pt"
    assert main(["convert-official", str(ckpt), "--out", str(out)]) == 0
    model = checkpoint.model_from(checkpoint.load(out), out)
    w = official["module.img_decoder.fusion1.deform.deform_offset.weight"]
    assert torch.equal(model.fuse2.align.offset_mask.weight, w)  # float32 kept
    frames, tm = torch.rand(1, 3, 3, 16, 16), torch.zeros(1, 1, 16, 16)
    with torch.no_grad():
        assert torch.isfinite(model(frames, tm)["images"][0]).all()
    capsys.readouterr()
    assert main(["convert-official", str(ckpt), "--out", str(out)]) == 2  # no silent overwrite
    assert "--overwrite" in capsys.readouterr().err


@pytest.mark.parametrize(
    "make, words",
    [
        (
            lambda: {"state_dict": {"module.encoder.conv9.net.0.weight": torch.zeros(1)}},
            "not a parameter of the published",
        ),
        (
            lambda: {"state_dict": {k: v for k, v in list(fake_official().items())[1:]}},
            "do not fit the published JCD",
        ),
        (lambda: {"model": "ESTRNN", "state_dict": {}}, "not of JCD"),
        # #37: NaN, integer and complex weights were converted
        (lambda: {"state_dict": _spoiled(lambda w: w * float("nan"))}, "NaN or infinite"),
        (lambda: {"state_dict": _spoiled(lambda w: w.long())}, "torch.int64, not a real float"),
        (lambda: {"state_dict": _spoiled(lambda w: w.to(torch.complex64))}, "not a real float"),
        (lambda: {"state_dict": _spoiled(lambda w: w + 1e30)}, "beyond 1e+06"),
    ],
)
def test_convert_official_refuses_other_models(tmp_path, capsys, make, words):
    ckpt = tmp_path / "c.pth.tar"
    torch.save(make(), ckpt)
    out = tmp_path / "o.pt"
    assert main(["convert-official", str(ckpt), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not out.exists()


class _Exploit:
    def __reduce__(self):
        return (print, ("ran",))


def test_convert_official_never_unpickles_code(tmp_path, capsys):
    ckpt = tmp_path / "evil.pth.tar"
    ckpt.write_bytes(pickle.dumps({"state_dict": _Exploit()}))
    assert main(["convert-official", str(ckpt), "--out", str(tmp_path / "o.pt")]) == 2
    captured = capsys.readouterr()
    assert "refused" in captured.err and "ran" not in captured.out
