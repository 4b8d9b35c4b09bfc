"""Radial lens distortion (sensor k1, k2): the maths, a straight edge imaged as the closed-
form curve, and a lens that folds the image rejected."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from rssim_testing import ROOT, edge_profile_stats

EDGE = ROOT / "scenes" / "analytic" / "edge.xml"


def test_undistortion_inverts_distortion():
    from rssim.description.camera import (
        check_distortion,
        distortion_factor,
        intrinsics,
        undistortion_factor,
    )

    K = intrinsics(65.2, "x", 128, 96)
    for k1, k2 in ((-0.15, 0.02), (0.2, 0.0), (0.05, -0.01)):
        check_distortion(k1, k2, K, 128, 96)
        x = np.random.default_rng(0).uniform(-0.6, 0.6, (1000, 2))
        xd = x * distortion_factor((x * x).sum(1), k1, k2)[:, None]
        np.testing.assert_allclose(
            xd * undistortion_factor((xd * xd).sum(1), k1, k2)[:, None], x, atol=1e-12
        )


def _edge_centres(variant, **defines):
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    desc = load_scene_description(
        EDGE,
        {
            "cam_x0": "0",
            "cam_x1": "0",
            "plane_x0": "0.8",
            "plane_x1": "0.8",
            **{k: str(v) for k, v in defines.items()},
        },
    )
    centre, _ = edge_profile_stats(Renderer(desc).render("gs_sharp", 1, 256, 0).image)
    return centre, desc.sensor.K


def test_straight_edge_follows_the_lens(variant):
    """A still camera sees a vertical edge at normalised x_u; through the lens, row y_d
    shows it at x_d = x_u (1 + k1 r^2 + k2 r^4) with y_d = y_u (1 + k1 r^2 + k2 r^4)."""
    from rssim.description.camera import distortion_factor

    k1, k2 = -0.15, 0.02
    pinhole, K = _edge_centres(variant)
    f, cx, cy = K[0, 0], K[0, 2], K[1, 2]
    assert np.std(pinhole) < 0.02  # straight without a lens
    xu = (pinhole.mean() - cx) / f
    curved, _ = _edge_centres(variant, k1=k1, k2=k2)
    yd = (np.arange(len(curved)) + 0.5 - cy) / f
    yu = yd.copy()
    for _ in range(50):  # solve y_u * F(x_u^2 + y_u^2) = y_d by fixed point
        yu = yd / distortion_factor(xu**2 + yu**2, k1, k2)
    expected = xu * distortion_factor(xu**2 + yu**2, k1, k2) * f + cx
    assert np.ptp(expected) > 1.0  # a visibly curved line
    err = np.abs(curved - expected)  # MC noise of the edge centroid: ~0.03 px per row
    assert err.mean() < 0.03 and err.max() < 0.12, err


def test_folding_lens_is_rejected(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "rssim",
            "render",
            str(EDGE),
            "--out",
            str(tmp_path / "o"),
            "-D",
            "k1=-0.4",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "k1=-0.4" in p.stderr and "edge.xml" in p.stderr and not (tmp_path / "o").exists()
