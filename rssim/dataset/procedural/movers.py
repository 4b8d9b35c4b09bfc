"""What moves in a procedural street (no drjit): the ego camera and the movers.

* `ego`: the camera's keyframes -- handheld shake, walking with gait bob, panning, driving
  with vibration; 6-DoF rotation shake in every mode;
* `vehicles`, `cyclists`, `pedestrians`, `spinners`: independently moving objects, each a keyframed
  ``<animation name="to_world">`` shared by its parts (`mover`); with ``[objects]
  articulated`` a walker's legs and arms and a cyclist's wheels are rigid parts on tracks
  of their own (the body's pose times the joint's turn: swinging with the gait, rolling
  with the distance).

Each function takes the street builder (`street._Builder`), draws from its random stream
and appends to its shapes and summary.
"""

from __future__ import annotations

import math

import numpy as np

from ...description.ego_motion import EGO_MODES, EgoMotion, ego_poses
from ...description.ego_motion import summary as ego_summary
from . import meshes as S
from . import snippets as X
from .palette import CAR_PAINT, CLOTHES, HAIR, STREET_PAINT, pick
from .street_parts import EgoCamera

#: Keyframe spacing (s): camera vibration up to ~20-25 Hz, objects turn slowly.
CAMERA_KEY_DT = 1 / 240
OBJECT_KEY_DT = 1 / 30
#: a walker's step (m): the gait's phase advances by pi a step
STEP_LENGTH = 0.75


def ego(street) -> EgoCamera:
    """The camera: a mode drawn by weight, its start pose on the street and its motion
    (`rssim.description.ego_motion`), keyframed every CAMERA_KEY_DT."""
    rng, eg = street.rng, street.cfg.ego
    names = [m for m in EGO_MODES if eg.modes.get(m, 0) > 0]
    w = np.array([eg.modes[m] for m in names], dtype=float)
    mode = str(rng.choice(names, p=w / w.sum()))
    h = X.draw(rng, eg.height)
    pitch0 = math.degrees(rng.uniform(-0.08, 0.12))
    side = rng.choice([-1, 1])
    sway = X.draw(rng, eg.sway)
    common: dict = dict(sway=sway, sway_frequency=tuple(eg.sway_frequency), pitch=pitch0)
    if mode == "driving":
        x0, z0 = -(rng.integers(street.road.lanes) + 0.5) * X.LANE_WIDTH, rng.uniform(-15, 0)
        common["sway"] = X.draw(rng, eg.suspension)
        motion = EgoMotion(
            "driving",
            speed=X.draw(rng, eg.driving_speed),
            yaw=math.degrees(rng.uniform(-0.05, 0.05)),
            tremor=X.draw(rng, eg.vibration),
            tremor_frequency=tuple(eg.vibration_frequency),
            **common,
        )
    elif mode == "walking":
        x0, z0 = side * (street.road.half + X.SIDEWALK / 2), rng.uniform(-10, 10)
        motion = EgoMotion(
            "walking",
            speed=X.draw(rng, eg.walking_speed),
            yaw=math.degrees(rng.uniform(-0.3, 0.3)),
            tremor=X.draw(rng, eg.tremor),
            tremor_frequency=tuple(eg.tremor_frequency),
            bob=X.draw(rng, eg.bob),
            **common,
        )
    else:
        x0, z0 = side * (street.road.half + rng.uniform(0.5, X.SIDEWALK)), rng.uniform(-10, 20)
        pan = X.draw(rng, eg.pan_rate) * rng.choice([-1, 1]) if mode == "panning" else 0.0
        if mode == "panning":
            common["sway"] = sway / 3
        # heading -40..+20 deg from the street's axis (+: towards the camera's own facade,
        # which at 1-3 m fills a frame with flat wall): along or across the street
        motion = EgoMotion(
            mode,
            pan_rate=pan,
            yaw=math.degrees(side * rng.uniform(-0.7, 0.35)),
            tremor=X.draw(rng, eg.tremor),
            tremor_frequency=tuple(eg.tremor_frequency),
            drift=0.05,
            **common,
        )
    base = np.eye(4)
    base[:3, 3] = [x0, h, z0]
    times = street.times(CAMERA_KEY_DT)
    mats = ego_poses(motion.validate("config [ego]"), base, times, rng, t_ref=street.t_mid)
    fov = X.draw(rng, street.cfg.render.fov)
    street.summary["ego"] = {
        **ego_summary(motion),
        "height_m": round(h, 3),
        "fov_deg": round(fov, 3),
        "lens_k1": round(street.lens[0], 5),
        "lens_k2": round(street.lens[1], 5),
    }
    return EgoCamera(
        times, list(mats), fov, x0 if mode == "driving" else None, z0, motion.speed, street.t_mid
    )


