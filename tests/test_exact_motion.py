"""Exact moving objects (rssim.backend.object_scenes) and rssim's path integrator.

Parity with Mitsuba's ``path`` on still scenes (and its failure without MIS), a moving
occluder's shadow per RS line against its closed form, the swept bound, the scene split,
the denoiser guides, a moving emitter, and the fallbacks that keep time slices.
"""

import dataclasses

import numpy as np
import pytest

from rssim_testing import ROOT, edge_profile_stats, render

SHADOW = ROOT / "scenes" / "analytic" / "shadow.xml"


# ---- pure description ----------------------------------------------------------------
def test_swept_box_holds_every_pose_of_a_turning_growing_object():
    import trimesh.transformations as tf

    from rssim.description.motion import Track, compose

    q = [tf.quaternion_about_axis(a, [0.3, 1, 0.2]) for a in (0.0, 1.2, 2.9)]
    mats = [
        compose(np.array(t), qq, np.diag(s))
        for t, qq, s in zip(
            ([0, 0, 5], [1, 0.5, 6], [3, 0, 4]), q, ([1, 1, 1], [1.5, 1, 1], [2, 1, 0.5])
        )
    ]
    track = Track(np.array([0.0, 0.1, 0.3]), np.array(mats))
    corners = np.array([[x, y, z] for x in (-1, 2) for y in (-0.5, 0.5) for z in (0, 3)], float)
    lo, hi = track.swept_box(corners, 0.02, 0.25)
    rng = np.random.default_rng(0)
    inside = corners.min(0) + rng.random((200, 3)) * np.ptp(corners, 0)  # points of the hull
    worst_lo, worst_hi = np.full(3, np.inf), np.full(3, -np.inf)
    for t in np.linspace(0.02, 0.25, 2001):
        m = track.matrix_at(t)
        pts = np.vstack([corners, inside]) @ m[:3, :3].T + m[:3, 3]
        assert np.all(pts >= lo - 1e-9) and np.all(pts <= hi + 1e-9), t
        worst_lo, worst_hi = np.minimum(worst_lo, pts.min(0)), np.maximum(worst_hi, pts.max(0))
    # conservative, not loose: within 10 % of the box dense sampling sees (a fast turn here)
    assert np.all((worst_lo - lo) < 0.1 * (worst_hi - worst_lo))
    assert np.all((hi - worst_hi) < 0.1 * (worst_hi - worst_lo))


def test_scene_split_keeps_what_each_part_refers_to():
    from rssim.description.scene import load_scene_description
    from rssim.description.scene_split import object_groups, object_xml, static_xml

    desc = load_scene_description(ROOT / "scenes" / "demo_street" / "demo_street.xml")
    groups = object_groups(desc)
    assert sorted(map(tuple, groups)) == [
        ("crossing_body", "crossing_wheels"),
        ("oncoming_body", "oncoming_wheels"),
    ]
    still = static_xml(desc)
    assert "crossing_body" not in still and "<sensor" in still and "<emitter" in still
    part = object_xml(desc, groups[0])
    assert "crossing_wheels" in part and "oncoming" not in part
    assert "<sensor" not in part and "<emitter" not in part and "<integrator" not in part


# ---- parity with Mitsuba's path on still scenes ---------------------------------------
def _still(path, **defines):
    from rssim.description.scene import load_scene_description

    desc = load_scene_description(path, {k: str(v) for k, v in defines.items()})
    return dataclasses.replace(desc, objects={})


def _z(a, b):
    """Per-channel mean difference of two independent renders in standard errors."""
    d = (np.asarray(a, np.float64) - b).reshape(-1, 3)
    return d.mean(0) / (d.std(0) / np.sqrt(len(d)))


