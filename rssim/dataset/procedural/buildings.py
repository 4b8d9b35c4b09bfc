"""The street's buildings (no drjit): blocks along both sidewalks and a row behind them.

Each block's street wall and both end walls are rectangles textured at their real size
-- brick (0.215 x 0.065 m bricks) or storeys of windows (3.2 m a storey, 2.5-3.5 m a
bay) -- some with a lettered shop fascia and a poster.  The block's shape is drawn from
the street's main stream (so the layout keeps its draws); what breaks the box -- a
cornice along the top, a ledge over the ground floor, a pitched roof on low blocks --
and the second row that fills the gaps between blocks come from streams of their own.
A bare box with flat grey end walls over an empty plain was what gave a frame away.
"""

from __future__ import annotations

import numpy as np

from . import assets as A
from . import scenery
from . import structures as S
from .geometry import SIDEWALK, STOREY, diffuse, draw, pose, rot_y, shape, static, textured

#: roof colours (linear RGB): clay tiles, weathered tiles, slate, zinc
ROOFS = ([0.28, 0.09, 0.05], [0.20, 0.11, 0.08], [0.09, 0.09, 0.1], [0.32, 0.33, 0.34])
#: blocks lower than this (m) may get a pitched roof
PITCHED_BELOW = 15.0
#: the second row starts this far (m) behind the back of the sidewalk: past the deepest
#: front block (3 m set back, 16 m deep)
BACK_ROW = 21.0


def _facades(street) -> list[tuple[str, np.ndarray, tuple[float, float]]]:
    """(texture, wall albedo, tile size in m) of the street's three window facades and
    its brick wall (main stream)."""
    rng = street.rng
    # plaster, stone and painted walls: a grey level with a mild tint
    walls = [rng.uniform(0.3, 0.8) * (1 + rng.uniform(-0.15, 0.15, 3)) for _ in range(3)]
    facades = []
    for i, w in enumerate(walls):
        rows, cols = int(rng.integers(2, 5)), int(rng.integers(2, 5))
        name = street.texture(
            f"facade_{i}.png", A.facade(rng, w, street.wear(f"facade_{i}.png"), rows, cols)
        )
        facades.append((name, w, (cols * rng.uniform(2.5, 3.5), rows * STOREY)))
    brick_tint = rng.uniform(0.6, 1.0, 3) * np.array([1.0, 0.75, 0.6])
    src = A.PHOTOS["brick"]
    brick = (
        street.texture("brick.png", A.brick_wall(brick_tint), src[1], src[2]),
        brick_tint * 0.5,
        A.brick_tile_metres(),
    )
    return facades + [brick]


def wall(street, centre, width: float, height: float, facing: float, look) -> None:
    """A wall rectangle ``width`` x ``height`` m about ``centre`` (x, z on the ground),
    its normal turned ``facing`` rad about +y from +z, textured with ``look``'s tile."""
    texture, _, tile = look
    street.shapes.append(
        shape(
            "rectangle",
            static(
                pose(rot_y(facing), [centre[0], height / 2, centre[1]], [width / 2, height / 2, 1])
            ),
            scenery.facade_bsdf(texture, width, height, tile),
        )
    )


def _relief(street, rng, x, z, w, d, h, side: int, albedo, index: int) -> None:
    """What breaks a block's box: a cornice along its street wall's top, sometimes a
    ledge over the ground floor, and on low blocks sometimes a pitched roof."""
    front = x - side * d / 2
    trim = diffuse(np.clip(albedo * rng.uniform(0.7, 1.1), 0, 1))
    if rng.random() < 0.7:
        depth, tall = rng.uniform(0.15, 0.45), rng.uniform(0.2, 0.5)
        street.shapes.append(
            shape(
                "cube",
                static(
                    pose(
                        np.eye(3),
                        [front - side * depth / 2, h - tall / 2, z],
                        [depth / 2, tall / 2, w / 2 + depth],
                    )
                ),
                trim,
            )
        )
    if rng.random() < 0.4:
        street.shapes.append(
            shape(
                "cube",
                static(pose(np.eye(3), [front - side * 0.08, STOREY + 0.6, z], [0.08, 0.1, w / 2])),
                trim,
            )
        )
    if h < PITCHED_BELOW and rng.random() < 0.6:
        roof = S.gable_roof(d + 0.6, w + 0.4, rng.uniform(0.25, 0.6) * d)
        roof.apply_translation([x, h, z])
        colour = np.array(ROOFS[int(rng.integers(len(ROOFS)))]) * rng.uniform(0.8, 1.2)
        street.shapes.append(
            shape(
                "obj",
                static(np.eye(4)),
                diffuse(np.clip(colour, 0, 1)),
                extra=street.mesh(f"roof_{index}.obj", roof),
            )
        )


