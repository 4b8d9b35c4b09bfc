"""Clean images (issue #15): Monte Carlo noise removed before the sensor's, camera noise
like real footage, geometry untouched by the denoiser."""

from __future__ import annotations

import numpy as np
import pytest

from rssim.cli import main
from rssim.colour import LUMA
from rssim.denoise import denoise
from rssim_testing import ROOT, render

STATIC = ROOT / "scenes" / "analytic" / "static_textured.xml"


def test_noise_estimator_recovers_known_noise():
    from rssim.dataset.measure.image_figures import noise_sigma

    rng = np.random.default_rng(0)
    y, x = np.mgrid[:120, :160]
    smooth = 120 + 50 * np.sin(x / 25) * np.cos(y / 17)
    for sigma in (0.5, 1.0, 3.0):
        assert noise_sigma(smooth + rng.normal(0, sigma, smooth.shape)) == pytest.approx(
            sigma, rel=0.05
        )
    rgb = np.repeat((smooth + rng.normal(0, 2.0, smooth.shape))[..., None], 3, -1)
    assert noise_sigma(rgb) == pytest.approx(2.0, rel=0.05)


def test_denoised_render_is_closer_to_the_high_spp_reference(variant, tmp_path):
    size = dict(width=64, height=48)
    raw = render(tmp_path / "raw", STATIC, ["gs_sharp"], frame=0, spp=8, denoise="none", **size)[
        "gs_sharp"
    ]
    clean = render(tmp_path / "dn", STATIC, ["gs_sharp"], frame=0, spp=8, denoise="oidn", **size)[
        "gs_sharp"
    ]
    ref = render(
        tmp_path / "ref", STATIC, ["gs_sharp"], frame=0, spp=512, seed=7, denoise="none", **size
    )["gs_sharp"]
    rmse = lambda a: float(np.sqrt(np.mean((np.clip(a, 0, 1) - np.clip(ref, 0, 1)) ** 2)))  # noqa: E731
    assert rmse(clean) < 0.6 * rmse(raw), (rmse(clean), rmse(raw))


def test_denoise_none_is_the_raw_estimate(variant, tmp_path):
    """--denoise none writes exactly what the renderer estimated (no AOV pass, no filter)."""
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description
    from rssim.io import write_exr

    out = tmp_path / "o"
    assert (
        main(
            [
                "render",
                str(STATIC),
                "--out",
                str(out),
                "--spp",
                "2",
                "--denoise",
                "none",
                "--no-progress",
                "-D",
                "width=24",
                "-D",
                "height=16",
            ]
        )
        == 0
    )
    desc = load_scene_description(STATIC, {"width": "24", "height": "16"})
    write_exr(tmp_path / "raw.exr", Renderer(desc).render("rs_blur", 0, 2, 0).image)
    assert (out / "rs_blur" / "00000.exr").read_bytes() == (tmp_path / "raw.exr").read_bytes()


def test_aovs_leave_the_radiance_alone(variant):
    """The albedo/normal guides come from the same samples: adding them changes no
    radiance bit; they have the image's shape and unit normals where surfaces are hit."""
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    desc = load_scene_description(STATIC, {"width": "24", "height": "16"})
    plain, guided = (
        Renderer(desc).render("rs_blur", 0, 4, 3),
        Renderer(desc, aovs=True).render("rs_blur", 0, 4, 3),
    )
    assert np.array_equal(plain.image, guided.image)
    assert guided.albedo.shape == (16, 24, 3) and guided.normal.shape == (16, 24, 3)
    assert np.abs(np.linalg.norm(guided.normal, axis=-1) - 1).min() < 0.05


