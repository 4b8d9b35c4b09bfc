"""A scene's XML with Mitsuba 3's file semantics applied, as one tree (no drjit).

rssim reads scenes itself (its own additions, ``<animation>`` and ``rolling_shutter``,
are not Mitsuba's) and hands Mitsuba one self-contained XML string.  `read_scene_tree`
therefore applies the parts of Mitsuba's parser that concern *files*, the way Mitsuba
3.9 does (src/core/parser.cpp), and leaves everything else -- parsing values, ``<ref>``
and ``<alias>`` resolution, plugin instantiation -- to Mitsuba:

* ``<include filename="...">`` anywhere: resolved like Mitsuba (the including file's
  folder first, then the search folders it inherited), inlined recursively (a ``scene``
  root's children replace the include, another root replaces it whole), cycles and too
  deep nesting refused;
* ``<path value="...">`` (children of a file's root): a search folder for that file's
  later includes and for asset files, resolved relative to the declaring file;
* ``<default name value>`` and ``$name``: substituted in document order, includes
  included; the first declaration wins and ``-D`` overrides win over all;
* ``version``: every file has its own; elements of files older than 2.0.0 get Mitsuba's
  upgrade (camelCase parameter names to snake_case, diffuse's diffuse_reflectance to
  reflectance, uoffset/voffset/uscale/vscale to a to_uv transform), and the merged tree
  is version 3.0.0;
* asset file names (``<string name="filename">``, ``<spectrum filename>``) made absolute
  from the root file's search folders, then the element's own file's -- never the
  working directory, so a render does not depend on where it was started.

Ids must be unique across all files (as in Mitsuba); messages name the file and line of
the element at fault, included files included.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from ..errors import RssimError
from .mitsuba_xml import describe, parse_xml

MAX_INCLUDE_DEPTH = 15  # Mitsuba's ParserConfig.max_include_depth
#: how deep elements may nest (a scene is a few levels; 5,000 raised RecursionError)
MAX_NESTING = 100
UPGRADED_VERSION = "3.0.0"
_PARAM = re.compile(r"(?<!\\)\$([A-Za-z_][A-Za-z0-9_]*)")
_UV_KEYS = ("uoffset", "voffset", "uscale", "vscale")


def _version(text: str) -> tuple[int, ...]:
    try:
        parts = tuple(int(p) for p in text.strip().split("."))
    except ValueError:
        parts = ()
    if not 1 <= len(parts) <= 3:
        raise ValueError(text)
    return parts + (0,) * (3 - len(parts))


def camel_to_snake(name: str) -> str:
    """Mitsuba's upgrade rule: ``fovAxis`` -> ``fov_axis``, ``intIOR`` -> ``int_ior``."""
    out, i = [], 0
    while i < len(name):
        c = name[i]
        if i > 0 and name[i - 1].islower() and c.isupper():
            out.append("_" + c.lower())
            while i + 1 < len(name) and name[i + 1].isupper():
                i += 1
                out.append(name[i].lower())
        else:
            out.append(c)
        i += 1
    return "".join(out)


