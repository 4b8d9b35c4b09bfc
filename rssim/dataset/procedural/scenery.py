"""The street's fine structure (no drjit): what real street frames are full of.

Railings along the kerb, picket fences, rows of bollards, overhead cables between lamp
poles and across the street, trees with alpha-cut leaf cards, parked cars, shop signs
with lettering and a cloud deck.  Each function takes the street builder (`street._Builder`), draws from
its random stream and appends shapes; counts come from ``[scenery]`` of the config.
Thin repeated parts are merged into one mesh per object (`structures`).
"""

from __future__ import annotations

import numpy as np

from . import assets as A
from . import meshes as S
from . import snippets as X
from .palette import CAR_PAINT, STREET_PAINT, pick


def _mesh_shape(street, name: str, mesh, bsdf: str) -> None:
    """A static mesh: into the street's batch, one shape per material (`batching`)."""
    street.static.add(mesh, bsdf, name=name)


def railings(street) -> None:
    """Kerb railings: rails and balusters every 10-15 cm, in runs of 6-24 m."""
    rng, sc = street.rng, street.cfg.scenery
    for i in range(X.draw_count(rng, sc.railings)):
        side = rng.choice([-1, 1])
        length, z = rng.uniform(6, 24), rng.uniform(-5, 90)
        mesh = S.railing(length, rng.uniform(0.85, 1.1), rng.uniform(0.1, 0.15), rng)
        if street.blocks_camera(side * (street.road.half + 0.25), z - length / 2, z + length / 2):
            continue
        mesh.apply_translation([side * (street.road.half + 0.25), X.CURB, z])
        colour = rng.choice([[0.05, 0.05, 0.05], [0.1, 0.25, 0.12], [0.5, 0.5, 0.52]])
        _mesh_shape(
            street,
            f"railing_{i}.obj",
            mesh,
            X.metal("Cr", 0.35) if rng.random() < 0.3 else X.glossy(colour, 0.3),
        )


def fences(street) -> None:
    """Picket fences at the back of the sidewalk, in front of yards between buildings."""
    rng, sc = street.rng, street.cfg.scenery
    for i in range(X.draw_count(rng, sc.fences)):
        side = rng.choice([-1, 1])
        length, z = rng.uniform(4, 15), rng.uniform(-5, 100)
        mesh = S.fence(length, rng.uniform(1.0, 1.8), rng)
        if street.blocks_camera(
            side * (street.road.half + X.SIDEWALK - 0.1), z - length / 2, z + length / 2
        ):
            continue
        mesh.apply_translation([side * (street.road.half + X.SIDEWALK - 0.1), X.CURB, z])
        wood = rng.uniform(0.25, 0.85) * np.array([1.0, 0.85, 0.7])
        _mesh_shape(street, f"fence_{i}.obj", mesh, X.diffuse(wood))


def bollard_rows(street) -> None:
    """Rows of thin bollards along the kerb, 1.2-2 m apart."""
    rng, sc = street.rng, street.cfg.scenery
    for i in range(X.draw_count(rng, sc.bollard_rows)):
        side, z0 = rng.choice([-1, 1]), rng.uniform(0, 80)
        step, n = rng.uniform(1.2, 2.0), int(rng.integers(4, 12))
        height, r = rng.uniform(0.7, 1.0), rng.uniform(0.04, 0.08)
        x = side * (street.road.half + 0.35)
        if street.blocks_camera(x, z0, z0 + (n - 1) * step):
            continue
        mesh = S.merge(
            S.rod([x, X.CURB, z0 + k * step], [x, X.CURB + height, z0 + k * step], r, 10)
            for k in range(n)
        )
        _mesh_shape(
            street, f"bollards_{i}.obj", mesh, X.glossy(pick(STREET_PAINT, rng.random(3)), 0.2)
        )


def overhead_wires(street) -> None:
    """Cables between consecutive lamp poles on each side and a few across the street."""
    rng, sc = street.rng, street.cfg.scenery
    heads = sorted(street.pole_tops, key=lambda p: (p[0] > 0, p[2]))
    parts = []
    for a, b in zip(heads, heads[1:]):
        if np.sign(a[0]) == np.sign(b[0]) and abs(a[2] - b[2]) < 60:
            parts += [
                S.wire(
                    np.array(a) - [0, k * 0.3, 0],
                    np.array(b) - [0, k * 0.3, 0],
                    rng.uniform(0.2, 0.8),
                )
                for k in range(int(rng.integers(1, 3)))
            ]
    width = street.road.half + X.SIDEWALK
    for _ in range(X.draw_count(rng, sc.cross_wires)):
        z, h = rng.uniform(5, 80), rng.uniform(6, 9)
        parts.append(
            S.wire(
                [-width, h, z],
                [width, h + rng.uniform(-0.5, 0.5), z + rng.uniform(-2, 2)],
                rng.uniform(0.3, 1.0),
                radius=rng.uniform(0.008, 0.02),
            )
        )
    if parts:
        _mesh_shape(street, "wires.obj", S.merge(parts), X.diffuse([0.03, 0.03, 0.03]))


