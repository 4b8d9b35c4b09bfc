"""Jointed movers of the procedural street (#25): swinging limbs and rolling wheels, each
a rigid part on a keyframe track of its own, tested on the tracks the renderer reads."""

from __future__ import annotations

import dataclasses

import numpy as np

from rssim_testing import ROOT

TINY = ROOT / "tests" / "data" / "tiny_generate.toml"


def _street(
    tmp_path,
    seed: int,
    frames: int = 3,
    articulated: bool = True,
    scenery=None,
    merge_static: bool = True,
    **objects,
):
    """The tiny config's street (``frames`` long) with ``objects`` counts and ``scenery``
    settings, written and read back as `rssim render` reads it: (description, summary).
    ``merge_static`` False: each static part its own asset (`batching.StaticBatch`)."""
    from rssim.dataset.config import load_config
    from rssim.dataset.procedural.street import build_street, write_street
    from rssim.description.scene import load_scene_description

    cfg = load_config(TINY)
    counts = {k: (float(v), float(v)) for k, v in objects.items()}
    cfg = dataclasses.replace(
        cfg,
        objects=dataclasses.replace(cfg.objects, articulated=articulated, **counts),
        scenery=dataclasses.replace(cfg.scenery, **(scenery or {})),
        render=dataclasses.replace(cfg.render, frames=frames),
    )
    scene = build_street(cfg, seed, merge_static)
    return load_scene_description(write_street(scene, tmp_path / str(seed)), {}), scene.summary


def _joint(desc, body: str, part: str, t: float) -> np.ndarray:
    """The part's pose in its body's frame at time t (4x4)."""
    return np.linalg.inv(desc.objects[body].matrix_at(t)) @ desc.objects[part].matrix_at(t)


def test_limbs_swing_about_hip_and_shoulder_against_each_other(tmp_path):
    """A walker's four limbs keep their joints on the body at every time, swing about the
    lateral axis only, legs in opposite senses and each arm against its leg."""
    # 40 frames at 15 fps: a full stride at the slowest walk (1.5 m at 0.6 m/s)
    desc, summary = _street(tmp_path, 3, 40, pedestrians=3, vehicles=0, cyclists=0, spinners=0)
    walkers = [p["id"] for p in summary["pedestrians"]]
    assert walkers
    oid = walkers[0]
    # jacket, skin, trousers, hair, then the limbs
    body, limbs = f"{oid}_0", [f"{oid}_{k}" for k in range(4, 8)]
    assert all(k in desc.objects for k in limbs)
    t0, t1 = desc.objects[body].span
    angles = []
    for t in np.linspace(t0, t1, 61):
        row = []
        for limb in limbs:
            m = _joint(desc, body, limb, t)
            r = m[:3, :3]
            assert np.allclose(
                r[:, 0], [1, 0, 0], atol=1e-4
            )  # a turn about x alone (XML keeps 6 digits)
            row.append(np.arctan2(r[2, 1], r[1, 1]))
        # the joint rides with the body: the skin (head) and the limbs' pivots do not drift
        np.testing.assert_allclose(_joint(desc, body, f"{oid}_1", t), np.eye(4), atol=1e-4)
        angles.append(row)
    a = np.array(angles)  # (times, [left leg, left arm, right leg, right arm])
    assert np.ptp(a[:, 0]) > np.radians(15)  # it swings both ways, at least 8.5 deg
    np.testing.assert_allclose(a[:, 0], -a[:, 2], atol=1e-4)  # legs opposite
    np.testing.assert_allclose(a[:, 1], -a[:, 0], atol=1e-4)  # an arm against its leg


