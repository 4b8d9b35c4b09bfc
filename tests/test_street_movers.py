"""Jointed movers of the procedural street (#25): swinging limbs and rolling wheels, each
a rigid part on a keyframe track of its own, tested on the tracks the renderer reads."""

from __future__ import annotations

import dataclasses

import numpy as np

from rssim_testing import ROOT

TINY = ROOT / "tests" / "data" / "tiny_generate.toml"


def _street(tmp_path, seed: int, frames: int = 3, articulated: bool = True, **objects):
    """The tiny config's street (``frames`` long) with ``objects`` counts, written and
    read back as `rssim render` reads it: (description, summary)."""
    from rssim.dataset.procedural.config import load_config
    from rssim.dataset.procedural.street import build_street, write_street
    from rssim.description.scene import load_scene_description

    cfg = load_config(TINY)
    counts = {k: (float(v), float(v)) for k, v in objects.items()}
    cfg = dataclasses.replace(
        cfg,
        objects=dataclasses.replace(cfg.objects, articulated=articulated, **counts),
        render=dataclasses.replace(cfg.render, frames=frames),
    )
    scene = build_street(cfg, seed)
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
    body, limbs = f"{oid}_0", [f"{oid}_{k}" for k in range(2, 6)]  # clothes, skin, then limbs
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
    for wheel in (f"{oid}_2", f"{oid}_3"):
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
        body = [f"{oid}_0", f"{oid}_1"]  # clothes and skin, frame and rider
        assert sorted(k for k in still.objects if k.startswith(f"{oid}_")) == body
        assert body in groups
        extra = 4 if oid.startswith("pedestrian") else 2
        assert len([k for k in moving.objects if k.startswith(f"{oid}_")]) == 2 + extra
        np.testing.assert_array_equal(
            still.objects[body[1]].matrices, moving.objects[body[1]].matrices
        )
