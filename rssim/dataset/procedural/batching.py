"""Static meshes gathered into one shape per material (no drjit).

Each shape is a target of the kernel's surface-interaction dispatch and of its BSDF's
(benchmarks/HISTORY.md: per-wall rectangles cost 1.48x a pair; sharing one BSDF among
many shapes by reference saved nothing).  So every static mesh goes through
`StaticBatch.add` and the street gets one mesh shape per material: trees' wood and
leaves, cars' glass and tyres, fences, railings, bollards, the blocks' boxes and roofs
(109-124 shapes a default street became 62-83; its frames render 10-11 % faster, though
whole `rssim generate` runs gained nothing above the VM's drift, benchmarks/README.md).

Materials that differ only in one RGB colour (car paints, fence woods, block colours)
share a shape too: the colours go into a float palette (an EXR, one texel per part) that
the BSDF looks up unfiltered at each part's texture coordinates (`snippets.colour_slot`),
so each part keeps its exact colour.  Moving objects never come here: each has its own
track.
"""

from __future__ import annotations

import numpy as np
import trimesh

from . import meshes as S
from .snippets import colour_slot, shape, static

IDENTITY = static(np.eye(4))
FLAT = '<boolean name="face_normals" value="true"/>'


class StaticBatch:
    """Static meshes by material.  ``add(mesh, bsdf, flat)``: a mesh in world space, its
    BSDF's XML (`snippets`), and whether it is shaded with face normals (boxes, walls)
    rather than smoothed vertex normals (rods, cards).  ``emit`` appends one shape per
    (material, shading) to the street, in the order the materials first came.
    ``merge=False``: one shape per part under its own BSDF, as streets were before (the
    reference the batched street is tested against)."""

    def __init__(self, merge: bool = True) -> None:
        self.merge = merge
        self._parts: list[tuple[trimesh.Trimesh, str, bool, str | None]] = []
        self._primitives: list[str] = []  # unmerged: cube and cylinder shapes as they are

    def add(
        self, mesh: trimesh.Trimesh, bsdf: str, flat: bool = False, name: str | None = None
    ) -> None:
        """``name``: the part's own OBJ name when unmerged."""
        self._parts.append((mesh, bsdf, flat, name))

    def add_primitive(self, kind: str, matrix: np.ndarray, bsdf: str) -> None:
        """Mitsuba's ``cube`` ([-1, 1]^3, flat) or ``cylinder`` (open, radius 1, z from 0
        to 1; as a mesh a 24-sided tube, smooth) under the 4x4 ``matrix``.  Unmerged, it
        stays Mitsuba's own primitive."""
        if not self.merge:
            self._primitives.append(shape(kind, static(matrix), bsdf))
        elif kind == "cube":
            self.add(trimesh.creation.box(extents=(2, 2, 2)).apply_transform(matrix), bsdf, True)
        elif kind == "cylinder":
            tube = trimesh.creation.revolve(np.array([[1.0, 0.0], [1.0, 1.0]]), sections=24)
            self.add(tube.apply_transform(matrix), bsdf)
        else:
            raise ValueError(f"no mesh for a {kind!r} primitive")

    def groups(self) -> list[tuple[str | None, str, bool, list]]:
        """(unmerged part's name or None, BSDF, flat, [(mesh, colour or None)]) of each
        shape ``emit`` writes."""
        if not self.merge:
            return [(name, bsdf, flat, [(mesh, None)]) for mesh, bsdf, flat, name in self._parts]
        out: dict[tuple[str, bool], list] = {}
        for mesh, bsdf, flat, _ in self._parts:
            template, colour = colour_slot(bsdf)
            out.setdefault((template, flat), []).append((mesh, colour))
        return [(None, bsdf, flat, parts) for (bsdf, flat), parts in out.items()]

    def emit(self, street) -> None:
        for k, (own, template, flat, parts) in enumerate(self.groups()):
            mesh = S.merge(m for m, _ in parts)
            bsdf = template
            if parts[0][1] is not None:  # the colour slot: texel j holds part j's colour
                palette = np.asarray([c for _, c in parts], np.float32)[None]  # (1, N, 3)
                bsdf = template.replace("{palette}", street.texture(f"palette_{k}.exr", palette))
                u = np.concatenate(
                    [
                        np.full(len(m.vertices), (j + 0.5) / len(parts))
                        for j, (m, _) in enumerate(parts)
                    ]
                )
                mesh.visual = trimesh.visual.TextureVisuals(
                    uv=np.stack([u, np.full_like(u, 0.5)], 1)
                )
            extra = street.mesh(own or f"static_{k}.obj", mesh) + (FLAT if flat else "")
            street.shapes.append(shape("obj", IDENTITY, bsdf, extra=extra))
        street.shapes.extend(self._primitives)