def mover(
    street,
    oid: str,
    parts,
    heading0: float,
    speed: float,
    turn: float,
    start,
    bob: float = 0.0,
    spin_axis=None,
    spin_rate: float = 0.0,
    scale=(1.0, 1.0, 1.0),
    clearance: float = 3.0,
    limbs=(),
    gait_phase: float = 0.0,
) -> bool:
    """Place one object made of ``parts`` on a track; False (nothing placed) when it would
    pass within ``clearance`` of the camera.

    Keyframes: heading(t) = heading0 + turn (t - t_mid); position integrates the
    velocity from ``start`` at t_mid; optional gait bob and a spin about spin_axis.  The
    gait's phase is pi * (distance walked) / STEP_LENGTH + ``gait_phase``: the body is
    highest (by ``bob``) over each stance leg, legs vertical.

    parts: (bsdf, file name, trimesh) per mesh shape, or (bsdf, None, None) for a
    Mitsuba cube; limbs: (bsdf, file name, `meshes.Limb`), with ``[objects]
    articulated`` each on a track of its own (the body's pose times its joint's turn), so
    that every part is rigid and exact; without, posed at the gait's phase at the
    sequence's middle and merged into the part of the same material (one object, as
    cheap as before).  Meshes become assets only when the object is placed."""
    times = street.times(OBJECT_KEY_DT)
    headings = heading0 + turn * (times - street.t_mid)
    vel = speed * np.stack([np.sin(headings), np.zeros_like(headings), np.cos(headings)], 1)
    pos = np.zeros_like(vel)
    dt = np.diff(times)
    pos[1:] = np.cumsum((vel[1:] + vel[:-1]) / 2 * dt[:, None], 0)
    pos -= np.array([np.interp(street.t_mid, times, pos[:, c]) for c in range(3)])
    pos += start
    cam = street.camera.positions(times)
    if np.min(np.linalg.norm((pos - cam)[:, [0, 2]], axis=1)) < clearance:
        return False  # would pass through or brush the camera
    travelled = speed * times
    gait_at = lambda t: np.pi * speed * t / STEP_LENGTH + gait_phase  # noqa: E731
    gait = gait_at(times)
    mats = []
    for t, hd, p, g in zip(times, headings, pos, gait):
        rot = X.rot_y(hd)
        if spin_axis is not None:
            rot = rot @ {"y": X.rot_y, "z": X.rot_z, "x": X.rot_x}[spin_axis](spin_rate * t)
        mats.append(X.pose(rot, p + [0, bob * abs(math.cos(g)), 0], scale))
    anim = X.animated(times, mats)
    articulated = street.cfg.objects.articulated
    if not articulated:  # each limb posed once, merged into the body part of its material
        mid = gait_at(street.t_mid)
        parts = [list(p) for p in parts]
        for bsdf, _, limb in limbs:
            posed = limb.mesh.copy().apply_transform(limb.joint(limb.swing * np.sin(mid)))
            host = next(p for p in parts if p[0] == bsdf and p[2] is not None)
            host[2] = S.merge([host[2], posed])
        limbs = ()
    for k, (bsdf, name, mesh) in enumerate(parts):
        kind, extra = ("obj", street.mesh(name, mesh)) if mesh is not None else ("cube", "")
        street.shapes.append(X.shape(kind, anim, bsdf, sid=f"{oid}_{k}", extra=extra))
    for j, (bsdf, name, limb) in enumerate(limbs):
        turns = limb.swing * np.sin(gait) + limb.roll * travelled
        track = X.animated(times, [m @ limb.joint(a) for m, a in zip(mats, turns)])
        sid = f"{oid}_{len(parts) + j}"
        street.shapes.append(
            X.shape("obj", track, bsdf, sid=sid, extra=street.mesh(name, limb.mesh))
        )
    return True


