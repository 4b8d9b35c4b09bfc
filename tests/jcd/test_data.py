"""Datasets in each layout, the row-time map, and their errors."""

import json

import pytest

torch = pytest.importorskip("torch")

from jcd.data import DataError, RSCDWindows, scan, time_map  # noqa: E402
from jcd_fixtures import make_bsrscd, make_fastec  # noqa: E402


def test_bsrscd_windows(bsrscd):
    seqs = scan(bsrscd, "train")
    assert [s.name for s in seqs] == ["0000", "0001"] and len(seqs[0].inputs) == 5
    ds = RSCDWindows(seqs)
    assert len(ds) == 2 * 3  # first and last frame have no window
    item = ds[0]
    assert item["frames"].shape == (3, 3, 32, 32) and item["target"].shape == (3, 32, 32)
    assert item["index"] == 1 and item["frames"].min() >= 0 and item["frames"].max() <= 1


def test_fastec_and_auto_layout(tmp_path):
    root = make_fastec(tmp_path / "fastec")
    seqs = scan(root, "train", "auto")
    assert [s.name for s in seqs] == ["seq0", "seq1"] and seqs[0].inputs[
        0
    ].name == "000_rolling.png"
    assert seqs[0].targets[0].name == "000_global_middle.png"
    assert len(RSCDWindows(seqs)) == 2 * 2


def test_time_map_built_before_crop(bsrscd):
    full = time_map(32, 32)
    assert full[0, 0, 0] == pytest.approx(-0.5) and full[0, 31, 5] == pytest.approx(0.5)
    ds = RSCDWindows(scan(bsrscd, "train"), crop=(16, 16), seed=3)
    item = ds[1]
    rows = item["time_map"][0, :, 0]
    step = 1 / 31
    assert torch.allclose(rows[1:] - rows[:-1], torch.full((15,), step), atol=1e-6)
    assert -0.5 <= float(rows[0]) and float(rows[-1]) <= 0.5
    assert torch.equal(ds[1]["frames"], item["frames"])  # same (seed, epoch, item): same crop
    ds.set_epoch(1)
    assert not all(
        torch.equal(ds[n]["frames"], RSCDWindows(ds.sequences, (16, 16), 3)[n]["frames"])
        for n in range(len(ds))
    )


def test_rssim_scan_direction_is_used(bsrscd):
    meta = bsrscd / "train" / "rssim" / "0000" / "meta.json"
    meta.parent.mkdir(parents=True)
    meta.write_text(json.dumps({"timing": {"readout_direction": "left_to_right"}}))
    seqs = scan(bsrscd, "train")
    tm = RSCDWindows(seqs)[0]["time_map"]
    assert seqs[0].readout_direction == "left_to_right"
    assert tm[0, 5, 0] == pytest.approx(-0.5) and tm[0, 5, 31] == pytest.approx(0.5)


def test_errors_name_the_folder(tmp_path, bsrscd):
    with pytest.raises(DataError, match="valid/rolling: missing folder"):
        scan(bsrscd, "valid", "bsrscd")
    short = make_bsrscd(tmp_path / "short", splits=("train",), frames=2)
    with pytest.raises(DataError, match="has 2 frames, a 3-frame model needs at least 3"):
        RSCDWindows(scan(short, "train"))
    odd = make_bsrscd(tmp_path / "odd", splits=("train",), seqs=1)
    from PIL import Image

    Image.new("RGB", (30, 32)).save(odd / "train" / "rolling" / "0000" / "00002.png")
    with pytest.raises(DataError, match="00002.png: size"):
        RSCDWindows(scan(odd, "train"))[0]
    with pytest.raises(DataError, match="neither the BS-RSCD, the Fastec-RS nor the pairs layout"):
        scan(tmp_path, "train")