class _Reader:
    def __init__(self, root_file: Path, defines: dict[str, str]):
        self.root_file = root_file
        self.overrides = {k: str(v) for k, v in defines.items()}
        self.values: dict[str, str] = dict(self.overrides)
        self.declared: set[str] = set()
        self.dirs_of: dict[int, list[Path]] = {}  # id(element) -> its file's search folders
        self.root_dirs: list[Path] = []
        self.old: list[ET.Element] = []  # elements of files older than 2.0.0
        self.files: list[Path] = []  # every file read, the root first

    # ---- one file ----------------------------------------------------------------------
    def read(
        self, path: Path, inherited: list[Path], stack: tuple[Path, ...], include=None
    ) -> ET.Element:
        if len(stack) > MAX_INCLUDE_DEPTH:
            raise RssimError(
                f"{describe(stack[-1], include)}: includes nest deeper than {MAX_INCLUDE_DEPTH}"
            )
        root = parse_xml(path)
        self.files.append(path)
        if "version" not in root.attrib:
            raise RssimError(f"{describe(path, root)}: missing version attribute")
        try:
            old = _version(root.attrib["version"]) < (2, 0, 0)
        except ValueError:
            raise RssimError(
                f"{describe(path, root)}: invalid version number {root.attrib['version']!r}"
            )
        dirs = [path.parent, *inherited]
        if not stack:
            self.root_dirs = dirs
        self._walk(root, path, dirs, (*stack, path), old, is_root=True)
        return root

    def _walk(
        self,
        el: ET.Element,
        path: Path,
        dirs: list[Path],
        stack,
        old: bool,
        is_root: bool = False,
        depth: int = 0,
    ):
        if depth > MAX_NESTING:
            raise RssimError(f"{describe(path, el)}: elements nest deeper than {MAX_NESTING}")
        self._substitute(el, path)
        self.dirs_of[id(el)] = dirs
        if old:
            self.old.append(el)
        for child in list(el):
            if child.tag == "default":
                self._substitute(child, path)
                self._default(child, path)
                el.remove(child)
            elif child.tag == "path":
                self._substitute(child, path)
                if not is_root:
                    raise RssimError(
                        f"{describe(path, child)}: <path> can only be a child of the root element"
                    )
                dirs.insert(0, self._search_folder(child, path, dirs))
                el.remove(child)
            elif child.tag == "include":
                self._substitute(child, path)
                self._include(el, child, path, dirs, stack)
            else:
                self._walk(child, path, dirs, stack, old, depth=depth + 1)

    def _include(
        self, parent: ET.Element, inc: ET.Element, path: Path, dirs: list[Path], stack
    ) -> None:
        name = inc.attrib.get("filename")
        if not name:
            raise RssimError(f"{describe(path, inc)}: <include> needs a filename")
        target = _resolve(name, dirs)
        if target is None:
            raise RssimError(f"{describe(path, inc)}: included file not found: {name}")
        if target in stack:
            chain = " -> ".join(p.name for p in (*stack[stack.index(target) :], target))
            raise RssimError(f"{describe(path, inc)}: include cycle ({chain})")
        try:
            sub = self.read(target, list(dirs), stack, inc)
        except RssimError as e:  # say where the file was included from (#37)
            where = f"included from {describe(path, inc)}"
            raise RssimError(str(e) if where in str(e) else f"{e} ({where})") from None
        at = list(parent).index(inc)
        parent.remove(inc)
        if sub.tag == "scene":
            for k, c in enumerate(list(sub)):
                parent.insert(at + k, c)
        else:  # an object file (a film, a bsdf): it takes the include's place and name
            sub.attrib.pop("version")
            if "name" in inc.attrib:
                sub.attrib["name"] = inc.attrib["name"]
            parent.insert(at, sub)

    def _search_folder(self, el: ET.Element, path: Path, dirs: list[Path]) -> Path:
        value = el.attrib.get("value", "")
        folder = Path(value)
        found = folder if folder.is_absolute() else _resolve(value, dirs, folders=True)
        if found is None or not found.is_dir():
            raise RssimError(f"{describe(path, el)}: <path> folder not found: {value}")
        return found

    # ---- parameters ----------------------------------------------------------------------
    def _default(self, el: ET.Element, path: Path) -> None:
        if "name" not in el.attrib or "value" not in el.attrib or not el.attrib["name"]:
            raise RssimError(f"{describe(path, el)}: <default> needs name and value")
        self.declared.add(el.attrib["name"])
        self.values.setdefault(el.attrib["name"], el.attrib["value"])

    def _substitute(self, el: ET.Element, path: Path) -> None:
        for key, raw in el.attrib.items():
            if "$" not in raw:
                continue

            def sub(m):
                if m.group(1) not in self.values:
                    raise RssimError(f"{describe(path, el)}: undefined parameter ${m.group(1)}")
                return self.values[m.group(1)]

            el.attrib[key] = _PARAM.sub(sub, raw).replace("\\$", "$")

    # ---- after all files ------------------------------------------------------------------
    def finish(self, root: ET.Element) -> None:
        for k in self.overrides:
            if k not in self.declared:
                raise RssimError(
                    f'{self.root_file}: -D {k}=...: the scene declares no <default name="{k}">'
                )
        for el in self.old:
            _upgrade_v1(el)
        if self.old:
            root.attrib["version"] = UPGRADED_VERSION
        self._check_ids(root)
        self._resolve_assets(root)

    def _check_ids(self, root: ET.Element) -> None:
        seen: dict[str, ET.Element] = {}
        for el in root.iter():
            oid = el.attrib.get("id")
            if oid is None or el.tag in ("ref", "alias"):
                continue
            if oid in seen:
                raise RssimError(
                    f"{describe(self.root_file, el)}: duplicate id {oid!r} (first at "
                    f"{describe(self.root_file, seen[oid]).split(': <')[0]})"
                )
            seen[oid] = el

    def _resolve_assets(self, root: ET.Element) -> None:
        parents = {c: p for p in root.iter() for c in p}
        for el in root.iter():
            if el.tag == "string" and el.attrib.get("name") == "filename":
                key = "value"
            elif el.tag == "spectrum" and "filename" in el.attrib:
                key = "filename"
            else:
                continue
            value = el.attrib.get(key, "")
            found = _resolve(value, [*self.root_dirs, *self.dirs_of.get(id(el), [])])
            if found is None or not found.is_file():
                owner = parents.get(el, el) if el.tag == "string" else el
                raise RssimError(f"{describe(self.root_file, owner)}: file not found: {value}")
            el.attrib[key] = str(found)


