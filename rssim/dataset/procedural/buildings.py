"""The street's buildings (no drjit): blocks along both sidewalks and a row behind them.

Each block's street wall and both end walls are textured at their real size -- brick
(0.215 x 0.065 m bricks) or storeys of windows (3.2 m a storey, 2.5-3.5 m a bay) -- some
with a lettered shop fascia and a poster; walls, boxes, trims and roofs are gathered
into one mesh per material (`Batches`).  The block's shape is drawn from
the street's main stream (so the layout keeps its draws); what breaks the box -- a
cornice along the top, a ledge over the ground floor, a pitched roof on low blocks --
and the second row that fills the gaps between blocks come from streams of their own.
A bare box with flat grey end walls over an empty plain was what gave a frame away.
"""

from __future__ import annotations

import numpy as np
import trimesh

from . import assets as A
from . import meshes as S
from . import scenery
from .batching import FLAT, IDENTITY
from .snippets import SIDEWALK, STOREY, diffuse, draw, pose, rot_y, shape, static, textured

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


class Batches:
    """The blocks' meshes gathered by material, so that a street has one shape and one
    BSDF per facade look, trim colour and roof colour, not one per wall and per block.
    Each BSDF instance is a function the renderer's kernel dispatches to (and a texture it
    loads): per-wall rectangles doubled a street's BSDFs and cost 1.48x a
    pair (benchmarks/HISTORY.md).  ``walls``: textured quads whose uvs repeat the look's
    tile at its real size; ``solids``: box and roof meshes by diffuse colour, handed to
    the street's `batching.StaticBatch` (which gives all the colours one shape)."""

    def __init__(self):
        self.walls: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        self.solids: dict[tuple, list] = {}

    def wall(self, centre, width: float, height: float, facing: float, look) -> None:
        """A wall ``width`` x ``height`` m standing on the ground about ``centre`` (x, z),
        its normal turned ``facing`` rad about +y from +z, textured with ``look``'s tile:
        the uvs a Mitsuba rectangle has under ``textured(texture, width / tile[0],
        height / tile[1])``, written as an OBJ's (whose v Mitsuba flips)."""
        texture, _, tile = look
        m = pose(rot_y(facing), [centre[0], height / 2, centre[1]], [width / 2, height / 2, 1])
        local = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], float)
        su, sv = width / tile[0], height / tile[1]
        uv = np.stack([su * (local[:, 0] + 1) / 2, 1 - sv * (local[:, 1] + 1) / 2], 1)
        self.walls.setdefault(texture, []).append(((local @ m.T)[:, :3], uv))

    def solid(self, colour, mesh) -> None:
        self.solids.setdefault(tuple(np.round(colour, 4)), []).append(mesh)

    def emit(self, street) -> None:
        """One flat-shaded OBJ shape per material, in the order the materials came."""
        for k, (texture, quads) in enumerate(self.walls.items()):
            verts = np.concatenate([q for q, _ in quads])
            base = 4 * np.arange(len(quads))[:, None]
            faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], 1).reshape(-1, 3)
            mesh = trimesh.Trimesh(verts, faces, process=False)
            mesh.visual = trimesh.visual.TextureVisuals(uv=np.concatenate([u for _, u in quads]))
            extra = street.mesh(f"walls_{k}.obj", mesh) + FLAT
            street.shapes.append(shape("obj", IDENTITY, textured(texture), extra=extra))
        for k, (colour, meshes) in enumerate(self.solids.items()):
            street.static.add(S.merge(meshes), diffuse(colour), True, f"blocks_{k}.obj")


def _relief(batch: Batches, rng, x, z, w, d, h, side: int, albedo) -> None:
    """What breaks a block's box: a cornice along its street wall's top, sometimes a
    ledge over the ground floor, and on low blocks sometimes a pitched roof."""
    front = x - side * d / 2
    trim = np.clip(albedo * 0.8, 0, 1)  # one trim colour a look: one BSDF
    if rng.random() < 0.7:
        depth, tall = rng.uniform(0.15, 0.45), rng.uniform(0.2, 0.5)
        centre = [front - side * depth / 2, h - tall / 2, z]
        batch.solid(trim, S.box([depth, tall, w + 2 * depth], centre))
    if rng.random() < 0.4:
        batch.solid(trim, S.box([0.16, 0.2, w], [front - side * 0.08, STOREY + 0.6, z]))
    if h < PITCHED_BELOW and rng.random() < 0.6:
        roof = S.gable_roof(d + 0.6, w + 0.4, rng.uniform(0.25, 0.6) * d)
        batch.solid(ROOFS[int(rng.integers(len(ROOFS)))], roof.apply_translation([x, h, z]))


def blocks(street) -> None:
    """Blocks along both sidewalks (main stream), their relief and the row behind."""
    rng, sc = street.rng, street.cfg.scenery
    looks = _facades(street)
    facades, brick = looks[:-1], looks[-1]
    posters = [
        street.photo(k, f"poster_{k}.png") for k in ("astronaut", "chelsea", "coffee", "rocket")
    ]
    relief = street.stream(0xB10C)
    batch = Batches()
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
            batch.solid(look[1], S.box([d, h, w], [x, h / 2, mid]))
            front = x - side * (d / 2 + 0.01)
            batch.wall((front, mid), w, h, -side * np.pi / 2, look)  # the street wall
            for end, facing in ((z - 0.01, np.pi), (z + w + 0.01, 0.0)):  # the end walls
                batch.wall((x, end), d, h, facing, look)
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
            _relief(batch, relief, x, mid, w, d, h, side, look[1])
            count += 1
            z += w + rng.uniform(0.0, 4.0)
    street.summary["buildings"] = count
    back_row(street, batch, looks)
    batch.emit(street)


def back_row(street, batch: Batches, looks) -> None:
    """Taller blocks behind the street's (own stream), so that its gaps and ends show
    buildings, not an empty plain; only their street walls are textured."""
    rng = street.stream(0xBAC4)
    for side in (-1, 1):
        z = -60.0
        while z < 200:
            w, h, d = rng.uniform(10, 30), rng.uniform(10, 45), rng.uniform(12, 20)
            x = side * (street.road.half + SIDEWALK + BACK_ROW + rng.uniform(0, 8) + d / 2)
            look = looks[int(rng.integers(len(looks)))]
            mid = z + w / 2
            batch.solid(look[1], S.box([d, h, w], [x, h / 2, mid]))
            batch.wall((x - side * (d / 2 + 0.01), mid), w, h, -side * np.pi / 2, look)
            z += w + rng.uniform(0.0, 3.0)
