"""Loading a description's XML into Mitsuba, with Mitsuba's errors as one line."""

from __future__ import annotations

import re
from contextlib import contextmanager
from pathlib import Path

import drjit as dr
import mitsuba as mi

from ..description.scene import SceneDesc
from ..errors import RssimError
from .mesh_normals import make_normals_deterministic


def _signature(text: str) -> str | None:
    """``<tag type="..." id="..." name="...">``'s identifying part, from the first element
    that opens in ``text`` (None: none, or a value still holding a $parameter)."""
    m = re.search(r"<([A-Za-z_][\w.-]*)((?:\s+[\w:.-]+\s*=\s*(?:\"[^\"]*\"|'[^']*'))*)", text)
    if m is None:
        return None
    attrs = dict(re.findall(r"([\w:.-]+)\s*=\s*[\"']([^\"']*)[\"']", m.group(2)))
    keys = [f'{k}="{attrs[k]}"' for k in ("type", "id", "name") if k in attrs]
    if any("$" in k for k in keys):
        return None
    return " ".join([m.group(1), *keys])


def _signatures(text: str) -> list[tuple[int, str]]:
    """(line, signature) of every element opening in ``text``, in order."""
    out = []
    for m in re.finditer(r"<(?![/!?])", text):
        sig = _signature(text[m.start() : m.start() + 2000])
        if sig is not None:
            out.append((text.count("\n", 0, m.start()) + 1, sig))
    return out


def source_line(desc: SceneDesc, generated: str, line: int) -> tuple[Path, int] | None:
    """The user's (file, line) of the element that opens on ``line`` of the XML rssim gave
    Mitsuba: the element with the same tag and type/id/name, at the same position among
    its look-alikes, when the scene's files hold as many of them (None: no sure match)."""
    lines = generated.splitlines()
    if not 1 <= line <= len(lines):
        return None
    sig = _signature("\n".join(lines[line - 1 :]))
    if sig is None:
        return None
    alike = [ln for ln, s in _signatures(generated) if s == sig]
    nth = sum(1 for ln in alike if ln < line)
    files = [desc.path, *desc.included]
    hits = []
    for f in files:
        try:
            hits += [(Path(f), ln) for ln, s in _signatures(Path(f).read_text()) if s == sig]
        except (OSError, UnicodeDecodeError):
            return None
    return hits[nth] if len(hits) == len(alike) and nth < len(hits) else None


@contextmanager
def enough_threads_to_load():
    """Mitsuba reads EXR files through drjit's thread pool; with one thread (``--threads
    1``, or two workers on two cores) the read waits forever for a worker."""
    n = dr.thread_count()
    dr.set_thread_count(max(n, 2))
    try:
        yield
    finally:
        dr.set_thread_count(n)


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
        with enough_threads_to_load():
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
        # Mitsuba's own locations refer to the in-memory string: name the user's line
        where = str(desc.path)
        at = re.search(r"At string \(line (\d+), col (\d+)\): ?", msg)
        if at is not None:
            found = source_line(desc, desc.xml if xml is None else xml, int(at.group(1)))
            msg = msg.replace(at.group(0), "")
            if found is not None:
                where = f"{found[0]}:{found[1]}"
        msg = msg.replace("While loading string", "while loading").replace(
            "Error while loading string", "error while loading"
        )
        raise RssimError(f"{where}: Mitsuba rejected the scene: {msg}")
    params = mi.traverse(scene)
    if make_normals_deterministic(params):
        params.update()
    return scene
