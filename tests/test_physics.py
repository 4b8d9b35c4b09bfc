"""Closed-form checks of the renderer on the analytic edge scene (scenes/analytic/edge.xml).

A fronto-parallel emissive edge at depth Z seen directly; camera or plane moving at v:
image speed u = f v / Z, RS skew u * t_r px per line, blur ramp u * t_e px.
"""

import numpy as np
import pytest

from rssim_testing import EDGE, edge_profile_stats, ramp_length, render

V, Z, T_R, T_E = 10.0, 2.0, 4e-4, 0.016  # edge.xml defaults: +-1 m over 0.2 s


def focal(width=128, fov=65.2):
    from rssim.description.camera import intrinsics

    return intrinsics(fov, "x", width, 96)[0, 0]


def fit_slope(pos):
    i = np.arange(len(pos))
    return np.polyfit(i, pos, 1)


@pytest.fixture(scope="module")
def camera_pan(variant, tmp_path_factory):
    out = tmp_path_factory.mktemp("pan")
    return render(out, EDGE, ["rs_blur", "gs_sharp", "gs_blur"], frame=1)


def test_camera_pan_skew_per_line(camera_pan):
    u = focal() * V / Z
    pos, _ = edge_profile_stats(camera_pan["rs_blur"])
    slope, _ = fit_slope(pos)
    assert slope == pytest.approx(u * T_R, rel=0.01)  # camera +x: scene moves right


def test_camera_pan_blur_ramp(camera_pan):
    u = focal() * V / Z
    for stream in ("rs_blur", "gs_blur"):
        _, var = edge_profile_stats(camera_pan[stream])
        assert abs(ramp_length(var) - u * T_E) < 0.3, stream


def test_gs_sharp_has_no_skew_and_short_blur(camera_pan):
    u = focal() * V / Z
    pos, var = edge_profile_stats(camera_pan["gs_sharp"])
    assert abs(fit_slope(pos)[0]) < 0.002
    assert abs(ramp_length(var) - u * 0.002) < 0.3


def test_rs_middle_line_lines_up_with_gs(camera_pan):
    rs, _ = edge_profile_stats(camera_pan["rs_blur"])
    gs, _ = edge_profile_stats(camera_pan["gs_sharp"])
    slope, icpt = fit_slope(rs)
    middle = slope * (len(rs) - 1) / 2 + icpt  # line (M-1)/2 is centred at t_k
    assert middle == pytest.approx(gs.mean(), abs=0.1)


def test_moving_object_static_camera(variant, tmp_path):
    u = focal() * V / Z
    img = render(
        tmp_path, EDGE, ["rs_blur", "gs_blur"], frame=1, cam_x0=0, cam_x1=0, plane_x0=-1, plane_x1=1
    )
    pos, var = edge_profile_stats(img["rs_blur"])
    assert fit_slope(pos)[0] == pytest.approx(-u * T_R, rel=0.01)  # object +x: moves left
    assert abs(ramp_length(var) - u * T_E) < 0.3
    _, var = edge_profile_stats(img["gs_blur"])
    assert abs(ramp_length(var) - u * T_E) < 0.3
    import json

    meta = json.loads((tmp_path / "meta.json").read_text())
    # one pass, no object error: the emissive plane is met at each ray's own time
    assert meta["pose_sampling"]["object_motion"] == "exact"
    assert meta["pose_sampling"]["passes"]["rs_blur"] == [1]
    assert meta["pose_sampling"]["object_error_px"]["rs_blur"] == [0.0]


def test_bottom_to_top_flips_skew(variant, tmp_path):
    u = focal() * V / Z
    img = render(tmp_path, EDGE, ["rs_blur"], frame=1, direction="bottom_to_top")
    pos, _ = edge_profile_stats(img["rs_blur"])
    assert fit_slope(pos)[0] == pytest.approx(-u * T_R, rel=0.01)


def test_left_to_right_skews_columns(variant, tmp_path):
    # camera moves up (+y) past a horizontal edge; lines are columns
    u = focal() * V / Z
    t_r = 3e-4  # 128 columns * 3e-4 s fits in the frame period
    img = render(
        tmp_path,
        EDGE,
        ["rs_blur", "gs_sharp"],
        frame=1,
        direction="left_to_right",
        line_time=t_r,
        edge_angle=90,
        cam_x0=0,
        cam_x1=0,
        cam_y0=-1,
        cam_y1=1,
    )
    pos, var = edge_profile_stats(img["rs_blur"], axis=0)
    assert fit_slope(pos)[0] == pytest.approx(u * t_r, rel=0.01)  # scene moves down
    assert abs(ramp_length(var) - u * T_E) < 0.3
    gs, _ = edge_profile_stats(img["gs_sharp"], axis=0)
    assert abs(fit_slope(gs)[0]) < 0.002