#: keyframe spacing (s) of a crown's sway: 20 keys a cycle at its fastest component (1.5 Hz)
SWAY_KEY_DT = 1 / 30


def wind(street) -> dict:
    """The street's wind (own random stream, so the layout keeps its draws): the crowns'
    sway amplitude (radians; drawn from ``[scenery] wind_sway`` degrees), its heading and
    the stream each swaying tree's own draws come from; recorded in the summary."""
    rng = street.stream(0x5741D)
    sc = street.cfg.scenery
    sway, heading = X.draw(rng, sc.wind_sway), float(rng.uniform(0, 2 * np.pi))
    street.summary["wind"] = {
        "sway_deg": round(sway, 3),
        "heading_deg": round(float(np.degrees(heading)), 1),
    }
    return {"rng": rng, "sway": np.radians(sway), "heading": heading}


def season(street) -> np.random.Generator | None:
    """Whether the street's trees stand leafless (``[scenery] leafless_probability``, a
    draw of its own stream): then the stream their twigs are drawn from (`S.twigs`), else
    None.  Recorded in the summary."""
    rng = street.stream(0x1EAF)
    bare = bool(rng.random() < street.cfg.scenery.leafless_probability)
    street.summary["leafless_trees"] = bare
    return rng if bare else None


def sway(times: np.ndarray, amplitude: float, heading: float, freqs, phases) -> list[np.ndarray]:
    """3x3 rotations of a crown about its base at ``times``: along the wind (``heading``,
    radians about +y) ``amplitude`` * sin(2 pi f0 t + p0), across it a third of that at f1
    (a tree's first two sway modes: an elliptic wander, not a pendulum)."""
    f0, f1 = freqs
    p0, p1 = phases
    turn = X.rot_y(heading)
    return [
        turn
        @ X.rot_x(amplitude * np.sin(2 * np.pi * f0 * t + p0))
        @ X.rot_z(amplitude / 3 * np.sin(2 * np.pi * f1 * t + p1))
        @ turn.T
        for t in times
    ]


def trees(street) -> None:
    """Trees: a trunk, a few branches and a crown of alpha-cut leaf cards, or in a
    leafless street (`season`) branches forking into twigs and no leaves.  In a wind
    (`wind`), the crowns of the ``[scenery] swaying_trees`` trees nearest the camera ahead
    of it at the sequence's middle -- each crown's branches, the trunk above the lowest of
    them and its leaves -- are rigid objects swaying about that base on tracks of their
    own (`sway`), so that the renderer stays exact; their trunks below stand still.  Each
    moving object costs every frame (benchmarks/HISTORY.md), and a far crown's sway moves
    it by a fraction of a pixel, so the other trees stand still."""
    rng, sc = street.rng, street.cfg.scenery
    air = wind(street)
    bare = season(street)
    rgb, alpha = A.leaf_atlas(rng)
    street.texture("leaves.png", rgb)
    street.texture("leaves_alpha.png", alpha)
    leaves = X.alpha_cut("leaves.png", "leaves_alpha.png")
    bark = X.diffuse([0.16, 0.11, 0.07])
    kerb = street.road.half + 0.5
    built = []
    for i in range(X.draw_count(rng, sc.trees)):
        x, z = rng.choice([-1, 1]) * (kerb + rng.uniform(0, 1.5)), rng.uniform(-10, 120)
        h, r = rng.uniform(3.0, 6.0), rng.uniform(1.2, 2.4)
        if street.blocks_camera(x, z):
            continue
        top = np.array([x, h, z])
        trunk_r = rng.uniform(0.1, 0.2)
        branches = []
        for _ in range(int(rng.integers(3, 7))):
            d = rng.normal(size=3) * [1, 0.4, 1] + [0, 0.8, 0]
            limb = (top - [0, rng.uniform(0, 1.0), 0], top + d / np.linalg.norm(d) * r * 0.8)
            thick = rng.uniform(0.03, 0.07)
            if bare is None:
                branches.append(S.rod(*limb, thick, 6))
            else:  # forking into twigs, coarser meshes for the thin ones
                branches += [
                    S.rod(a, b, w, 6 if w > 0.02 else 4)
                    for a, b, w in S.twigs(bare, *limb, thick * 1.6)
                ]
        leafy = S.leaf_cards(  # drawn in a leafless street too: the main stream keeps its place
            top + [0, r * 0.4, 0], r, int(rng.integers(250, 450)), rng.uniform(0.35, 0.6), rng
        )
        built.append((i, top, trunk_r, branches, None if bare is not None else leafy))
    swaying = _nearest_ahead(
        street, [t[1] for t in built], sc.swaying_trees if air["sway"] > 0 else 0
    )
    for k, (i, top, trunk_r, branches, crown) in enumerate(built):
        foot = top * [1, 0, 1]
        if k not in swaying:  # one static trunk and crown
            wood = S.merge([S.rod(foot, top, trunk_r, 10)] + branches)
            _mesh_shape(street, f"tree_{i}_wood.obj", wood, bark)
            if crown is not None:
                _mesh_shape(street, f"tree_{i}_leaves.obj", crown, leaves)
            continue
        base = top - [0, 1.0, 0]  # no branch starts lower
        _mesh_shape(street, f"tree_{i}_trunk.obj", S.rod(foot, base, trunk_r, 10), bark)
        wr = air["rng"]
        f0 = X.draw(wr, sc.sway_frequency)
        times = street.times(SWAY_KEY_DT)
        rots = sway(
            times,
            air["sway"] * wr.uniform(0.6, 1.2),
            air["heading"],
            (f0, f0 * wr.uniform(1.2, 1.6)),
            wr.uniform(0, 2 * np.pi, 2),
        )
        track = X.animated(times, [X.pose(m, base) for m in rots])
        upper = S.merge([S.rod(base, top, trunk_r, 10)] + branches)
        parts = [(f"tree_{i}_wood.obj", upper, bark)]
        if crown is not None:
            parts.append((f"tree_{i}_leaves.obj", crown, leaves))
        for j, (name, mesh, bsdf) in enumerate(parts):
            mesh.apply_translation(-base)  # the crown's frame: the track's translation is its base
            street.shapes.append(
                X.shape("obj", track, bsdf, sid=f"tree{i}_{j}", extra=street.mesh(name, mesh))
            )
    street.summary["wind"]["swaying_trees"] = len(swaying)


