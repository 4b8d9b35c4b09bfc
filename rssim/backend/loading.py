"""Loading a description's XML into Mitsuba, with Mitsuba's errors as one line."""

from __future__ import annotations

import re

import mitsuba as mi

from ..description.scene import SceneDesc
from ..errors import RssimError
from .mesh_normals import make_normals_deterministic


def load_mitsuba_scene(
    desc: SceneDesc, xml: str | None = None, optimize: bool | None = None
) -> mi.Scene:
    """mi.load_string on the description's XML (or ``xml``, a part of it:
    `rssim.description.scene_split`), with Mitsuba's errors as one line."""
    if optimize is None:
        # Mitsuba's load-time optimisation merges meshes whose BSDFs are identical into
        # one mesh, which would weld a moving object to static (or other moving) ones.
        optimize = not desc.objects
    try:
        scene = mi.load_string(desc.xml if xml is None else xml, optimize=optimize)
    except Exception as e:  # Mitsuba raises RuntimeError with multi-line text
        lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
        msg = "; ".join(lines)
        # A Python plugin (flicker) raised: keep its exception line, not the traceback.
        msg = re.sub(
            r"Traceback \(most recent call last\):.*File [^;]*?, in [^;]*?[; ]+(?=\w+(Error|Exception))",
            "",
            msg,
        )
        # Mitsuba's own locations refer to the in-memory string; drop them.
        msg = msg.replace("While loading string", "while loading").replace(
            "Error while loading string", "error while loading"
        )
        raise RssimError(f"{desc.path}: Mitsuba rejected the scene: {msg}")
    params = mi.traverse(scene)
    if make_normals_deterministic(params):
        params.update()
    return scene