def test_wheels_roll_without_slipping(tmp_path):
    """A cyclist's wheels turn by distance / radius: the rim point touching the road is at
    rest (its velocity under 2 % of the cyclist's), the hub moves with the bicycle."""
    desc, summary = _street(tmp_path, 5, 3, cyclists=2, vehicles=0, pedestrians=0, spinners=0)
    riders = summary["cyclists"]
    assert riders
    oid, speed = riders[0]["id"], riders[0]["speed_mps"]
    frame = desc.objects[f"{oid}_0"]
    for wheel in (f"{oid}_3", f"{oid}_4"):  # after the frame, the rider and the head
        track = desc.objects[wheel]
        t0, t1 = track.span
        for t in np.linspace(t0 + 0.01, t1 - 0.01, 7):
            m = track.matrix_at(t)
            hub = m[:3, 3]
            radius = hub[1]  # the hub stands a radius above the road (y = 0)
            assert 0.3 < radius < 0.4
            contact = np.linalg.inv(m) @ np.append(hub - [0, radius, 0], 1)  # in the wheel
            h = 1e-3
            v = (track.matrix_at(t + h) @ contact - track.matrix_at(t - h) @ contact)[:3] / (2 * h)
            assert np.linalg.norm(v) < 0.02 * speed, (wheel, t, v)
            hub_velocity = (track.matrix_at(t + h)[:3, 3] - track.matrix_at(t - h)[:3, 3]) / (2 * h)
            body_velocity = (frame.matrix_at(t + h)[:3, 3] - frame.matrix_at(t - h)[:3, 3]) / (
                2 * h
            )
            np.testing.assert_allclose(np.linalg.norm(hub_velocity), speed, rtol=0.02)
            np.testing.assert_allclose(np.linalg.norm(body_velocity), speed, rtol=0.02)


def test_without_articulation_each_walker_and_cyclist_is_one_object(tmp_path):
    """The default: limbs and wheels are posed once and merged into their body's parts,
    so the exact renderer sees the same shapes and one object per walker and per cyclist
    (what keeps the cost); the articulated draw of the same street adds the parts on
    tracks of their own and changes nothing else."""
    from rssim.description.scene_split import object_groups

    kw = dict(pedestrians=2, cyclists=2, vehicles=0, spinners=0)
    still, summary = _street(tmp_path / "still", 4, articulated=False, **kw)
    moving, again = _street(tmp_path / "moving", 4, articulated=True, **kw)
    assert summary == again
    owners = [p["id"] for p in summary["pedestrians"] + summary["cyclists"]]
    assert owners
    groups = object_groups(still)
    for oid in owners:
        walker = oid.startswith("pedestrian")
        # jacket, skin, trousers, hair; frame, rider and head
        body = [f"{oid}_{k}" for k in range(4 if walker else 3)]
        assert sorted(k for k in still.objects if k.startswith(f"{oid}_")) == body
        assert body in groups
        extra = 4 if walker else 2
        assert len([k for k in moving.objects if k.startswith(f"{oid}_")]) == len(body) + extra
        np.testing.assert_array_equal(
            still.objects[body[1]].matrices, moving.objects[body[1]].matrices
        )


def _tilt(m: np.ndarray) -> float:
    """A rotation's angle (rad) between its image of +y and +y: how far a crown leans."""
    return float(np.arccos(np.clip(m[1, 1], -1, 1)))


def test_crowns_sway_about_their_base_in_the_wind(tmp_path):
    """In a wind each tree's branches and leaves are one rigid object (one track for both
    parts) turning about the crown's base: the base stays put, the lean stays within the
    drawn amplitude (at most 1.2 x 4/3 of the street's), swings both ways over a sway
    period and is never a turn about the vertical; the trunk below stands still."""
    from rssim.description.scene_split import object_groups

    everyone = dict(trees=(6.0, 6.0), swaying_trees=6)
    desc, summary = _street(
        tmp_path, 3, 30, scenery=everyone, pedestrians=0, vehicles=0, cyclists=0, spinners=0
    )
    amplitude = np.radians(summary["wind"]["sway_deg"])
    assert amplitude > 0
    crowns = [g for g in object_groups(desc) if g[0].startswith("tree")]
    assert len(crowns) == summary["wind"]["swaying_trees"] >= 2
    assert all(len(g) == 2 for g in crowns)
    for wood, _ in crowns:
        track = desc.objects[wood]
        base = track.matrices[0][:3, 3]
        t0, t1 = track.span
        tilts, leans = [], []
        for t in np.linspace(t0, t1, 41):
            m = track.matrix_at(t)
            np.testing.assert_allclose(m[:3, 3], base, atol=1e-6)  # the base does not move
            np.testing.assert_allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-5)
            tilts.append(_tilt(m))
            leans.append(m[:3, 1])  # where the crown's up axis points
        assert max(tilts) <= amplitude * 1.2 * (1 + 1 / 3) + 1e-4
        assert max(tilts) > 0.2 * amplitude
        lean = np.array(leans)[:, [0, 2]]
        assert np.ptp(lean, axis=0).max() > 0.3 * amplitude  # it moves, not only leans
    statics = [k for k in desc.objects if k.startswith("tree") and k.endswith("_trunk")]
    assert not statics