@pytest.mark.parametrize(
    "scene, size, spp",
    [
        (ROOT / "scenes" / "demo_street" / "demo_street.xml", (64, 48), 16),
        (ROOT / "scenes" / "example_annotated.xml", (48, 36), 16),
    ],
)
def test_forced_rssim_integrator_matches_mitsuba_path(variant, scene, size, spp):
    from rssim.backend.renderer import Renderer

    desc = _still(scene, width=size[0], height=size[1])
    theirs = Renderer(desc)
    assert theirs.method == "still"  # Mitsuba's own path renders still scenes
    ours = Renderer(desc, object_motion="exact")
    assert ours.method == "exact"
    a = theirs.render("rs_blur", 1, spp, 1).image
    b = ours.render("rs_blur", 1, spp, 2).image
    assert np.all(np.abs(_z(a, b)) < 3), _z(a, b)
    # the check has teeth: emitter samples weighted 1 (no MIS) count light twice
    ours.tracer.mis = False
    c = ours.render("rs_blur", 1, spp, 2).image
    assert np.any(np.abs(_z(a, c)) > 3), _z(a, c)


def test_rssim_integrator_honours_path_parameters(variant):
    """max_depth 1 leaves only directly seen emitters; hide_emitters removes them."""
    from rssim.backend.renderer import Renderer

    desc = _still(ROOT / "scenes" / "example_annotated.xml", width=32, height=24)
    depth1 = dataclasses.replace(desc, integrator=dataclasses.replace(desc.integrator, max_depth=1))
    img = Renderer(depth1, object_motion="exact").render("gs_sharp", 0, 4, 0).image
    share = img / np.array([0.5, 0.55, 0.6])  # only the constant sky, in each pixel's share
    assert np.allclose(share, share[..., :1], atol=1e-5) and share.max() == pytest.approx(1.0)
    hidden = dataclasses.replace(
        depth1, integrator=dataclasses.replace(depth1.integrator, hide_emitters=True)
    )
    res = Renderer(hidden, object_motion="exact").render("gs_sharp", 0, 4, 0)
    # the same samples (same seed): the sky's share is now transparent (Mitsuba's alpha)
    assert np.all(res.image == 0) and np.allclose(res.alpha, 1 - share[..., 0], atol=1e-6)


def test_russian_roulette_from_the_first_bounce_is_unbiased(variant):
    """rr_depth 1 (paths stop at random, survivors reweighted) has the mean of no
    roulette at all; the check has teeth: cutting the same paths (max_depth 2) is darker."""
    from rssim.backend.renderer import Renderer

    desc = _still(ROOT / "scenes" / "demo_street" / "demo_street.xml", width=48, height=36)

    def render(seed, **integrator):
        d = dataclasses.replace(desc, integrator=dataclasses.replace(desc.integrator, **integrator))
        return Renderer(d, object_motion="exact").render("gs_sharp", 0, 8, seed).image

    full = render(1, rr_depth=100)
    assert np.all(np.abs(_z(full, render(2, rr_depth=1))) < 3)
    assert np.all(_z(full, render(2, max_depth=2)) > 3)


def test_rssim_guides_match_mitsuba_aov(variant):
    """The denoiser's albedo and normal guides: the first hit's, as Mitsuba's aov gives them."""
    from rssim.backend.renderer import Renderer

    desc = _still(ROOT / "scenes" / "example_annotated.xml", width=48, height=36)
    mitsuba = Renderer(desc, aovs=True)
    theirs, again = mitsuba.render("gs_sharp", 0, 8, 1), mitsuba.render("gs_sharp", 0, 8, 3)
    ours = Renderer(desc, aovs=True, object_motion="exact").render("gs_sharp", 0, 8, 2)
    for name in ("albedo", "normal"):
        a, b, noise = getattr(theirs, name), getattr(ours, name), getattr(again, name)
        # pixels differ by where their samples land; by no more than between two seeds
        assert np.abs(a - b).mean() < 1.3 * np.abs(a - noise).mean(), name
        assert np.abs(a.mean((0, 1)) - b.mean((0, 1))).max() < 0.01 and np.abs(a).mean() > 0.05, (
            name
        )