def _nearest_ahead(street, tops, count: int) -> set[int]:
    """Indices of the ``count`` points nearest the camera (along the ground) at the
    sequence's middle among those ahead of it (larger z), nearest first."""
    at = street.camera.positions(street.t_mid)[0, [0, 2]]
    ahead = [(float(np.hypot(*(t[[0, 2]] - at))), k) for k, t in enumerate(tops) if t[2] > at[1]]
    return {k for _, k in sorted(ahead)[:count]}


def parked_cars(street) -> None:
    """Cars parked along both kerbs in the parking strips."""
    rng, sc = street.rng, street.cfg.scenery
    for i in range(X.draw_count(rng, sc.parked_cars)):
        side = rng.choice([-1, 1])
        body, glass, wheels, dims = S.car(rng)
        x, z = side * (street.road.half - street.road.parking / 2), rng.uniform(-5, 110)
        m = X.pose(
            X.rot_y(0.0 if side < 0 else np.pi) @ X.rot_y(rng.uniform(-0.03, 0.03)), [x, 0, z]
        )
        if street.blocks_camera(x, z - dims["length"] / 2, z + dims["length"] / 2, margin=1.5):
            continue
        for part in (body, glass, wheels):
            part.apply_transform(m)
        paint = pick(CAR_PAINT, rng.random(3))
        for name, part, bsdf in (
            (f"parked_{i}_body.obj", body, X.glossy(paint, None if rng.random() < 0.6 else 0.15)),
            (f"parked_{i}_glass.obj", glass, X.glossy([0.02, 0.025, 0.03], 0.05)),
            (f"parked_{i}_wheels.obj", wheels, X.diffuse([0.03, 0.03, 0.03])),
        ):
            _mesh_shape(street, name, part, bsdf)


def shop_signs(street, x: float, z: float, width: float, side: int, index: int) -> None:
    """A fascia board with lettering above a building's ground floor (street-facing)."""
    rng = street.rng
    name = street.texture(f"shop_{index}.png", A.shop_sign(rng))
    w = min(width * 0.8, rng.uniform(2.5, 6.0)) / 2
    face = X.rot_y(-side * np.pi / 2)
    street.shapes.append(
        X.shape(
            "rectangle",
            X.static(X.pose(face, [x, rng.uniform(3.0, 3.6), z], [w, w * 96 / 512, 1])),
            X.textured(name),
        )
    )


CLOUD_HEIGHT, CLOUD_TILE = 400.0, 1500.0  # metres: the deck's height, one texture tile


def clouds(street) -> None:
    """A cloud deck: an alpha-cut plane 400 m up, lit by the sun and sky from above and
    casting cloud shadows; ``[lighting] cloud_cover`` of it opaque."""
    rng = street.rng
    cover = float(rng.uniform(*street.cfg.lighting.cloud_cover))
    street.summary["cloud_cover"] = round(cover, 3)
    if cover <= 0.01:
        return
    rgb, opacity = A.clouds(rng, cover)
    street.texture("clouds.png", rgb)
    street.texture("clouds_alpha.png", opacity)
    half = 6000.0
    bsdf = X.alpha_cut(
        "clouds.png", "clouds_alpha.png", repeat=2 * half / CLOUD_TILE, filtered=True
    )
    street.shapes.append(
        X.shape(
            "rectangle",
            X.static(X.pose(X.rot_x(np.pi / 2), [0, CLOUD_HEIGHT, 0], [half, half, 1])),
            bsdf,
        )
    )