def skin_tone(rng) -> str:
    """A skin's diffuse BSDF: one hue, light to dark (one draw)."""
    return X.diffuse(np.array([0.8, 0.6, 0.5]) * rng.uniform(0.3, 1.0))


def vehicles(street):
    rng, ob = street.rng, street.cfg.objects
    n = X.draw_count(rng, ob.vehicles)
    lanes = [(-(i + 0.5) * X.LANE_WIDTH, 0.0) for i in range(street.road.lanes)] + [
        ((i + 0.5) * X.LANE_WIDTH, np.pi) for i in range(street.road.lanes)
    ]
    lanes = [
        ln
        for ln in lanes
        if street.camera.lane_x is None or abs(ln[0] - street.camera.lane_x) > 0.1
    ]
    lane_speed = {i: X.draw(rng, ob.vehicle_speed) for i in range(len(lanes))}
    placed: dict[int, list[float]] = {}
    out = []
    for v in range(n):
        body, glass, wheels, dims = S.car(rng)
        paint = pick(CAR_PAINT, rng.random(3))
        turn = math.radians(X.draw(rng, ob.turn_rate)) * rng.choice([-1, 1])
        if rng.random() < 0.3:  # on the cross street, along x
            heading = rng.choice([np.pi / 2, -np.pi / 2])
            lane_off = (1 if heading > 0 else -1) * X.LANE_WIDTH / 2
            start = [rng.uniform(-20, 20), 0, street.road.z_cross - lane_off]
            speed = X.draw(rng, ob.vehicle_speed)
        else:
            li = int(rng.integers(len(lanes)))
            x, heading = lanes[li]
            z = street.camera.z_at(street.t_mid) + rng.uniform(6, 60)
            if any(abs(z - q) < dims["length"] + 4 for q in placed.get(li, [])):
                continue
            placed.setdefault(li, []).append(z)
            start, speed, turn = [x, 0, z], lane_speed[li] * rng.uniform(0.97, 1.03), turn * 0.1
        oid = f"vehicle{v}"
        paint_bsdf = X.glossy(paint, None if rng.random() < 0.6 else 0.15)
        placed_ok = mover(
            street,
            oid,
            [
                (paint_bsdf, f"{oid}_body.obj", body),
                (X.glossy([0.02, 0.025, 0.03], 0.05), f"{oid}_glass.obj", glass),
                (X.diffuse([0.03, 0.03, 0.03]), f"{oid}_wheels.obj", wheels),
            ],
            heading,
            speed,
            turn,
            start,
            clearance=4.0,
        )
        if placed_ok:
            out.append(
                {
                    "id": oid,
                    "speed_mps": round(speed, 3),
                    "turn_deg_s": round(math.degrees(turn), 3),
                }
            )
    street.summary["vehicles"] = out


