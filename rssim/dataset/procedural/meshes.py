"""Meshes of the street's fine structure and of its vehicles and people (trimesh, no drjit).

Every function returns a `trimesh.Trimesh` in metres, origin on the ground, +y up,
+z forward (Mitsuba world axes), built from boxes, cylinders, capsules and extruded
side profiles.  Repeated thin parts (railing balusters, fence boards, leaf cards) are
merged into one mesh per object, so a dense street stays a few hundred shapes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from .snippets import pose, rot_x

T = trimesh.transformations


def box(extents, centre, yaw: float = 0.0) -> trimesh.Trimesh:
    m = T.rotation_matrix(yaw, [0, 1, 0])
    m[:3, 3] = centre
    return trimesh.creation.box(extents=extents, transform=m)


def rod(a, b, radius: float, sections: int = 8) -> trimesh.Trimesh:
    """A cylinder from point a to point b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return trimesh.creation.cylinder(radius=radius, segment=np.stack([a, b]), sections=sections)


def merge(parts) -> trimesh.Trimesh:
    return trimesh.util.concatenate([p for p in parts if p is not None])  # type: ignore[return-value]


def extrude_profile(profile_zy: np.ndarray, width: float) -> trimesh.Trimesh:
    """A closed side profile (K, 2) of (z, y) points, star-shaped about its centroid, extruded
    symmetrically along x by ``width`` (a car body, a bus)."""
    p = np.asarray(profile_zy, float)
    k = len(p)
    c = p.mean(0)
    rows = []
    for x in (-width / 2, width / 2):
        rows += [[x, c[1], c[0]]] + [[x, y, z] for z, y in p]
    verts = np.array(rows)
    faces = []
    n = k + 1  # per side: centre + ring
    for i in range(k):
        j = (i + 1) % k
        faces.append([0, 1 + j, 1 + i])  # left cap (fan)
        faces.append([n, n + 1 + i, n + 1 + j])  # right cap
        faces.append([1 + i, 1 + j, n + 1 + j])  # band
        faces.append([1 + i, n + 1 + j, n + 1 + i])
    mesh = trimesh.Trimesh(verts, np.array(faces), process=True)
    mesh.fix_normals()
    return mesh


# --------------------------------------------------------------------------- street fine structure
def railing(
    length: float, height: float, spacing: float, rng: np.random.Generator
) -> trimesh.Trimesh:
    """A sidewalk railing along z: two rails and square balusters every ``spacing`` m."""
    r = 0.02
    parts = [box([0.05, 0.05, length], [0, height, 0]), box([0.04, 0.04, length], [0, 0.12, 0])]
    for z in np.arange(-length / 2 + spacing / 2, length / 2, spacing):
        parts.append(box([2 * r, height - 0.1, 2 * r], [0, 0.05 + (height - 0.1) / 2, z]))
    for z in (-length / 2, length / 2):  # end posts
        parts.append(box([0.08, height + 0.05, 0.08], [0, (height + 0.05) / 2, z]))
    return merge(parts)


def fence(length: float, height: float, rng: np.random.Generator) -> trimesh.Trimesh:
    """A picket fence along z: boards with gaps on two cross rails."""
    board, gap = rng.uniform(0.07, 0.12), rng.uniform(0.03, 0.08)
    parts = [box([0.03, 0.06, length], [0.03, h, 0]) for h in (0.3, height - 0.25)]
    for z in np.arange(-length / 2 + board / 2, length / 2, board + gap):
        parts.append(box([0.02, height, board], [0, height / 2, z]))
    return merge(parts)


