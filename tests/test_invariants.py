"""Invariants: a static scene looks the same through every shutter, and a rolling
shutter with no line time and a tiny exposure is Mitsuba's own perspective camera.

These are properties of the Monte Carlo estimator (unbiased, noise-limited agreement),
so they are checked on the raw estimate (``denoise="none"``); tests/test_physics.py
checks the geometry of denoised images."""

import numpy as np

from rssim_testing import ROOT, render

STATIC = ROOT / "scenes" / "analytic" / "static_textured.xml"


def mad(a, b):
    """Mean absolute difference of display-range images: robust to fireflies, which
    make RMS estimates of path-traced noise swing by tens of percent."""
    return float(np.mean(np.abs(np.minimum(a, 1.0).astype(np.float64) - np.minimum(b, 1.0))))


def mean_diff(a, b):
    return abs(float(np.mean(np.minimum(a, 1.0).astype(np.float64) - np.minimum(b, 1.0))))


def test_static_scene_all_streams_agree(variant, tmp_path):
    streams = ["rs_blur", "gs_sharp", "rs_sharp", "gs_blur", "gs_sharp_first", "gs_sharp_last"]
    a = render(tmp_path / "a", STATIC, streams, frame=2, seed=0, denoise="none")
    b = render(tmp_path / "b", STATIC, ["rs_blur"], frame=2, seed=1, denoise="none")
    noise = mad(a["rs_blur"], b["rs_blur"])  # two independent estimates of one image
    assert noise > 0
    for s in streams[1:]:
        assert mad(a["rs_blur"], a[s]) < 1.1 * noise, s
        # the mean of one render wanders by ~2.5 % of the MAD (fireflies); 1 % brightness
        # errors would show as ~12 %
        assert mean_diff(a["rs_blur"], a[s]) < 0.12 * noise, s


def perspective_reference(desc, frame, spp, seed):
    """mi.render of the same scene with a plain perspective sensor at the pose of t_k."""
    from rssim.backend.reference import perspective_scene, render_perspective

    scene = perspective_scene(desc, desc.sensor.timing.frame_time(frame))
    return render_perspective(scene, spp, seed)


def test_zero_line_time_tiny_exposure_is_perspective(variant, tmp_path):
    from rssim.description.scene import load_scene_description

    defines = dict(line_time=0, exposure=1e-7, gs_exposure=1e-7, cam_x0=-1, cam_x1=1)
    ours = render(tmp_path / "a", STATIC, ["rs_blur"], frame=3, spp=64, denoise="none", **defines)[
        "rs_blur"
    ]
    ours2 = render(
        tmp_path / "b", STATIC, ["rs_blur"], frame=3, spp=64, seed=7, denoise="none", **defines
    )["rs_blur"]
    desc = load_scene_description(STATIC, {k: str(v) for k, v in defines.items()})
    ref = perspective_reference(desc, 3, 64, seed=3)
    noise = mad(ours, ours2)
    assert mad(ours, ref) < 1.1 * noise
    assert mean_diff(ours, ref) < 0.12 * noise
    # the test can fail: the same scene from the pose of another frame differs clearly
    other = perspective_reference(desc, 2, 64, seed=3)
    assert mad(ours, other) > 1.5 * noise