def test_only_the_nearest_trees_ahead_sway(tmp_path):
    """``swaying_trees`` 1: one crown moves, the one nearest the camera of those ahead of
    it at the sequence's middle; every other tree is static."""
    desc, summary = _street(
        tmp_path,
        3,
        scenery=dict(trees=(8.0, 8.0), swaying_trees=1),
        merge_static=False,  # each tree's wood its own asset
        pedestrians=0,
        vehicles=0,
        cyclists=0,
        spinners=0,
    )
    import trimesh

    crowns = sorted({k.split("_")[0] for k in desc.objects if k.startswith("tree")})
    assert len(crowns) == summary["wind"]["swaying_trees"] == 1
    cam_track = desc.sensor.camera
    cam = cam_track.matrix_at(sum(cam_track.span) / 2)[:3, 3]
    feet = {}  # each tree's foot (x, z): the mean of its trunk's ground vertices
    for f in sorted((tmp_path / "3" / "assets").glob("tree_*_*.obj")):
        if f.stem.endswith(("_wood", "_trunk")) and f.stem.split("_")[1] not in feet:
            v = trimesh.load(f, process=False).vertices
            if f.stem.endswith("_wood") and f"tree{f.stem.split('_')[1]}_0" in desc.objects:
                continue  # the swaying crown's wood, in its own frame
            feet[f.stem.split("_")[1]] = v[v[:, 1] < 1e-6][:, [0, 2]].mean(0)
    ahead = {i: np.hypot(*(p - cam[[0, 2]])) for i, p in feet.items() if p[1] > cam[2]}
    assert len(feet) >= 2 and ahead
    assert crowns == [f"tree{min(ahead, key=ahead.get)}"]


def test_a_calm_street_has_static_trees_and_the_same_everything_else(tmp_path):
    """wind_sway [0, 0] with swaying_trees 2: no tree moves (static crowns), and the wind's
    own random stream leaves every other draw alone: the same movers on the same tracks."""
    import dataclasses as dc

    from rssim.dataset.config import load_config
    from rssim.dataset.procedural.street import build_street

    cfg = load_config(TINY)
    cfg = dc.replace(cfg, scenery=dc.replace(cfg.scenery, swaying_trees=2))
    calm_cfg = dc.replace(cfg, scenery=dc.replace(cfg.scenery, wind_sway=(0.0, 0.0)))
    windy, calm = build_street(cfg, 11, False), build_street(calm_cfg, 11, False)
    assert windy.summary["wind"]["sway_deg"] > 0 and calm.summary["wind"]["sway_deg"] == 0
    assert {k: v for k, v in windy.summary.items() if k != "wind"} == {
        k: v for k, v in calm.summary.items() if k != "wind"
    }
    assert 'id="tree' in windy.xml and 'id="tree' not in calm.xml
    assert 'id="tree' not in build_street(load_config(TINY), 11).xml  # the default: none sway
    trees = lambda xml: [s for s in xml.split("<shape") if "tree" not in s]  # noqa: E731
    assert trees(windy.xml) == trees(calm.xml)


def test_wind_settings_are_checked(tmp_path):
    import pytest

    from rssim.dataset.config import config_from_dict
    from rssim.errors import RssimError

    with pytest.raises(RssimError, match="wind_sway"):
        config_from_dict({"scenery": {"wind_sway": [0, 30]}})
    with pytest.raises(RssimError, match="sway_frequency"):
        config_from_dict({"scenery": {"sway_frequency": [0, 1]}})


