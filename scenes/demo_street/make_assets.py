"""Regenerate the demo street's textures and meshes (deterministic; outputs are committed).

    python scenes/demo_street/make_assets.py

Textures are procedural (numpy); meshes are built with trimesh.  All assets are
original to rssim (BSD-3-Clause, like the code).
"""

from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

HERE = Path(__file__).resolve().parent
rng = np.random.default_rng(2026)


def save(name, rgb):
    Image.fromarray(np.clip(rgb * 255, 0, 255).astype(np.uint8)).save(HERE / name, optimize=True)


def blur(a, r=1):
    out = a.copy()
    for ax in (0, 1):
        out = sum(np.roll(out, s, axis=ax) for s in range(-r, r + 1)) / (2 * r + 1)
    return out


def asphalt():
    """256 x 1024 road: grainy asphalt, white edge lines, dashed centre line."""
    h, w = 1024, 256
    grain = blur(rng.random((h, w)), 1) * 0.12 + rng.random((h, w)) * 0.06
    base = 0.16 + grain
    img = np.stack([base, base, base * 1.03], -1)
    for x0 in (10, w - 18):  # solid edge lines
        img[:, x0 : x0 + 8] = 0.85
    dash = (np.arange(h) // 64) % 2 == 0
    img[dash, w // 2 - 4 : w // 2 + 4] = 0.9
    save("asphalt.png", img)


def pavement():
    """256 x 256 paving slabs with dark joints."""
    n = 256
    y, x = np.mgrid[:n, :n]
    joints = ((x % 64) < 3) | ((y % 64) < 3)
    tone = 0.45 + 0.08 * rng.random((4, 4))[(y // 64) % 4, (x // 64) % 4]
    img = tone + blur(rng.random((n, n)), 1) * 0.08
    img[joints] = 0.22
    save("pavement.png", np.stack([img, img * 0.97, img * 0.92], -1))


def facade(name, wall, seed):
    """512 x 512 facade: 4 x 4 windows with frames and random lit/blind states."""
    r = np.random.default_rng(seed)
    n = 512
    img = np.ones((n, n, 3)) * wall + (blur(r.random((n, n)), 2)[..., None] - 0.5) * 0.08
    for i in range(4):
        for j in range(4):
            y0, x0 = 40 + i * 120, 40 + j * 120
            img[y0 - 6 : y0 + 86, x0 - 6 : x0 + 56] = 0.85  # frame
            glass = np.array([0.12, 0.16, 0.22]) + r.random() * 0.15
            img[y0 : y0 + 80, x0 : x0 + 50] = glass
            img[y0 + 38 : y0 + 42, x0 : x0 + 50] = 0.8  # transom
    save(name, img)


def car_mesh():
    """A simple car: body, cabin and four wheels, 4.2 m long, origin on the ground."""
    body = trimesh.creation.box(extents=[1.8, 0.7, 4.2])
    body.apply_translation([0, 0.65, 0])
    cabin = trimesh.creation.box(extents=[1.6, 0.55, 2.2])
    cabin.apply_translation([0, 1.27, -0.2])
    wheels = []
    for x in (-0.85, 0.85):
        for z in (-1.35, 1.35):
            w = trimesh.creation.cylinder(radius=0.33, height=0.25, sections=24)
            w.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
            w.apply_translation([x, 0.33, z])
            wheels.append(w)
    trimesh.util.concatenate([body, cabin]).export(HERE / "car_body.obj")
    trimesh.util.concatenate(wheels).export(HERE / "car_wheels.obj")


if __name__ == "__main__":
    asphalt()
    pavement()
    facade("facade_a.png", np.array([0.55, 0.42, 0.33]), 1)
    facade("facade_b.png", np.array([0.62, 0.60, 0.55]), 2)
    facade("facade_c.png", np.array([0.35, 0.38, 0.45]), 3)
    car_mesh()