def _resolve(name: str, dirs: list[Path], folders: bool = False) -> Path | None:
    """The first existing ``dir / name`` (an absolute ``name`` as it is)."""
    p = Path(name)
    if p.is_absolute():
        return p if p.exists() else None
    for d in dirs:
        try:
            candidate = (d / p).resolve()
        except (RuntimeError, OSError):  # a symbolic link loop: nothing there to read
            continue
        if candidate.exists() and (candidate.is_dir() if folders else True):
            return candidate
    return None


def _upgrade_v1(el: ET.Element) -> None:
    """Mitsuba's upgrade of one element of a version < 2.0.0 file (parser.cpp's
    upgrade_from_v1): its children's names, diffuse_reflectance, uv offset/scale."""
    for child in el:
        if "name" in child.attrib:
            child.attrib["name"] = camel_to_snake(child.attrib["name"])
    if el.tag == "bsdf" and el.attrib.get("type") == "diffuse":
        for child in el:
            if child.attrib.get("name") == "diffuse_reflectance":
                child.attrib["name"] = "reflectance"
    uv = {c.attrib["name"]: c for c in el if c.tag == "float" and c.attrib.get("name") in _UV_KEYS}
    if uv:

        def val(k, default):
            return uv[k].attrib.get("value", default) if k in uv else default

        transform = ET.SubElement(el, "transform", {"name": "to_uv"})
        ET.SubElement(transform, "translate", {"x": val("uoffset", "0"), "y": val("voffset", "0")})
        ET.SubElement(transform, "scale", {"x": val("uscale", "1"), "y": val("vscale", "1")})
        for c in uv.values():
            el.remove(c)


def read_scene_tree(
    path: Path, defines: dict[str, str] | None = None
) -> tuple[ET.Element, list[Path]]:
    """The scene at ``path`` with includes inlined, defaults substituted, old versions
    upgraded and asset files absolute (module docstring), and every XML file read (the
    root first); one-line errors."""
    path = Path(path)
    reader = _Reader(path, defines or {})
    root = reader.read(path, [], ())
    if root.tag != "scene":
        raise RssimError(f"{describe(path, root)}: the root element must be <scene>")
    reader.finish(root)
    return root, reader.files
