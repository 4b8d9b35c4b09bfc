"""Ground-truth fields: closed forms, warping consistency, reprojection of depth and poses."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from rssim_testing import EDGE, ROOT, VARIANT


def _gt(out, kind, k=1):
    from rssim.io import read_gt

    return read_gt(out / "gt" / kind / f"{k:05d}.exr", kind)


def _render_gt(
    out, scene, kinds, streams=("rs_sharp", "gs_sharp"), frame=1, frames=1, spp=16, **defines
):
    from rssim.render_job import RenderJobOptions, render_scene

    settings = RenderJobOptions(
        frames=frames,
        start_frame=frame,
        spp=spp,
        streams=tuple(streams),
        variant=VARIANT,
        gt=tuple(kinds),
        defines=tuple((k, str(v)) for k, v in defines.items()),
    )
    render_scene(scene, out, settings, progress=False)
    return json.loads((out / "meta.json").read_text())


def test_camera_translation_closed_form(tmp_path, variant):
    """rs_to_gs = u (t_k - c_i), u = f v / Z; line_time = c_i - t_k; depth = Z."""
    meta = _render_gt(
        tmp_path,
        EDGE,
        ("rs_to_gs", "line_time", "depth", "object_id"),
        streams=("gs_sharp",),
        spp=1,
    )
    f = meta["K"][0][0]
    u = f * 10.0 / 2.0  # camera 10 m/s, plane 2 m away; points move right in the image
    lt = _gt(tmp_path, "line_time")
    d = _gt(tmp_path, "rs_to_gs")
    h = lt.shape[0]
    expect = (np.arange(h) - (h - 1) / 2) * meta["timing"]["line_time"]
    np.testing.assert_allclose(lt, np.broadcast_to(expect[:, None], lt.shape), atol=1e-7)
    np.testing.assert_allclose(d[..., 0], -u * lt, atol=2e-3 * u * np.abs(lt).max() + 1e-4)
    np.testing.assert_allclose(d[..., 1], 0, atol=1e-3)
    np.testing.assert_allclose(_gt(tmp_path, "depth"), 2.0, rtol=1e-5)
    assert (_gt(tmp_path, "object_id") == 0).all()


@pytest.mark.parametrize("motion", ["camera", "object", "camera+lens"])
def test_warping_gs_with_rs_to_gs_gives_rs(tmp_path, variant, motion):
    from scipy.ndimage import map_coordinates

    defines = {"edge_angle": 20, "spp": 64}
    if motion == "object":  # camera still, the edge plane moves at 10 m/s
        defines.update(cam_x0=0, cam_x1=0, plane_x0=1, plane_x1=-1)
    if motion == "camera+lens":  # barrel distortion: ground truth goes through the same lens
        defines.update(k1=-0.15, k2=0.02)
    _render_gt(tmp_path, EDGE, ("rs_to_gs",), **defines)
    from rssim.io import read_exr

    rs = read_exr(tmp_path / "rs_sharp" / "00001.exr")[..., 0]
    gs = read_exr(tmp_path / "gs_sharp" / "00001.exr")[..., 0]
    d = _gt(tmp_path, "rs_to_gs")
    assert np.abs(d[..., 0]).max() > 2  # a real distortion to undo
    h, w = rs.shape
    y, x = np.mgrid[:h, :w].astype(float)
    warped = map_coordinates(gs, [y + d[..., 1], x + d[..., 0]], order=1, mode="nearest")
    inner = (slice(4, h - 4), slice(8, w - 8))  # away from the borders
    err = np.abs(warped - rs)[inner].mean()
    unwarped = np.abs(gs - rs)[inner].mean()
    assert err < 0.01 and unwarped > 5 * err, (err, unwarped)


@pytest.mark.slow
def test_flow_is_reprojection_of_depth_and_poses(tmp_path, variant):
    """Static street, moving camera: flow_fwd/bwd from gt/depth, K and meta.json poses alone."""
    cfg = tmp_path / "static.toml"
    cfg.write_text(
        "[render]\nframes = 3\nspp = 1\nmax_depth = 1\n"
        "[objects]\nvehicles = [0, 0]\npedestrians = [0, 0]\ncyclists = [0, 0]\nspinners = [0, 0]\n"
        "[ego]\nmodes = {driving = 1}\n"
    )
    out = tmp_path / "d"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "rssim",
            "generate",
            str(out),
            "--sequences",
            "1",
            "--config",
            str(cfg),
            "--gt",
            "depth,flow_fwd,flow_bwd",
            "--no-progress",
            "--size",
            "64x48",
        ],
        check=True,
        capture_output=True,
        cwd=ROOT,
    )
    seq = next(out.glob("*/rssim/0000"))
    meta = json.loads((seq / "meta.json").read_text())
    K = np.array(meta["K"])
    poses = {f["frame"]: np.array(f["camera_to_world"]) for f in meta["per_frame"]}
    k = 1
    z = _gt(seq, "depth", k)
    h, w = z.shape
    y, x = np.mgrid[:h, :w] + 0.5
    ok = np.isfinite(z)
    assert ok.mean() > 0.3
    cam = np.stack([(x - K[0, 2]) / K[0, 0] * z, (y - K[1, 2]) / K[1, 1] * z, z], -1)[ok]
    world = cam @ poses[k][:3, :3].T + poses[k][:3, 3]
    for kind, other in (("flow_fwd", k + 1), ("flow_bwd", k - 1)):
        w2c = np.linalg.inv(poses[other])
        p = world @ w2c[:3, :3].T + w2c[:3, 3]
        uv = p[:, :2] / p[:, 2:] * K[0, 0] + K[:2, 2]
        flow = _gt(seq, kind, k)[ok]
        expect = uv - np.stack([x[ok], y[ok]], 1)
        assert np.abs(expect).max() > 0.5  # the camera really moves
        np.testing.assert_allclose(flow, expect, atol=2e-3 + 1e-3 * np.abs(expect).max())


def test_object_id_marks_moving_object(tmp_path, variant):
    meta = _render_gt(
        tmp_path,
        ROOT / "scenes" / "analytic" / "edge_obj.xml",
        ("object_id",),
        streams=("gs_sharp",),
        spp=1,
        cam_x0=0,
        cam_x1=0,
        plane_x0=0.3,
        plane_x1=-0.3,
    )
    ids = _gt(tmp_path, "object_id")
    assert ids.dtype == np.uint16
    assert set(np.unique(ids)) <= {0, *meta["gt"]["object_ids"].values()}
    assert (ids > 0).mean() > 0.2


def test_gt_bad_input(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "rssim",
            "render",
            str(EDGE),
            "--out",
            str(tmp_path / "o"),
            "--gt",
            "depth,normals",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 2 and "normals" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_motion_statistics_match_the_fields(variant):
    """meta.json's motion statistics (every 8th pixel): skew = |rs_to_gs| there, and a
    translating camera's blur = u t_e (u = f v / Z)."""
    from rssim.backend.ground_truth import GroundTruth
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    desc = load_scene_description(EDGE, {})
    truth = GroundTruth(Renderer(desc))
    blur, skew = truth.motion_lengths(1)
    d = truth.frame(1, ("rs_to_gs",))["rs_to_gs"]
    np.testing.assert_allclose(skew, np.linalg.norm(d[4::8, 4::8], axis=-1).ravel(), atol=1e-4)
    u = desc.sensor.K[0][0] * 10.0 / 2.0
    assert skew.max() > 1.0  # the camera really moves
    np.testing.assert_allclose(blur, u * desc.sensor.timing.exposure_time, rtol=2e-3)
