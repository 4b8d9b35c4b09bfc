"""Street dimensions, pose maths and Mitsuba XML snippets of the procedural street (no drjit).

World axes are Mitsuba's (y up).  `pose` builds a 4x4 from rotation, position and scale;
the snippet functions return XML text for shapes, transforms and materials.
"""

from __future__ import annotations

import re

import numpy as np

from ...description.ego_motion import rotation_x as rot_x  # noqa: F401 (re-exported for the street)
from ...description.ego_motion import rotation_y as rot_y  # noqa: F401
from ...description.ego_motion import rotation_z as rot_z  # noqa: F401

#: metres: a traffic lane, a parking strip, a sidewalk's width, a curb's height, a storey
LANE_WIDTH, PARKING, SIDEWALK, CURB, STOREY = 3.5, 2.4, 3.0, 0.15, 3.2


def pose(rot: np.ndarray, pos, scale=(1.0, 1.0, 1.0)) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rot @ np.diag(scale)
    m[:3, 3] = pos
    return m


def draw(rng, r) -> float:
    """A float drawn uniformly from the config range ``r = (low, high)``."""
    return float(rng.uniform(r[0], r[1]))


def draw_count(rng, r) -> int:
    """An integer drawn uniformly from the inclusive config range ``r``."""
    return int(rng.integers(int(r[0]), int(r[1]) + 1))


# --------------------------------------------------------------------------- XML helpers


def matrix_xml(m: np.ndarray) -> str:
    return '<matrix value="' + " ".join(f"{v:.6g}" for v in np.asarray(m).ravel()) + '"/>'


def static(m) -> str:
    return f'<transform name="to_world">{matrix_xml(m)}</transform>'


def animated(times, mats) -> str:
    keys = "".join(
        f'\n      <transform time="{t:.5f}">{matrix_xml(m)}</transform>'
        for t, m in zip(times, mats)
    )
    return f'<animation name="to_world">{keys}\n    </animation>'


def rgb(c) -> str:
    return ", ".join(f"{v:.3f}" for v in c)


def diffuse(c) -> str:
    return f'<bsdf type="diffuse"><rgb name="reflectance" value="{rgb(c)}"/></bsdf>'


_RGB = re.compile(r'<rgb name="(\w+)" value="([^"]+)"/>')


def colour_slot(bsdf: str, palette: str = "{palette}") -> tuple[str, tuple[float, ...] | None]:
    """A BSDF with one RGB colour -> (the same BSDF reading that colour from the bitmap
    ``palette`` at the shape's texture coordinates, the colour); any other BSDF -> (itself,
    None).  What lets static parts that differ only in colour share one shape
    (`batching.StaticBatch`: a float palette, one texel per part, looked up unfiltered).
    A bitmap rather than a vertex attribute: plastics need their texture's mean."""
    found = _RGB.findall(bsdf)
    if len(found) != 1:
        return bsdf, None
    name, value = found[0]
    lookup = (
        f'<texture type="bitmap" name="{name}"><string name="filename" value="assets/{palette}"/>'
        '<string name="filter_type" value="nearest"/></texture>'
    )
    colour = tuple(float(v) for v in value.split(","))
    return _RGB.sub(lambda _: lookup, bsdf), colour


def to_uv(su: float = 1.0, sv: float = 1.0) -> str:
    """A bitmap's uv transform that repeats it su x sv times over a shape's uv square, its
    first image row at the top: Mitsuba's bitmap puts row 0 at v = 0, and a rectangle's v
    runs up its +y, so without the flip every poster, sign and window stood upside down."""
    return f'<transform name="to_uv"><scale x="{su:.4g}" y="{-sv:.4g}"/></transform>'


def textured(name: str, su: float = 1.0, sv: float = 1.0) -> str:
    return (
        f'<bsdf type="diffuse"><texture type="bitmap" name="reflectance">'
        f'<string name="filename" value="assets/{name}"/>{to_uv(su, sv)}</texture></bsdf>'
    )


def glossy(c, alpha: float | None = None) -> str:
    if alpha is None:
        return f'<bsdf type="plastic"><rgb name="diffuse_reflectance" value="{rgb(c)}"/></bsdf>'
    return (
        f'<bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="{rgb(c)}"/>'
        f'<float name="alpha" value="{alpha:.3f}"/></bsdf>'
    )


def metal(material: str, alpha: float) -> str:
    return (
        f'<bsdf type="roughconductor"><string name="material" value="{material}"/>'
        f'<float name="alpha" value="{alpha:.3f}"/></bsdf>'
    )


def shape(kind: str, transform: str, bsdf: str, sid: str | None = None, extra: str = "") -> str:
    ident = f' id="{sid}"' if sid else ""
    return f'  <shape type="{kind}"{ident}>\n    {extra}{transform}\n    {bsdf}\n  </shape>'


# --------------------------------------------------------------------------- the builder


def alpha_cut(colour: str, opacity: str, repeat: float = 1.0, filtered: bool = False) -> str:
    """A two-sided diffuse BSDF textured with ``colour`` and cut out by ``opacity`` (grey
    PNG, 1 = solid), both repeated ``repeat`` times over the shape's uv square: leaves,
    fences, clouds.  Hard cut-outs (leaves) look the opacity up without filtering."""
    uv = to_uv(repeat, repeat)
    lookup = "" if filtered else '<string name="filter_type" value="nearest"/>'
    return (
        f'<bsdf type="mask"><texture type="bitmap" name="opacity">'
        f'<string name="filename" value="assets/{opacity}"/><boolean name="raw" value="true"/>'
        f"{lookup}{uv}</texture>"
        f'<bsdf type="twosided"><bsdf type="diffuse"><texture type="bitmap" name="reflectance">'
        f'<string name="filename" value="assets/{colour}"/>{uv}</texture></bsdf></bsdf></bsdf>'
    )
