"""The timing contract of docs/conventions.md, without any renderer."""

import numpy as np
import pytest

from rssim.description.timing import DIRECTIONS, STREAMS, SensorTiming, parse_streams
from rssim.errors import RssimError


def timing(**kw):
    base = dict(
        width=64,
        height=48,
        frame_rate=15.0,
        exposure_time=0.016,
        gs_exposure_time=0.002,
        line_time=1e-4,
    )
    base.update(kw)
    return SensorTiming.from_params(**base)


def test_rolling_windows_follow_formula():
    t = timing()
    k = 7
    start, end = t.windows(STREAMS["rs_blur"], k)
    i = np.arange(48)
    c = k / 15 + (i - 47 / 2) * 1e-4
    np.testing.assert_allclose(start, c - 0.008, rtol=0, atol=1e-15)
    np.testing.assert_allclose(end, c + 0.008, rtol=0, atol=1e-15)
    # the image centre is at t_k
    assert np.isclose((start[23] + start[24]) / 2 + 0.008, k / 15)


def test_global_streams():
    t = timing()
    for name, centre in (
        ("gs_sharp", 0.0),
        ("gs_sharp_first", -23.5e-4),
        ("gs_sharp_last", 23.5e-4),
    ):
        s, e = t.windows(STREAMS[name], 3)
        assert np.allclose(s, 3 / 15 + centre - 0.001) and np.allclose(e - s, 0.002)
    s, e = t.windows(STREAMS["gs_blur"], 0)
    assert np.allclose(e - s, 0.016) and np.ptp(s) == 0
    s, e = t.windows(STREAMS["rs_sharp"], 0)
    assert np.allclose(e - s, 0.002) and np.isclose(s[1] - s[0], 1e-4)


def test_lines_of_pixels_per_direction():
    x, y = np.array([0, 63, 5]), np.array([0, 47, 9])
    assert timing(readout_direction="top_to_bottom").line_of_pixel(x, y).tolist() == [0, 47, 9]
    assert timing(readout_direction="bottom_to_top").line_of_pixel(x, y).tolist() == [47, 0, 38]
    lr = timing(readout_direction="left_to_right", line_time=1e-4)
    assert lr.num_lines == 64 and lr.line_of_pixel(x, y).tolist() == [0, 63, 5]
    assert timing(readout_direction="right_to_left").line_of_pixel(x, y).tolist() == [63, 0, 58]


def test_readout_time_alternative_and_default():
    assert np.isclose(timing(line_time=None, readout_time=0.0048).line_time, 1e-4)
    assert np.isclose(timing(line_time=None).readout_time, 0.016)


@pytest.mark.parametrize(
    "kw, words",
    [
        (dict(line_time=1e-4, readout_time=0.01), "not both"),
        (dict(exposure_time=0.0), "exposure_time must be positive"),
        (dict(exposure_time=-1), "exposure_time must be positive"),
        (dict(line_time=-1e-4), "line_time must be >= 0"),
        (dict(exposure_time=0.1), "longer than the frame period"),
        (dict(line_time=0.01), "readout of 48 lines"),
        (dict(readout_direction="diagonal"), "unknown readout_direction 'diagonal'"),
    ],
)
def test_bad_timing(kw, words):
    with pytest.raises(RssimError, match=words):
        timing(**kw)


def test_summary_overlap():
    t = timing(line_time=0.06 / 48, exposure_time=0.06)
    s = t.summary()
    assert np.isclose(s["rs_frame_span"], 0.06 + 47 * 0.06 / 48)
    assert np.isclose(s["overlap_with_next_frame"], s["rs_frame_span"] - 1 / 15)


def test_parse_streams():
    assert parse_streams("rs_blur, gs_sharp,rs_blur") == ("rs_blur", "gs_sharp")
    with pytest.raises(RssimError, match="unknown stream 'nope'"):
        parse_streams("rs_blur,nope")
    assert set(DIRECTIONS) == {"top_to_bottom", "bottom_to_top", "left_to_right", "right_to_left"}