# ---- moving objects in one pass --------------------------------------------------------
def test_moving_shadow_edge_sits_at_its_closed_form_per_line(variant, tmp_path):
    """Only shadow rays carry the occluder's motion: per RS line, at that line's time."""
    import json

    from rssim.description.camera import intrinsics

    img = render(tmp_path, SHADOW, ["rs_sharp"], frame=1)
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["pose_sampling"]["object_motion"] == "exact"
    assert meta["pose_sampling"]["passes"]["rs_sharp"] == [1]
    pos, _ = edge_profile_stats(img["rs_sharp"])
    f = intrinsics(65.2, "x", 128, 96)[0, 0]
    centre = 1 / 15 + (np.arange(96) - 47.5) * 4e-4  # line times of frame 1
    edge = -1 + 2 * centre / 0.2 - 1.0 * 0.5  # occluder edge minus light slope x gap
    expected = 64 - f * edge / 2
    assert np.polyfit(np.arange(96), pos, 1)[0] == pytest.approx(-f * 10 / 2 * 4e-4, rel=0.01)
    err = np.abs(pos - expected)
    assert err.mean() < 0.1 and err.max() < 0.35, (err.mean(), err.max())


def test_exact_and_sliced_objects_agree(variant):
    """The two methods render the same moving scene alike (slices within their bound)."""
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    desc = load_scene_description(
        ROOT / "scenes" / "example_annotated.xml", {"width": "48", "height": "36"}
    )
    exact, sliced = Renderer(desc), Renderer(desc, object_motion="slices")
    assert (exact.method, sliced.method) == ("exact", "slices")
    a, b = exact.render("rs_blur", 1, 16, 1), sliced.render("rs_blur", 1, 16, 2)
    assert (a.passes, a.object_error_px) == (1, 0.0) and b.passes > 1
    assert np.all(np.abs(_z(a.image, b.image)) < 3.5), _z(a.image, b.image)


def test_a_non_path_integrator_falls_back_to_slices_with_a_warning(variant):
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description
    from rssim.errors import WarningLog

    desc = load_scene_description(
        ROOT / "scenes" / "example_annotated.xml", {"width": "32", "height": "24"}
    )
    direct = dataclasses.replace(
        desc, integrator=dataclasses.replace(desc.integrator, type="direct")
    )
    with WarningLog(echo=False) as log:
        r = Renderer(direct, object_motion="exact")
        res = r.render("rs_blur", 1, 2, 0)
    assert r.method == "slices" and res.passes > 1 and np.isfinite(res.image).all()
    assert (
        len(log.lines) == 1
        and "not a path integrator" in log.lines[0]
        and "time slices" in log.lines[0]
    )


def test_a_moving_emitter_renders_with_guides_and_hidden_emitters(variant):
    """edge_obj.xml's moving plane is an area light: seen exactly, with its guides (albedo 0,
    normal towards the camera); hidden, it leaves nothing.  (drjit once emitted such a
    shape's callable twice in one kernel and aborted the process.)"""
    from rssim.backend.renderer import Renderer
    from rssim.description.scene import load_scene_description

    desc = load_scene_description(
        ROOT / "scenes" / "analytic" / "edge_obj.xml",
        {
            "width": "32",
            "height": "24",
            "cam_x0": "0",
            "cam_x1": "0",
            "plane_x0": "0.3",
            "plane_x1": "-0.3",
        },
    )
    r = Renderer(desc, aovs=True)
    assert r.method == "exact"
    res = r.render("rs_blur", 1, 2, 0)
    assert res.image.max() == pytest.approx(1.0) and res.image.min() == 0.0  # the edge, 0 | 1
    assert np.all(res.albedo == 0) and np.allclose(res.normal, [0, 0, -1], atol=1e-6)
    hidden = dataclasses.replace(
        desc, integrator=dataclasses.replace(desc.integrator, hide_emitters=True)
    )
    res = Renderer(hidden, aovs=True).render("rs_blur", 1, 2, 0)
    assert np.all(res.image == 0) and np.all(res.alpha == 0)
