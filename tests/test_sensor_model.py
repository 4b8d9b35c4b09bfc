"""Camera pipeline: noise statistics follow the model; a noiseless profile is plain sRGB."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rssim.colour import LUMA
from rssim.dataset.camera_pipeline import (
    AUTO_EXPOSURE_TARGET,
    CameraProfile,
    auto_exposure,
    camera_profiles,
    default_profiles,
    develop,
    draw_profiles,
    expose,
    exposure_target,
    misalign,
)
from rssim.errors import RssimError
from rssim.io import srgb_encode, to_uint8


@pytest.mark.parametrize("binning", [1, 2])
@pytest.mark.parametrize("level,gain,read", [(0.05, 1.0, 3.0), (0.3, 1.0, 0.0), (0.2, 4.0, 6.0)])
def test_mean_and_variance_follow_poisson_plus_read_noise(level, gain, read, binning):
    gs = dataclasses.replace(  # the sensor alone: the ISP's colour would mix the channels' noise
        default_profiles()["gs"],
        cfa="none",
        gain=gain,
        read_noise=read,
        binning=binning,
        saturation=1.0,
    )
    flat = np.full((300, 300, 3), level)
    v = expose(flat, gs, 0.002, np.random.default_rng(0))
    e = level * gs.electrons_per_unit(0.002)  # mean electrons of one photosite
    scale = gain / gs.full_well  # electrons -> normalised value
    assert v.shape == flat.shape
    assert v.mean() == pytest.approx(e * scale, rel=0.01)
    # a pixel averages binning^2 independent photosites
    assert v.var() == pytest.approx((e + read**2) * scale**2 / binning**2, rel=0.05)


def test_rs_and_gs_defaults_record_equal_intensities():
    p = default_profiles()
    assert p["rs"].electrons_per_unit(0.016) == pytest.approx(p["gs"].electrons_per_unit(0.002))
    assert p["gs"].electrons_per_unit(0.002) == pytest.approx(
        p["gs"].full_well
    )  # radiance 1 = full well
    for t_e in (0.0005, 0.004, 0.033):  # the filters follow the exposures they equalise
        p = default_profiles(t_e, 0.002)
        assert p["rs"].electrons_per_unit(t_e) == pytest.approx(p["gs"].electrons_per_unit(0.002))


def test_noiseless_profile_is_plain_srgb():
    rng = np.random.default_rng(1)
    img = rng.random((24, 32, 3)) * 1.2
    for cam, t in (("rs", 0.016), ("gs", 0.002)):
        got = develop(img, default_profiles()[cam].noiseless(), t, np.random.default_rng(2))
        np.testing.assert_array_equal(got, to_uint8(srgb_encode(img)))


def test_saturation_scales_colour_about_the_luminance_and_keeps_it():
    """v' = Y + s (v - Y): 0 leaves grey frames of the same luminance, 0.5 halves every
    pixel's chroma against 1 (as rendered)."""
    rng = np.random.default_rng(3)
    img = rng.random((16, 20, 3)) * 0.6
    base = dataclasses.replace(default_profiles()["gs"], cfa="none", shot_noise=False, read_noise=0)

    def v(s):
        return expose(img, dataclasses.replace(base, saturation=s), 0.002, np.random.default_rng(0))

    grey, half, full = v(0.0), v(0.5), v(1.0)
    np.testing.assert_allclose(grey, np.repeat(grey[..., :1], 3, -1), atol=1e-12)
    np.testing.assert_allclose(grey @ LUMA, full @ LUMA, atol=1e-12)
    y = (full @ LUMA)[..., None]
    np.testing.assert_allclose(half - y, 0.5 * (full - y), atol=1e-12)
    vivid = v(2.0)
    assert vivid.min() >= 0 and vivid.max() <= 1  # clipped to the full well


def test_auto_exposure_puts_the_percentile_at_the_configured_target():
    rng = np.random.default_rng(4)
    img = rng.random((40, 40, 3))
    lum = img @ LUMA
    for target in (AUTO_EXPOSURE_TARGET, 0.3, 1.6):
        gain = auto_exposure(img, exposure_target({"auto_exposure": target}))
        assert np.percentile(lum * gain, 99) == pytest.approx(target)
    assert exposure_target({}) == AUTO_EXPOSURE_TARGET