def pedestrians(street):
    rng, ob = street.rng, street.cfg.objects
    out = []
    for k in range(X.draw_count(rng, ob.pedestrians)):
        phase = rng.uniform(0, 2 * np.pi)
        body, limbs, _ = S.pedestrian(rng)
        speed = X.draw(rng, ob.pedestrian_speed)
        if rng.random() < 0.3:  # crossing the road
            heading = rng.choice([np.pi / 2, -np.pi / 2])
            start = [
                rng.uniform(-street.road.half, street.road.half),
                0.0,
                street.camera.z_at(street.t_mid) + rng.uniform(8, 30),
            ]
        else:
            heading = rng.choice([0.0, np.pi])
            side = rng.choice([-1, 1])
            start = [
                side * (street.road.half + rng.uniform(0.5, X.SIDEWALK - 0.5)),
                X.CURB,
                street.camera.z_at(street.t_mid) + rng.uniform(3, 35),
            ]
        oid = f"pedestrian{k}"
        turn = math.radians(rng.uniform(-10, 10))
        jacket = X.diffuse(pick(CLOTHES, rng.random(3)))
        skin = skin_tone(rng)
        looks = street.stream(0x7A11, k)
        trousers = X.diffuse(pick(CLOTHES, looks.random(3)))
        hair = X.diffuse(pick(HAIR, looks.random(3)))
        placed_ok = mover(
            street,
            oid,
            [
                (jacket, f"{oid}_jacket.obj", body["jacket"]),
                (skin, f"{oid}_skin.obj", body["skin"]),
                (trousers, f"{oid}_trousers.obj", body["trousers"]),
                (hair, f"{oid}_hair.obj", body["hair"]),
            ],
            heading,
            speed,
            turn,
            start,
            bob=0.03,
            clearance=2.0,
            limbs=[  # legs with the trousers, arms with the jacket
                (trousers if j % 2 == 0 else jacket, f"{oid}_limb{j}.obj", limb)
                for j, limb in enumerate(limbs)
            ],
            gait_phase=phase,
        )
        if placed_ok:
            out.append({"id": oid, "speed_mps": round(speed, 3)})
    street.summary["pedestrians"] = out


def cyclists(street):
    """Cyclists in the outer lanes, with the traffic and a little faster or slower."""
    rng, ob = street.rng, street.cfg.objects
    out = []
    for k in range(X.draw_count(rng, ob.cyclists)):
        bike, rider, head, wheels, _ = S.cyclist(rng)
        side = rng.choice([-1, 1])  # right-hand traffic: towards +z at x < 0
        heading = 0.0 if side < 0 else np.pi
        x = side * (street.road.lanes * X.LANE_WIDTH - rng.uniform(0.6, 1.0))
        start = [x, 0.0, street.camera.z_at(street.t_mid) + rng.uniform(5, 40)]
        speed = X.draw(rng, ob.cyclist_speed)
        oid = f"cyclist{k}"
        if mover(
            street,
            oid,
            [
                (X.metal("Al", 0.25), f"{oid}_bike.obj", bike),
                (X.diffuse(pick(CLOTHES, rng.random(3))), f"{oid}_rider.obj", rider),
                (
                    skin_tone(street.stream(0xC7C1, k)),
                    f"{oid}_head.obj",
                    head,
                ),
            ],
            heading,
            speed,
            math.radians(rng.uniform(-2, 2)),
            start,
            clearance=2.5,
            limbs=[(X.metal("Al", 0.25), f"{oid}_wheel{j}.obj", w) for j, w in enumerate(wheels)],
        ):
            out.append({"id": oid, "speed_mps": round(speed, 3)})
    street.summary["cyclists"] = out


def spinners(street):
    rng, ob = street.rng, street.cfg.objects
    out = []
    for k in range(X.draw_count(rng, ob.spinners)):
        side = rng.choice([-1, 1])
        x, z, h = (
            side * (street.road.half + 0.6),
            street.camera.z_at(street.t_mid) + rng.uniform(6, 25),
            rng.uniform(2.5, 4.5),
        )
        street.shapes.append(
            X.shape(
                "cylinder",
                X.static(X.pose(X.rot_x(-np.pi / 2), [x, 0, z], [0.06, 0.06, h])),
                X.metal("Al", 0.2),
            )
        )
        rate = math.radians(X.draw(rng, ob.spin_rate)) * rng.choice([-1, 1])
        axis = str(rng.choice(["y", "z"]))  # a rotating sign box, or a board turning like a fan
        size = [0.6, 0.6, 0.08] if axis == "z" else [0.5, 0.35, 0.5]
        colour = pick(STREET_PAINT, rng.random(3))
        oid = f"spinner{k}"
        if not mover(
            street,
            oid,
            [(X.glossy(colour, 0.2), None, None)],
            0.0,
            0.0,
            0.0,
            [x, h + 0.6, z],
            spin_axis=axis,
            spin_rate=rate,
            scale=size,
            clearance=2.0,
        ):
            continue
        out.append({"id": oid, "spin_deg_s": round(math.degrees(rate), 3), "axis": axis})
    street.summary["spinners"] = out
