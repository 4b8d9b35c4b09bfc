"""Buildings and colours of the procedural street (#25, the glance test): blocks with
textured end walls, relief and a second row behind; colours from real palettes."""

from __future__ import annotations

import numpy as np

from rssim_testing import ROOT

TINY = ROOT / "tests" / "data" / "tiny_generate.toml"


def _wall_quads(scene):
    """(corners (4, 3), face normal) of every wall quad in a street's wall meshes."""
    out = []
    for a in scene.assets:
        if a.name.startswith("walls_"):
            v = a.data.vertices.reshape(-1, 4, 3)
            for q in v:
                n = np.cross(q[1] - q[0], q[2] - q[0])
                out.append((q, n / np.linalg.norm(n)))
    return out


def _blocks(scene):
    """(x0, x1, z0, z1, h) of every block box (boxes taller than 5 m in the block meshes)."""
    out = []
    for a in scene.assets:
        if a.name.startswith("blocks_"):
            for part in a.data.split(only_watertight=False):
                lo, hi = part.bounds
                if hi[1] - lo[1] > 5 and np.isclose(lo[1], 0):
                    out.append((lo[0], hi[0], lo[2], hi[2], hi[1]))
    return out


def test_every_block_has_textured_end_walls_and_a_row_behind(tmp_path):
    """Each block of the front rows gets a textured quad on its street wall (facing the
    road) and on both end walls (facing -z and +z), each as wide and as tall as that face;
    the blocks of the second row stand wholly behind the front rows' deepest back wall."""
    from rssim.dataset.config import load_config
    from rssim.dataset.procedural.snippets import SIDEWALK
    from rssim.dataset.procedural.street import _Builder

    builder = _Builder(load_config(TINY), 7, merge_static=False)  # each part its own asset
    scene = builder.build(7)
    half = builder.road.half
    blocks = _blocks(scene)
    front = [b for b in blocks if min(abs(b[0]), abs(b[1])) < half + SIDEWALK + 3.01]
    back = [b for b in blocks if b not in front]
    assert len(front) == scene.summary["buildings"] and back
    quads = _wall_quads(scene)
    for x0, x1, z0, z1, h in front:
        side = np.sign(x0 + x1)
        road_face = x0 if side > 0 else x1
        faces = (
            ((road_face - side * 0.01, (z0 + z1) / 2), [-side, 0, 0], z1 - z0),
            (((x0 + x1) / 2, z0 - 0.01), [0, 0, -1], x1 - x0),
            (((x0 + x1) / 2, z1 + 0.01), [0, 0, 1], x1 - x0),
        )
        for (cx, cz), normal, width in faces:
            match = [q for q, n in quads if np.allclose(q.mean(0)[[0, 2]], [cx, cz], atol=1e-6)]
            assert len(match) == 1, (cx, cz)
            q = match[0]
            n = np.cross(q[1] - q[0], q[2] - q[0])
            np.testing.assert_allclose(n / np.linalg.norm(n), normal, atol=1e-9)
            assert np.isclose(np.linalg.norm(q[1] - q[0]), width)
            assert np.isclose(q[:, 1].min(), 0) and np.isclose(q[:, 1].max(), h)
    deepest = max(max(abs(b[0]), abs(b[1])) for b in front)
    for x0, x1, *_ in back:
        assert min(abs(x0), abs(x1)) > deepest


def test_a_wall_mesh_renders_as_the_textured_rectangle_it_replaces(tmp_path, variant):
    """`Batches.wall`'s quad (an OBJ, one BSDF per look) shows its texture where a Mitsuba
    rectangle under ``textured(texture, width / tile_w, height / tile_h)`` showed it:
    upright, not mirrored, repeated at the tile's size (the same image to float rounding)."""
    import mitsuba as mi

    from rssim.dataset.procedural import assets as A
    from rssim.dataset.procedural.buildings import Batches
    from rssim.dataset.procedural.snippets import pose, rot_y, shape, static, textured

    texture = np.zeros((32, 48, 3))
    texture[:, :, 0] = np.linspace(0, 1, 48)[None]  # red grows to the right
    texture[:8, :, 2] = 1.0  # a blue band along the top
    (tmp_path / "assets").mkdir()
    A.save_png(tmp_path / "assets" / "t.png", texture)
    width, height, tile, facing = 3.0, 2.0, (1.3, 0.9), 0.7
    batch = Batches()
    batch.wall((0.2, 0.1), width, height, facing, ("t.png", None, tile))

    class Sink:  # the street builder's part that `emit` uses
        def __init__(self):
            self.shapes = []

        def mesh(self, name, mesh):
            A.save_mesh(tmp_path / "assets" / name, mesh)
            return f'<string name="filename" value="assets/{name}"/>\n    '

    sink = Sink()
    batch.emit(sink)
    rect = shape(
        "rectangle",
        static(pose(rot_y(facing), [0.2, height / 2, 0.1], [width / 2, height / 2, 1])),
        textured("t.png", width / tile[0], height / tile[1]),
    )
    eye = np.array([0.2, 1.0, 0.1]) + 4 * np.array([np.sin(facing), 0, np.cos(facing)])
    images = []
    for wall in (sink.shapes[0], rect):
        xml = f"""<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="2"/></integrator>
  <sensor type="perspective"><float name="fov" value="70"/>
    <transform name="to_world">
      <lookat origin="{eye[0]}, {eye[1]}, {eye[2]}" target="0.2, 1.0, 0.1" up="0, 1, 0"/>
    </transform>
    <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="36"/>
      <rfilter type="box"/></film></sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
{wall}
</scene>"""
        (tmp_path / "s.xml").write_text(xml)
        images.append(np.array(mi.render(mi.load_file(str(tmp_path / "s.xml")), seed=3)))
    mesh_img, rect_img = images
    assert rect_img[..., 2].max() > 0.5 and rect_img[..., 0].std() > 0.05  # the texture shows
    # the same image but at silhouette pixels and float rounding of the uvs (measured: mean
    # 5e-5, 99th percentile 1.4e-3); a mirrored or flipped texture differs by ~0.1 on average
    diff = np.abs(mesh_img - rect_img)
    assert diff.mean() < 3e-4 and np.percentile(diff, 99) < 5e-3, diff.mean()


def test_pitched_roofs_sit_on_low_blocks(tmp_path):
    """Every roof (a prism in the block meshes) has its eaves at the top of one block
    lower than PITCHED_BELOW and lies over it; some low blocks have none."""
    from rssim.dataset.config import load_config
    from rssim.dataset.procedural.buildings import PITCHED_BELOW
    from rssim.dataset.procedural.street import build_street

    roofs = blocks = 0
    for seed in (1, 2, 3):
        scene = build_street(load_config(TINY), seed, merge_static=False)
        boxes = _blocks(scene)
        for a in scene.assets:
            if not a.name.startswith("blocks_"):
                continue
            for part in a.data.split(only_watertight=False):
                if len(part.vertices) != 6:  # boxes have 8
                    continue
                (lx, ly, lz), (hx, _, hz) = part.bounds
                under = [
                    b
                    for b in boxes
                    if abs(b[4] - ly) < 1e-6 and lx < b[0] < b[1] < hx and lz < b[2] < b[3] < hz
                ]
                assert len(under) == 1, a.name
                assert under[0][4] < PITCHED_BELOW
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