def test_cfa_and_demosaic_keep_a_flat_colour():
    p = dataclasses.replace(
        default_profiles()["gs"], shot_noise=False, read_noise=0, response="gamma", saturation=1.0
    )
    colour = np.array([0.6, 0.3, 0.1])
    out = expose(np.broadcast_to(colour, (32, 32, 3)), p, 0.002, np.random.default_rng(0))
    np.testing.assert_allclose(out[4:-4, 4:-4], np.broadcast_to(colour, (24, 24, 3)), atol=1e-6)


def test_response_curves_are_monotone_and_span_range():
    from rssim.dataset.camera_pipeline import response_curve

    v = np.linspace(0, 1, 101)
    for r in ("srgb", "gamma", "filmic"):
        y = response_curve(v, dataclasses.replace(CameraProfile(), response=r))
        assert y[0] == pytest.approx(0, abs=1e-6) and y[-1] == pytest.approx(1, abs=1e-6)
        assert np.all(np.diff(y) >= 0)


def test_misalignment_shifts_content_by_subpixel_amount():
    x = np.arange(64, dtype=float)
    img = np.broadcast_to(np.clip((x - 30) / 4, 0, 1)[None, :, None], (16, 64, 3)).copy()
    moved = misalign(img, dataclasses.replace(CameraProfile(), misalign_px=(0.5, 0.0)))
    # a linear ramp moved right by 0.5 px reads 0.5/4 lower
    np.testing.assert_allclose(moved[8, 31:33, 0], img[8, 31:33, 0] - 0.125, atol=1e-9)


def test_draw_profiles_deterministic_and_in_range():
    a = draw_profiles({}, np.random.default_rng(5))
    b = draw_profiles({}, np.random.default_rng(5))
    assert a == b
    assert 1 <= a["rs"].gain <= 4 and np.hypot(*a["gs"].misalign_px) < 0.6
    assert a["rs"].misalign_px == (0.0, 0.0)


def test_the_lens_blur_is_one_angle_at_every_frame_size():
    """#36 item 6: the drawn PSF is in pixels of a 640-px frame, so a 320-px frame gets half
    the sigma of its own pixels (the other draws unchanged); a 640-px image blurred and
    area-halved is then much nearer the half-size image blurred by its drawn sigma than by
    the 640-px sigma in its own pixels (what the 320x240 renders had)."""
    from scipy.ndimage import gaussian_filter

    from rssim.dataset.camera_pipeline import PSF_REFERENCE_WIDTH, lens_blur

    full = draw_profiles({}, np.random.default_rng(5), width=PSF_REFERENCE_WIDTH)
    half = draw_profiles({}, np.random.default_rng(5), width=PSF_REFERENCE_WIDTH // 2)
    assert full["gs"].psf_px == pytest.approx(2 * half["gs"].psf_px) and full["gs"].psf_px > 0
    assert dataclasses.replace(full["gs"], psf_px=0) == dataclasses.replace(half["gs"], psf_px=0)
    rng = np.random.default_rng(0)
    scene = gaussian_filter(rng.random((256, 256)), 1.5)[..., None]  # detail at every scale

    def halve(x):
        return x.reshape(x.shape[0] // 2, 2, x.shape[1] // 2, 2, -1).mean((1, 3))

    big = halve(lens_blur(scene, full["gs"]))
    small = lens_blur(halve(scene), half["gs"])
    too_much = lens_blur(halve(scene), full["gs"])  # sigma in the small frame's own pixels
    inner = (slice(8, -8), slice(8, -8))
    off = lambda x: np.abs(big - x)[inner].mean()  # noqa: E731
    assert off(small) < 0.4 * off(too_much)  # measured: 0.32


@pytest.mark.parametrize(
    "section,needle",
    [
        ({"rs": {"read_noise": -1}}, "read_noise"),
        ({"gs": {"full_well": 0}}, "full_well"),
        ({"gs": {"cfa": "RGBW"}}, "unknown cfa"),
        ({"gs": {"misalign_px": [1.5, 0]}}, "under 1 px"),
        ({"rs": {"colour": 1}}, "unknown key"),
        ({"random": {"gain": [3, 1]}}, "low <= high"),
        ({"lens": {}}, "unknown key"),
        ({"gs": {"saturation": -0.1}}, "saturation must be in"),
        ({"auto_exposure": 0}, "auto_exposure must be in"),
        ({"auto_exposure": "bright"}, "auto_exposure must be in"),
    ],
)
def test_bad_parameters(section, needle):
    with pytest.raises(RssimError, match=needle):
        camera_profiles(section)