def test_missing_denoiser_is_one_line(variant, tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pyoidn", None)  # import fails
    out = tmp_path / "o"
    rc = main(["render", str(STATIC), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        rc == 2 and len(err) == 1 and "pip install pyoidn" in err[0] and "--denoise none" in err[0]
    ), err
    assert not out.exists()


def test_default_cameras_record_a_static_scene_alike():
    """The default RS/GS profiles (ND filter, splitter) deliver a static scene with equal
    brightness and noise: identity PSNR limited by noise alone (>= 35 dB), the two noise
    levels within 1 dB, daylight noise like machine-vision footage (0.7 - 1.6 levels)."""
    from skimage import data

    from rssim.dataset.camera_pipeline import camera_profiles, develop
    from rssim.dataset.measure.image_figures import noise_sigma

    scene = (data.astronaut()[::2, ::2] / 255.0) ** 2.2 * 0.8  # a linear daylight-like image
    profiles, _ = camera_profiles({})
    rs = develop(scene, profiles["rs"], 0.016, np.random.default_rng(1))
    gs = develop(scene, profiles["gs"], 0.002, np.random.default_rng(2))
    clean = develop(scene, profiles["gs"].without_noise(), 0.002, np.random.default_rng(0))
    mse = np.mean((rs.astype(float) - gs.astype(float)) ** 2)
    assert 10 * np.log10(255**2 / mse) >= 35
    s_rs = noise_sigma(rs.astype(float) - clean + 128)
    s_gs = noise_sigma(gs.astype(float) - clean + 128)
    assert abs(20 * np.log10(s_rs / s_gs)) < 1.0
    assert 0.7 <= s_gs <= 1.6, s_gs


def test_blend_keeps_exact_pixels_and_fills_black_dropouts():
    """Exact pixels keep their bits; a pixel on a surface whose few samples all came back
    black (variance 0) inside a noisy region is denoised."""
    pytest.importorskip("pyoidn")
    rng = np.random.default_rng(3)
    img = np.full((48, 64, 3), 0.5, np.float32)
    var = np.zeros((48, 64), np.float32)
    img[:, 32:] = 0.05 + rng.normal(0, 0.02, (48, 32, 3)).astype(np.float32)  # dim and noisy
    var[:, 32:] = 0.02**2
    img[20, 48] = 0.0
    var[20, 48] = 0.0  # a dropout
    albedo = np.full_like(img, 0.5)
    normal = np.zeros_like(img)
    normal[..., 2] = 1
    out = denoise(img, albedo, normal, "oidn", variance=var)
    assert np.array_equal(out[:, :28], img[:, :28])  # exact half untouched
    assert out[20, 48].mean() > 0.02  # the dropout is filled


def _heavy_tailed(rng, h=96, w=128, spp=8, hit=0.05):
    """A grey image whose every sample is 0 or truth / hit (rare bright paths): the raw
    mean, its per-pixel variance of the mean, and the truth."""
    y, x = np.mgrid[:h, :w]
    truth = 0.3 + 0.15 * np.sin(x / 9.0) * np.cos(y / 13.0)
    samples = (rng.random((spp, h, w)) < hit) * (truth / hit)
    mean = samples.mean(0)
    var = np.maximum((samples**2).mean(0) - mean**2, 0) / (spp - 1)
    grey = lambda v: np.repeat(v[..., None], 3, -1).astype(np.float32)  # noqa: E731
    return grey(mean), var.astype(np.float32), truth


def test_the_denoised_mean_is_matched_where_the_raw_estimate_has_converged():
    """A denoiser that removes bright outliers darkens (here by 40 %); matching its local
    means to the raw estimate's puts the mean back within the estimate's own error, and
    keeps the denoised picture (a smooth one, not the speckles)."""
    from scipy.ndimage import gaussian_filter

    from rssim.denoise import match_local_mean

    rng = np.random.default_rng(3)
    raw, var, truth = _heavy_tailed(rng)
    dark = 0.6 * gaussian_filter(raw, (3, 3, 0))
    fixed = match_local_mean(dark, raw, var)
    se = np.sqrt(var.sum()) / var.size
    assert abs(dark[..., 0].mean() - truth.mean()) > 20 * se  # the biased input
    assert abs(fixed[..., 0].mean() - truth.mean()) < 3 * se
    # 32-px blocks (raw relative error about 5 %): within 3 of those of the truth
    blocks = lambda a: a.reshape(3, 32, 4, 32).mean((1, 3))  # noqa: E731
    assert np.abs(blocks(fixed[..., 0]) / blocks(truth) - 1).max() < 0.15
    # the picture is the denoiser's (smooth), not the raw speckles
    assert np.std(np.diff(fixed[..., 0], axis=1)) < 0.2 * np.std(np.diff(raw[..., 0], axis=1))


def test_an_exact_estimate_fixes_the_means_and_an_unconverged_one_only_the_frames():
    """Converged raw block means are the default's in full; unconverged ones leave the
    denoised picture's local structure alone, and the frame mean is the raw one in any
    case (#37: a soft weight alone left a systematic darkening in every frame)."""
    from rssim.denoise import match_local_mean

    y, x = np.mgrid[:48, :64]
    exact = np.repeat((0.2 + 0.1 * (x > 30))[..., None], 3, -1).astype(np.float32)
    off = exact * (1.05 + 0.05 * (y > 24))[..., None]  # 5 % bright above, 10 % below
    fixed = match_local_mean(off, exact, np.zeros((48, 64), np.float32))
    blocks = lambda a: a.reshape(3, 16, 4, 16).mean((1, 3))  # noqa: E731
    assert np.abs(blocks(fixed[..., 0]) / blocks(exact[..., 0]) - 1).max() < 0.01
    # differences well inside the raw means' own error (over 20 % at every scale): the
    # local pattern stands (moved by under a tenth), the frame mean is the raw one
    wild = np.full((48, 64), 10.0, np.float32)
    kept = match_local_mean(off, exact, wild)
    assert abs(kept.mean() / exact.mean() - 1) < 1e-4
    ratio = (kept / off)[..., 0]
    assert ratio.max() / ratio.min() - 1 < 0.005


BSDF_SAMPLED = """<scene version="3.0.0">
  <default name="width" value="64"/><default name="height" value="48"/>
  <integrator type="direct"><integer name="emitter_samples" value="0"/>
    <integer name="bsdf_samples" value="1"/></integrator>
  <sensor type="rolling_shutter">
    <float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="0, 1.2, -3" target="0, 0.3, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="$width"/><integer name="height" value="$height"/>
      <rfilter type="box"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="4"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
  </shape>
  <shape type="sphere"><point name="center" x="0.3" y="1.5" z="0.2"/><float name="radius" value="0.05"/>
    <emitter type="area"><rgb name="radiance" value="400"/></emitter></shape>
</scene>"""


def test_the_default_image_keeps_the_mean_of_a_heavy_tailed_estimate(variant, tmp_path):
    """#24 1: a small light reached only by BSDF sampling makes rare bright samples; OIDN
    alone dropped them and darkened the frame (-19.5 % here, -23 % at 160x120:
    benchmarks/denoise_bias.py).
    The default keeps the raw estimate's mean (an unbiased one), from the same samples."""
    pytest.importorskip("pyoidn")
    scene = tmp_path / "s.xml"
    scene.write_text(BSDF_SAMPLED)
    raw, clean = (
        render(tmp_path / d, scene, ["gs_sharp"], frame=0, spp=8, denoise=d)["gs_sharp"]
        for d in ("none", "oidn")
    )
    assert raw.mean() > 0
    # the raw frame mean's own relative error is about 50 %; OIDN alone: -19.5 % here, the
    # soft matching alone -19 % to +65 % (benchmarks/denoise_bias.py): the default's frame
    # luminance is the raw one's
    luma = np.array(LUMA)
    assert abs((clean @ luma).mean() / (raw @ luma).mean() - 1) < 1e-4, (clean.mean(), raw.mean())
    assert np.std(np.diff(clean.mean(-1), axis=1)) < 0.5 * np.std(np.diff(raw.mean(-1), axis=1))