def test_moving_mesh_object(variant, tmp_path):
    """The same closed forms when the object moves through vertex updates (an OBJ)."""
    from rssim_testing import ROOT

    u = focal() * V / Z
    img = render(
        tmp_path,
        ROOT / "scenes/analytic/edge_obj.xml",
        ["rs_blur"],
        frame=1,
        cam_x0=0,
        cam_x1=0,
        plane_x0=-1,
        plane_x1=1,
    )
    pos, var = edge_profile_stats(img["rs_blur"])
    assert fit_slope(pos)[0] == pytest.approx(-u * T_R, rel=0.01)
    assert abs(ramp_length(var) - u * T_E) < 0.3


def blade_angles(img, cx, cy, min_radius=8):
    """Per row crossing the blade: (row, image angle atan2(dy, dx) of the row's centroid)."""
    a = img[..., 0].astype(np.float64)
    x = np.arange(a.shape[1]) + 0.5
    rows, phis = [], []
    for y in range(a.shape[0]):
        mass = a[y].sum()
        if mass < 0.5:
            continue
        xc = (a[y] * x).sum() / mass
        dy, dx = y + 0.5 - cy, xc - cx
        if np.hypot(dx, dy) < min_radius:
            continue
        rows.append(y)
        phis.append(np.arctan2(dy, dx))
    return np.array(rows), np.unwrap(np.array(phis))


def test_spinning_blade_follows_the_propeller_closed_form(variant, tmp_path):
    """Rotation about the optical axis: the blade angle advances w * t_r per line."""
    from rssim_testing import ROOT

    w = np.radians(72 / 0.2)  # rad/s
    img = render(
        tmp_path, ROOT / "scenes/analytic/blade.xml", ["rs_sharp", "gs_sharp"], frame=1, spp=64
    )
    rows, phi = blade_angles(img["rs_sharp"], 64, 48)
    assert len(rows) > 25
    slope, icpt = np.polyfit(rows, phi, 1)
    assert slope == pytest.approx(w * T_R, rel=0.02)
    grows, gphi = blade_angles(img["gs_sharp"], 64, 48)
    # no time along the lines: only the centroid estimator's small geometric bias remains
    assert abs(np.polyfit(grows, gphi, 1)[0]) < 0.05 * w * T_R
    alpha_k = np.radians(60) + w / 15  # angle at t_k of frame 1
    middle = slope * 47.5 + icpt  # line (M-1)/2 is centred at t_k
    assert np.degrees(abs(np.angle(np.exp(1j * (middle - (alpha_k - np.pi)))))) < 0.5


def test_film_crop_counts_lines_on_the_full_film(variant, tmp_path):
    """A crop renders the same rows as the full film: line times follow full-film rows."""
    text = EDGE.read_text().replace(
        '<rfilter type="box"/>',
        '<rfilter type="box"/>\n'
        '      <integer name="crop_offset_y" value="40"/>\n'
        '      <integer name="crop_height" value="32"/>',
    )
    scene = tmp_path / "edge_crop.xml"
    scene.write_text(text)
    (tmp_path / "edge.png").write_bytes((EDGE.parent / "edge.png").read_bytes())
    full = render(tmp_path / "full", EDGE, ["rs_blur"], frame=1)["rs_blur"]
    crop = render(tmp_path / "crop", scene, ["rs_blur"], frame=1)["rs_blur"]
    assert crop.shape == (32, 128, 3)
    pf, _ = edge_profile_stats(full[40:72])
    pc, _ = edge_profile_stats(crop)
    assert np.abs(pf - pc).mean() < 0.1  # a crop-relative line count would shift by 40*0.2 px


def test_every_shipped_scene_checks(variant, tmp_path):
    from rssim.commands.check import check_scene
    from rssim_testing import ROOT

    scenes = sorted((ROOT / "scenes").rglob("*.xml"))
    assert len(scenes) >= 7
    for s in scenes:
        report = check_scene(s, tmp_path / f"{s.stem}.png")
        assert "frame period" in report


def test_multijitter_is_unbiased_and_beats_independent_samples(variant):
    """A still, slanted edge (16 spp): stratifying each pixel's samples keeps the edge
    pixels' mean (within 4 standard errors) and cuts their error."""
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    def image(sampler, spp, seed):
        desc = load_scene_description(
            EDGE, {"width": "64", "height": "48", "cam_x0": "0", "cam_x1": "0", "edge_angle": "30"}
        )
        desc.sensor.sampler = sampler
        return Renderer(desc).render("rs_blur", 1, spp, seed).image[..., 0].astype(np.float64)

    ref = image("independent", 1024, 99)
    ramp = (ref > 0.02) & (ref < 0.98)
    assert ramp.sum() > 40
    err = {}
    for sampler in ("independent", "multijitter"):
        img = image(sampler, 16, 1)
        se = np.sqrt(np.mean(img[ramp] * (1 - img[ramp])) / 16 / ramp.sum())
        assert abs(img[ramp].mean() - ref[ramp].mean()) < 4 * se
        err[sampler] = np.sqrt(np.mean((img - ref)[ramp] ** 2))
    assert err["multijitter"] < 0.7 * err["independent"], err
