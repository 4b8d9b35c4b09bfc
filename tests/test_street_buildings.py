"""Buildings and colours of the procedural street (#25, the glance test): blocks with
textured end walls, relief and a second row behind; colours from real palettes."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from rssim_testing import ROOT

TINY = ROOT / "tests" / "data" / "tiny_generate.toml"


def _boxes_and_walls(xml: str):
    """(cubes, rectangles) of a street's XML: each (4x4 to_world, bsdf element)."""
    root = ET.fromstring(xml)
    out = {"cube": [], "rectangle": []}
    for el in root.iter("shape"):
        kind = el.get("type")
        m = el.find("transform/matrix")
        if kind in out and m is not None:
            out[kind].append((np.array(m.get("value").split(), float).reshape(4, 4), el))
    return out["cube"], out["rectangle"]


def test_every_block_has_textured_end_walls_and_a_row_behind(tmp_path):
    """Each block of the front rows gets a facade-textured rectangle on both end walls
    (normal +-z, as wide as the block is deep and as tall); the blocks of the second row
    stand wholly behind the front rows' deepest back wall."""
    from rssim.dataset.procedural.config import load_config
    from rssim.dataset.procedural.geometry import SIDEWALK
    from rssim.dataset.procedural.street import _Builder

    builder = _Builder(load_config(TINY), 7)
    scene = builder.build(7)
    cubes, rects = _boxes_and_walls(scene.xml)
    half = builder.road.half
    blocks = []  # (x0, x1, z0, z1, h) of every building box
    for m, el in cubes:
        if el.find("bsdf").get("type") != "diffuse" or el.find("bsdf/texture") is not None:
            continue
        c, s = m[:3, 3], np.diag(m[:3, :3])
        if abs(c[0]) - s[0] >= half + SIDEWALK - 1e-3 and s[1] > 2.5:  # behind the sidewalk, tall
            blocks.append((c[0] - s[0], c[0] + s[0], c[2] - s[2], c[2] + s[2], 2 * s[1]))
    front = [b for b in blocks if min(abs(b[0]), abs(b[1])) < half + SIDEWALK + 3.01]
    back = [b for b in blocks if b not in front]
    assert len(front) == scene.summary["buildings"] and back
    walls = [(m[:3, 3], m[:3, :3]) for m, el in rects if el.find("bsdf/texture") is not None]
    for x0, x1, z0, z1, h in front:
        for z_end, normal_z in ((z0, -1), (z1, 1)):
            match = [
                (c, r)
                for c, r in walls
                if abs(c[2] - (z_end + 0.01 * normal_z)) < 1e-3 and abs(c[0] - (x0 + x1) / 2) < 1e-3
            ]
            assert len(match) == 1, (x0, z_end)
            c, r = match[0]
            assert np.allclose(r[:, 2] / np.linalg.norm(r[:, 2]), [0, 0, normal_z], atol=1e-6)
            assert np.isclose(2 * np.linalg.norm(r[:, 0]), x1 - x0, rtol=1e-4)
            assert np.isclose(2 * np.linalg.norm(r[:, 1]), h, rtol=1e-4)
    deepest = max(max(abs(b[0]), abs(b[1])) for b in front)
    for x0, x1, *_ in back:
        assert min(abs(x0), abs(x1)) > deepest


def test_pitched_roofs_sit_on_low_blocks(tmp_path):
    """Every roof's eaves lie at the top of a block lower than PITCHED_BELOW, over it."""
    from rssim.dataset.procedural.buildings import PITCHED_BELOW
    from rssim.dataset.procedural.config import load_config
    from rssim.dataset.procedural.street import build_street

    roofs = blocks = 0
    for seed in (1, 2, 3):
        scene = build_street(load_config(TINY), seed)
        cubes, _ = _boxes_and_walls(scene.xml)
        tops = [(m[:3, 3], np.diag(m[:3, :3])) for m, _ in cubes]
        tops = [(c, s) for c, s in tops if s[1] > 2.5]  # blocks, not their cornices
        for a in scene.assets:
            if not a.name.startswith("roof_"):
                continue
            v = a.data.vertices
            lo, hi = v.min(0), v.max(0)
            under = [
                (c, s)
                for c, s in tops
                if abs(c[1] + s[1] - lo[1]) < 1e-3 and lo[0] < c[0] < hi[0] and lo[2] < c[2] < hi[2]
            ]
            assert len(under) == 1, a.name
            assert 2 * under[0][1][1] < PITCHED_BELOW
            roofs += 1
        blocks += scene.summary["buildings"]
    assert 0 < roofs < blocks


def test_palette_picks_follow_their_weights():
    """`pick` chooses entries in proportion to their weights (the car-paint shares within
    1.5 points over 20 000 picks), within 0.8-1.2x each entry's albedo, always in [0, 1]."""
    from rssim.dataset.procedural.palette import CAR_PAINT, CLOTHES, GROUND, STREET_PAINT, pick

    rng = np.random.default_rng(0)
    bases = np.array([c for _, c in CAR_PAINT])
    picks = np.array([pick(CAR_PAINT, rng.random(3)) for _ in range(20000)])
    assert picks.min() >= 0 and picks.max() <= 1
    # each pick's nearest entry by chromaticity and level
    ratio = picks[:, None, :] / bases[None]
    nearest = np.argmin(np.abs(np.log(ratio)).max(-1), axis=1)
    shares = np.bincount(nearest, minlength=len(bases)) / len(picks)
    weights = np.array([w for w, _ in CAR_PAINT], float)
    np.testing.assert_allclose(shares, weights / weights.sum(), atol=0.015)
    spread = ratio[np.arange(len(picks)), nearest]
    assert spread.min() > 0.8 * 0.95 - 1e-9 and spread.max() < 1.2 * 1.05 + 1e-9
    for palette in (CLOTHES, STREET_PAINT, *GROUND.values()):
        assert all(w > 0 and all(0 <= v <= 1 for v in c) for w, c in palette)