def wire(a, b, sag: float, radius: float = 0.012, segments: int = 8) -> trimesh.Trimesh:
    """An overhead cable from a to b sagging by ``sag`` m in the middle (a parabola)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = np.linspace(0, 1, segments + 1)
    pts = a[None] + (b - a)[None] * s[:, None]
    pts[:, 1] -= 4 * sag * s * (1 - s)
    return merge(rod(pts[i], pts[i + 1], radius, 5) for i in range(segments))


def twigs(
    rng: np.random.Generator, start, end, radius: float, levels: int = 4
) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(start, end, radius) of a branch from ``start`` to ``end`` and, ``levels`` deep, of
    the 2-3 thinner, shorter branches each of its tips forks into (0.6x as thick,
    0.55-0.7x as long, turned 20-45 degrees off it, then leaning a little upwards): the
    tracery of a leafless crown.  Twigs stop at 6 mm."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    out = [(start, end, radius)]
    if levels <= 0 or radius * 0.6 < 0.006:
        return out
    axis = end - start
    length = np.linalg.norm(axis)
    axis /= length
    for _ in range(int(rng.integers(2, 4))):
        side = np.cross(axis, rng.normal(size=3))
        side /= np.linalg.norm(side)
        turn = np.radians(rng.uniform(20, 45))
        d = np.cos(turn) * axis + np.sin(turn) * side + [0, 0.15, 0]
        d /= np.linalg.norm(d)
        out += twigs(rng, end, end + d * length * rng.uniform(0.55, 0.7), radius * 0.6, levels - 1)
    return out


def leaf_cards(
    centre, radius: float, cards: int, size: float, rng: np.random.Generator
) -> trimesh.Trimesh:
    """A tree crown of ``cards`` randomly oriented square cards (two-sided, with UVs into
    the leaf atlas's four tiles) filling an ellipsoid: the alpha-cut foliage."""
    d = rng.normal(size=(cards, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p = np.asarray(centre) + d * radius * rng.uniform(0.2, 1.0, (cards, 1)) ** (1 / 3) * np.array(
        [1.0, 0.75, 1.0]
    )
    n = rng.normal(size=(cards, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    helper = np.where(np.abs(n[:, 1:2]) < 0.9, [[0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(n, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(n, u)
    s = (size * rng.uniform(0.7, 1.3, cards) / 2)[:, None]
    verts = np.stack(
        [p - s * u - s * v, p + s * u - s * v, p + s * u + s * v, p - s * u + s * v], 1
    ).reshape(-1, 3)
    tile = rng.integers(4, size=cards)
    o = np.stack([(tile % 2) * 0.5, (tile // 2) * 0.5], 1)[:, None, :]
    uvs = (o + np.array([[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]])[None]).reshape(-1, 2)
    base = 4 * np.arange(cards)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], 1).reshape(-1, 3)
    mesh = trimesh.Trimesh(verts, faces, process=False)
    mesh.visual = trimesh.visual.TextureVisuals(uv=uvs)
    return mesh


def gable_roof(depth: float, width: float, rise: float) -> trimesh.Trimesh:
    """A pitched roof: a prism ``depth`` m across x, ``width`` m along z (its ridge, over
    x = 0, ``rise`` m up), its eaves at y = 0."""
    x, z = depth / 2, width / 2
    verts = np.array(
        [[-x, 0, -z], [x, 0, -z], [0, rise, -z], [-x, 0, z], [x, 0, z], [0, rise, z]], float
    )
    faces = [[0, 2, 1], [3, 4, 5], [0, 3, 5], [0, 5, 2], [1, 2, 5], [1, 5, 4], [0, 1, 4], [0, 4, 3]]
    mesh = trimesh.Trimesh(verts, np.array(faces), process=True)
    mesh.fix_normals()
    return mesh


# --------------------------------------------------------------------------- vehicles and people
def car(rng: np.random.Generator) -> tuple[trimesh.Trimesh, trimesh.Trimesh, trimesh.Trimesh, dict]:
    """(body, glass, wheels and tyres, dims) of a saloon/hatchback/van silhouette: a side
    profile (bonnet, windscreen, roof, rear) extruded, a glasshouse inset, four wheels."""
    length, width = rng.uniform(3.8, 4.9), rng.uniform(1.65, 1.95)
    kind = rng.choice(["saloon", "hatch", "van"], p=[0.5, 0.3, 0.2])
    clearance, r_wheel = 0.16, rng.uniform(0.3, 0.36)
    belt = rng.uniform(0.8, 0.95)
    roof = rng.uniform(1.35, 1.5) if kind != "van" else rng.uniform(1.8, 2.0)
    h, L = length / 2, length
    bonnet = {"saloon": 0.28, "hatch": 0.22, "van": 0.12}[kind] * L
    rear = {"saloon": 0.18, "hatch": 0.05, "van": 0.03}[kind] * L
    profile = [
        (-h, clearance),
        (h, clearance),
        (h, belt - 0.15),
        (h - 0.1, belt),
        (h - bonnet, belt + 0.05),
        (h - bonnet - 0.35 * (roof - belt), roof),
        (-h + rear + 0.25, roof),
        (-h + rear, belt + 0.08),
        (-h, belt - 0.05),
    ]
    body = extrude_profile(np.array(profile), width)
    glass_profile = [
        (h - bonnet - 0.02, belt + 0.08),
        (h - bonnet - 0.3 * (roof - belt), roof - 0.06),
        (-h + rear + 0.28, roof - 0.06),
        (-h + rear + 0.05, belt + 0.1),
    ]
    glass = extrude_profile(np.array(glass_profile), width + 0.02)
    wheels = []
    for sx in (-1, 1):
        for sz in (-1, 1):
            w = trimesh.creation.cylinder(radius=r_wheel, height=0.22, sections=20)
            w.apply_transform(T.rotation_matrix(np.pi / 2, [0, 1, 0]))
            w.apply_translation([sx * (width / 2 - 0.08), r_wheel, sz * (h - 0.75)])
            wheels.append(w)
    return (
        body,
        glass,
        merge(wheels),
        {"length": length, "width": width, "height": roof, "kind": str(kind)},
    )


@dataclass(frozen=True)
class Limb:
    """A part that turns about its own joint as its owner moves: about the body's lateral
    axis through ``pivot`` (body frame, m), by ``swing`` * sin(gait phase) (rad; legs and
    arms in opposite senses) plus ``roll`` rad per metre travelled (a wheel: 1 / radius).
    ``mesh`` is in the joint's frame (the pivot at its origin): its keyframes then lerp
    the joint's position with the body and slerp the turn, which is exact for a wheel."""

    mesh: trimesh.Trimesh
    pivot: tuple[float, float, float]
    swing: float = 0.0
    roll: float = 0.0

    def joint(self, turn: float) -> np.ndarray:
        """4x4: the mesh's pose in its body's frame, turned by ``turn`` rad about x."""
        return pose(rot_x(turn), self.pivot)


def pedestrian(
    rng: np.random.Generator,
) -> tuple[dict[str, trimesh.Trimesh], list[Limb], dict]:
    """(parts, limbs, dims) of a walking person, origin on the ground between the feet,
    facing +z.  parts: ``jacket`` (a torso wider than deep, shoulders to hips), ``trousers``
    (the hips), ``skin`` (head and neck) and ``hair`` (a cap over the back of the head);
    limbs: left leg, left arm, right leg, right arm, each a `Limb` hanging from hip or
    shoulder that swings with the gait (an arm against the leg on its side).  The legs
    belong with the trousers, the arms with the jacket."""
    height = rng.uniform(1.55, 1.9)
    s = height / 1.75
    leg, torso = 0.85 * s, 0.55 * s
    swing = float(np.arctan(rng.uniform(0.15, 0.35)))  # the foot's reach: 8.5-19 deg
    limbs = []
    for side in (-1, 1):
        hip = np.array([side * 0.1 * s, leg, 0.0])
        foot = np.array([side * 0.1 * s, 0.08, 0.0])
        shoe = box([0.1 * s, 0.08, 0.25 * s], foot * [1, 0, 1] + [0, 0.04, 0.05])
        leg_mesh = merge([rod(hip, foot, 0.065 * s, 10), shoe]).apply_translation(-hip)
        limbs.append(Limb(leg_mesh, tuple(hip), side * swing))
        shoulder = np.array([side * 0.2 * s, leg + torso * 0.92, 0.0])
        hand = shoulder + [side * 0.03, -0.6 * s, 0.0]
        arm = rod(shoulder, hand, 0.045 * s, 8).apply_translation(-shoulder)
        limbs.append(Limb(arm, tuple(shoulder), -side * swing))
    top = leg + torso * 0.92  # the shoulders' height
    chest = rod([0, leg + 0.05 * s, 0], [0, top, 0], 0.15 * s, 16)
    chest.apply_scale([1.2, 1.0, 0.7])  # wider than deep (the scale keeps its axis at x = z = 0)
    shoulders = trimesh.creation.capsule(height=0.32 * s, radius=0.065 * s, count=[10, 8])
    shoulders.apply_transform(T.rotation_matrix(np.pi / 2, [0, 1, 0]))  # along x
    shoulders.apply_scale([1.0, 1.0, 0.9]).apply_translation([0, top, 0])
    chest = merge([chest, shoulders])
    hips = trimesh.creation.capsule(height=0.12 * s, radius=0.14 * s, count=[12, 8])
    hips.apply_transform(T.rotation_matrix(np.pi / 2, [1, 0, 0]))  # trimesh's axis is z: up
    hips.apply_scale([1.15, 1.0, 0.75])
    hips.apply_translation([0, leg + 0.02 * s, 0])
    head_at = np.array([0, leg + torso + 0.14 * s, 0])
    head = trimesh.creation.icosphere(subdivisions=2, radius=0.11 * s)
    head.apply_scale([0.85, 1.0, 1.0]).apply_translation(head_at)
    neck = rod([0, top, 0], head_at, 0.05 * s, 8)
    hair = trimesh.creation.icosphere(subdivisions=2, radius=0.118 * s)
    hair.apply_scale([0.88, 1.0, 1.02]).apply_translation(head_at + [0, 0.015 * s, -0.012 * s])
    hair.update_faces(hair.triangles_center[:, 2] < head_at[2] + 0.03 * s)  # the back and top
    hair.update_faces(hair.triangles_center[:, 1] > head_at[1] - 0.06 * s)
    hair.remove_unreferenced_vertices()
    parts = {"jacket": chest, "trousers": hips, "skin": merge([head, neck]), "hair": hair}
    return parts, limbs, {"height": height}


def wheel(radius: float, spokes: int = 12) -> trimesh.Trimesh:
    """A bicycle wheel in the y-z plane about the origin: a thin rim, a hub and ``spokes``
    rods (what shows a wheel turning, and bends under a rolling shutter)."""
    rim = trimesh.creation.annulus(r_min=radius - 0.035, r_max=radius, height=0.04, sections=28)
    rim.apply_transform(T.rotation_matrix(np.pi / 2, [0, 1, 0]))
    parts = [rim, rod([-0.04, 0, 0], [0.04, 0, 0], 0.03)]
    for a in np.arange(spokes) * 2 * np.pi / spokes:
        parts.append(
            rod([0, 0, 0], (radius - 0.03) * np.array([0, np.cos(a), np.sin(a)]), 0.004, 4)
        )
    return merge(parts)


def cyclist(
    rng: np.random.Generator,
) -> tuple[trimesh.Trimesh, trimesh.Trimesh, trimesh.Trimesh, list[Limb], dict]:
    """(frame, rider, head, wheels, dims): a frame, a seated rider (clothes), the rider's
    head and two spoked wheels that roll with the distance travelled (`Limb`); facing +z."""
    r = rng.uniform(0.33, 0.36)
    base = 1.05
    wheels = [Limb(wheel(r), (0.0, r, z), roll=1 / r) for z in (-base / 2, base / 2)]
    seat, bar = np.array([0, r + 0.55, -0.15]), np.array([0, r + 0.6, 0.35])
    crank = np.array([0, r, 0.0])
    frame = [
        rod(seat, crank, 0.018),
        rod(crank, [0, r, base / 2], 0.015),
        rod(seat, [0, r, -base / 2], 0.015),
        rod(bar, [0, r, base / 2], 0.018),
        rod(seat, bar, 0.018),
        rod(bar - [0.25, 0, 0], bar + [0.25, 0, 0], 0.012),
    ]
    bike = merge(frame)
    rider_parts = [
        rod(seat + [0, 0.05, 0], seat + [0, 0.6, 0.25], 0.15, 10),  # torso leaning forward
        rod(seat + [0.1, 0, 0], crank + [0.12, 0.1, 0.1], 0.06, 8),
        rod(seat - [0.1, 0, 0], crank - [0.12, -0.1, 0.1], 0.06, 8),
        rod(seat + [0.18, 0.5, 0.2], bar + [0.22, 0, 0], 0.04, 6),
        rod(seat - [0.18, -0.5, -0.2], bar - [0.22, 0, 0], 0.04, 6),
    ]
    head = trimesh.creation.icosphere(subdivisions=2, radius=0.11).apply_translation(
        seat + [0, 0.78, 0.33]
    )
    return bike, merge(rider_parts), head, wheels, {"height": float(seat[1] + 0.9)}