def test_twigs_fork_thinner_and_shorter_from_each_tip():
    """`twigs`: every branch but the first starts at another's end, 2-3 from each tip;
    each is 0.6x as thick and 0.55-0.7x as long as its parent, turned 20-45 degrees off
    it before the slight upward lean (so 10-55 after it), down to no thinner than 6 mm."""
    from rssim.dataset.procedural.meshes import twigs

    segs = twigs(np.random.default_rng(2), [0.0, 4.0, 0.0], [0.5, 5.5, 0.2], 0.08)
    assert 40 < len(segs) < 400
    children: dict[int, int] = {}
    for a, b, r in segs[1:]:
        parents = [j for j, s in enumerate(segs) if np.array_equal(s[1], a)]
        assert len(parents) == 1
        j = parents[0]
        children[j] = children.get(j, 0) + 1
        pa, pb, pr = segs[j]
        assert np.isclose(r, 0.6 * pr) and r >= 0.006
        ratio = np.linalg.norm(b - a) / np.linalg.norm(pb - pa)
        assert 0.55 - 1e-9 <= ratio <= 0.7 + 1e-9
        cos = np.dot(b - a, pb - pa) / np.linalg.norm(b - a) / np.linalg.norm(pb - pa)
        assert 10 <= np.degrees(np.arccos(np.clip(cos, -1, 1))) <= 55
    assert set(children.values()) <= {2, 3}
    assert np.isclose(min(r for *_, r in segs), 0.08 * 0.6**4)  # four levels deep
    thin = twigs(np.random.default_rng(2), [0.0, 4.0, 0.0], [0.5, 5.5, 0.2], 0.02)
    assert 0.006 <= min(r for *_, r in thin) < 0.01  # cut at 6 mm, before four levels


def test_a_leafless_street_has_twigs_and_no_leaves_and_the_same_layout(tmp_path):
    """leafless_probability 1: no leaf cards, each tree's wood many times its leafy
    branches, and the season's own stream leaves every other draw of the street alone."""
    import dataclasses as dc

    from rssim.dataset.config import load_config
    from rssim.dataset.procedural.street import build_street

    cfg = load_config(TINY)
    cfg = dc.replace(cfg, scenery=dc.replace(cfg.scenery, trees=(3.0, 3.0)))
    bare_cfg = dc.replace(cfg, scenery=dc.replace(cfg.scenery, leafless_probability=1.0))
    leafy_cfg = dc.replace(cfg, scenery=dc.replace(cfg.scenery, leafless_probability=0.0))
    bare, leafy = build_street(bare_cfg, 4, False), build_street(leafy_cfg, 4, False)
    assert bare.summary.pop("leafless_trees") and not leafy.summary.pop("leafless_trees")
    assert bare.summary == leafy.summary
    assert not any(a.name.endswith("_leaves.obj") for a in bare.assets)
    wood = {a.name: len(a.data.faces) for a in bare.assets if a.name.endswith("_wood.obj")}
    leafy_wood = {a.name: len(a.data.faces) for a in leafy.assets if a.name.endswith("_wood.obj")}
    assert wood and wood.keys() == leafy_wood.keys()
    assert all(wood[k] > 8 * leafy_wood[k] for k in wood)
    others = lambda xml: [s for s in xml.split("<shape") if "tree_" not in s]  # noqa: E731
    assert others(bare.xml) == others(leafy.xml)


def test_a_walker_stands_upright_in_one_piece():
    """The walker's parts at mid-stride: the torso taller than wide and wider than deep
    (trimesh's capsules lie along z: an unturned one was a ball seen from behind), the
    arms and legs touching it, the head on the neck, the whole 1.55-1.9 m tall."""
    import trimesh
    from scipy.spatial import cKDTree

    from rssim.dataset.procedural.meshes import merge, pedestrian

    for seed in range(4):
        parts, limbs, dims = pedestrian(np.random.default_rng(seed))
        extent = parts["jacket"].extents
        assert extent[1] > extent[0] > extent[2]
        assert parts["trousers"].extents[1] > 0.2
        posed = [limb.mesh.copy().apply_transform(limb.joint(0.0)) for limb in limbs]
        body = merge([parts["jacket"], parts["trousers"]])
        near = cKDTree(trimesh.sample.sample_surface(body, 40000, seed=seed)[0])
        for limb in posed:
            gap = near.query(limb.vertices)[0].min()
            assert gap < 0.015, gap  # a vertex within 1.5 cm of the body's surface
        head = parts["skin"]
        assert head.bounds[0][1] <= parts["jacket"].bounds[1][1] + 1e-6  # the neck meets it
        everything = merge([*parts.values(), *posed])
        np.testing.assert_allclose(everything.bounds[1][1], dims["height"], rtol=0.06)
