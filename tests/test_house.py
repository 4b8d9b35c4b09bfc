"""The house rules of the code itself: layers, import graph, one home for shared facts."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from rssim_testing import ROOT

PACKAGES = ("rssim", "jcd", "strictconf", "folderlock")
#: modules allowed past ~400 lines, and why
LONG_MODULES: dict[str, str] = {}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """Project modules ``name`` imports anywhere in its body (function-level included)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        for t in targets:
            while t and t not in modules:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def test_no_import_cycle_and_jcd_stays_independent():
    modules = _modules()
    graph = {m: _imports(m, p, modules) for m, p in modules.items()}
    # a package's __init__ importing its own submodules is not a cycle of the layers
    graph = {m: {t for t in deps if not t.startswith(m + ".")} for m, deps in graph.items()}
    assert not [
        m
        for m, deps in graph.items()
        if m.startswith("jcd") and any(d.startswith("rssim") for d in deps)
    ]
    # the shared config reader stands below both
    assert not [
        m
        for m, deps in graph.items()
        if m.startswith(("strictconf", "folderlock"))
        and any(d.startswith(("rssim", "jcd")) for d in deps)
    ]
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for d in graph[m]:
            if state.get(d) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(d) :] + [d]))
            if d not in state:
                visit(d, stack + [d])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [m])


#: rssim's layers, lowest first (rssim/__init__.py): a module may import its own layer
#: and the ones before it
LAYERS = (
    ("rssim", "rssim.errors", "rssim.layout", "rssim.colour"),
    ("rssim.description",),
    ("rssim.io", "rssim.denoise"),
    ("rssim.variant", "rssim.backend"),
    ("rssim.render_job",),
    ("rssim.dataset",),
    ("rssim.commands", "rssim.cli", "rssim.__main__"),
)


def _layer(module: str) -> int:
    best = max(
        (p for layer in LAYERS for p in layer if module == p or module.startswith(p + ".")), key=len
    )
    return next(i for i, layer in enumerate(LAYERS) if best in layer)


def test_layers_import_only_downwards():
    modules = _modules()
    wrong = [
        (m, d)
        for m, p in modules.items()
        if m.startswith("rssim")
        for d in _imports(m, p, modules)
        if d.startswith("rssim") and _layer(d) > _layer(m)
    ]
    assert not wrong, wrong


def test_description_layer_imports_no_renderer():
    """rssim.description (timing, camera, motion, scene XML, gt kinds, flicker) is plain
    Python + numpy: it must load and validate scenes without drjit or Mitsuba."""
    names = sorted(m for m in _modules() if m.startswith("rssim.description"))
    code = (
        "import sys, importlib\n"
        f"for m in {names!r}: importlib.import_module(m)\n"
        "from rssim.description.scene import load_scene_description\n"
        f"load_scene_description({str(ROOT / 'scenes' / 'demo_street' / 'demo_street.xml')!r})\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('drjit', 'mitsuba')]\n"
        "assert not bad, bad\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_modules_readable_in_one_sitting():
    """At most 500 lines as ruff formats them (100 columns, one argument a line when a
    call does not fit: about what 420 lines at 120 columns were)."""
    long = {m: len(p.read_text().splitlines()) for m, p in _modules().items()}
    too_long = {m: n for m, n in long.items() if n > 500 and m not in LONG_MODULES}
    assert not too_long, too_long


def test_docs_sensor_table_is_the_schema():
    from rssim.description.sensor_params import markdown_table

    assert markdown_table() in (ROOT / "docs" / "rendering.md").read_text(), (
        "run tools/update_sensor_table.py"
    )


def test_public_names():
    import jcd

    assert jcd.JCD.__name__ == "JCD" and jcd.JCDConfig().width == 1.0


def test_the_gpu_check_skips_in_one_line_without_cuda():
    """benchmarks/gpu_check.py (make gpu-check) on a machine without CUDA: one line, exit 0,
    a JSON last line that says it skipped (where CUDA is usable it runs instead)."""
    import json

    from rssim.variant import usable_variants

    if "cuda_ad_rgb" in usable_variants():
        pytest.skip("CUDA is usable here: the check runs rather than skips")
    p = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "gpu_check.py")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0
    assert p.stderr.strip().splitlines() == [p.stderr.strip()] and "skipped" in p.stderr
    assert json.loads(p.stdout.strip().splitlines()[-1])["skipped"] is True


def test_the_published_model_imports_no_corrector():
    """jcd/model.py is JCD as published: neither it nor anything it imports, at any depth,
    is the correctors' module (they build on it, never the other way)."""
    modules = _modules()
    seen: set[str] = set()
    todo = ["jcd.model"]
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo += _imports(name, modules[name], modules)
    assert "jcd.correctors" not in seen, sorted(seen)


def test_docs_hold_text_and_pictures_only():
    """Study outputs (tables, weights) live in experiments/, configs in configs/: docs/ is
    the write-ups and their pictures."""
    other = [
        str(p.relative_to(ROOT))
        for p in (ROOT / "docs").rglob("*")
        if p.is_file() and p.suffix not in (".md", ".png", ".jpg", ".svg")
    ]
    assert not other, other


def _readme_examples() -> list[str]:
    """Every `rssim ...` / `jcd ...` command line the README shows, in code blocks
    (continued lines joined) or inline with arguments, its ``[optional]`` parts left out
    (a synopsis's required part must parse too)."""
    import re

    text = (ROOT / "README.md").read_text()
    found = []
    for block in re.findall(r"```\n(.*?)```", text, re.S):
        joined = re.sub(r"\\\n\s*|\n(?=\s{2,}\S)", " ", block)
        found += [ln.split("  #")[0].strip() for ln in joined.splitlines()]
    found += re.findall(r"`((?:rssim|jcd) [^`]+)`", re.sub(r"\s*\n\s*", " ", text))
    commands = [re.sub(r"\s*\[[^\]]*\]", "", c).strip() for c in found]
    return [c for c in commands if c.split(" ")[0] in ("rssim", "jcd") and len(c.split()) > 2]


def test_every_readme_command_example_parses():
    """What a newcomer copies from the README is a command line each CLI accepts."""
    import shlex

    from jcd.cli import build_parser as jcd_parser
    from rssim.cli import build_parser as rssim_parser

    examples = _readme_examples()
    assert len(examples) >= 6, examples
    for command in examples:
        prog, *argv = shlex.split(command)
        parser = rssim_parser() if prog == "rssim" else jcd_parser()
        try:
            parser.parse_args(argv)
        except SystemExit:
            pytest.fail(f"README: {command!r} does not parse")


def test_relative_links_of_the_docs_resolve():
    """README, docs/, benchmarks/ and experiments/ pages link to files that exist."""
    import re

    pages = [ROOT / "README.md", ROOT / "benchmarks" / "README.md"]
    pages += [*(ROOT / "docs").glob("*.md"), *(ROOT / "experiments").rglob("*.md")]
    broken = [
        f"{page.relative_to(ROOT)}: {link}"
        for page in pages
        for link in re.findall(r"\]\(([^)#\s]+)", page.read_text())
        if not link.startswith("http") and not (page.parent / link).exists()
    ]
    assert not broken, broken


def test_no_two_classes_share_a_name():
    """A class name says which thing it is: one module-level class of each name in rssim,
    jcd and strictconf."""
    from collections import defaultdict

    where = defaultdict(list)
    for name, path in _modules().items():
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.ClassDef):
                where[node.name].append(name)
    assert not {k: v for k, v in where.items() if len(v) > 1}