def blocks(street) -> None:
    """Blocks along both sidewalks (main stream), their relief and the row behind."""
    rng, sc = street.rng, street.cfg.scenery
    looks = _facades(street)
    facades, brick = looks[:-1], looks[-1]
    posters = [
        street.photo(k, f"poster_{k}.png") for k in ("astronaut", "chelsea", "coffee", "rocket")
    ]
    relief = np.random.default_rng(np.random.SeedSequence([street.seed, 0xB10C]))
    count = 0
    road = street.road
    for side in (-1, 1):
        z = -40.0
        while z < 160:
            w = draw(rng, sc.building_width)
            if abs(z + w / 2 - road.z_cross) < road.cross_half + w / 2 + 2:
                z = road.z_cross + road.cross_half + 2
                continue
            h, d = draw(rng, sc.building_height), rng.uniform(8, 16)
            x = side * (road.half + SIDEWALK + rng.uniform(0.0, 3.0) + d / 2)
            look = brick if rng.random() < 0.25 else facades[int(rng.integers(len(facades)))]
            mid = z + w / 2
            street.shapes.append(
                shape(
                    "cube",
                    static(pose(np.eye(3), [x, h / 2, mid], [d / 2, h / 2, w / 2])),
                    diffuse(look[1]),
                )
            )
            front = x - side * (d / 2 + 0.01)
            scenery.facade(
                street, front, mid, w, h, side, scenery.facade_bsdf(look[0], w, h, look[2])
            )
            for end, facing in ((z - 0.01, np.pi), (z + w + 0.01, 0.0)):  # the end walls
                wall(street, (x, end), d, h, facing, look)
            if rng.random() < sc.shop_probability:
                scenery.shop_signs(street, front - side * 0.03, mid, w, side, count)
            if rng.random() < 0.2:  # a poster on the street-facing wall
                size = rng.uniform(1.0, 2.5)
                street.shapes.append(
                    shape(
                        "rectangle",
                        static(
                            pose(
                                rot_y(-side * np.pi / 2),
                                [front - side * 0.02, rng.uniform(1.5, 4), mid],
                                [size, size, 1],
                            )
                        ),
                        textured(str(rng.choice(posters))),
                    )
                )
            _relief(street, relief, x, mid, w, d, h, side, look[1], count)
            count += 1
            z += w + rng.uniform(0.0, 4.0)
    street.summary["buildings"] = count
    back_row(street, looks)


def back_row(street, looks) -> None:
    """Taller blocks behind the street's (own stream), so that its gaps and ends show
    buildings, not an empty plain; only their street walls are textured."""
    rng = np.random.default_rng(np.random.SeedSequence([street.seed, 0xBAC4]))
    for side in (-1, 1):
        z = -60.0
        while z < 200:
            w, h, d = rng.uniform(10, 30), rng.uniform(10, 45), rng.uniform(12, 20)
            x = side * (street.road.half + SIDEWALK + BACK_ROW + rng.uniform(0, 8) + d / 2)
            look = looks[int(rng.integers(len(looks)))]
            mid = z + w / 2
            street.shapes.append(
                shape(
                    "cube",
                    static(pose(np.eye(3), [x, h / 2, mid], [d / 2, h / 2, w / 2])),
                    diffuse(look[1]),
                )
            )
            wall(street, (x - side * (d / 2 + 0.01), mid), w, h, -side * np.pi / 2, look)
            z += w + rng.uniform(0.0, 3.0)
