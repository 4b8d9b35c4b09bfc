"""Static parts batched into one shape per material (#36): the same street, fewer shapes."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from rssim.cli import main
from rssim_testing import ROOT

TINY = ROOT / "tests" / "data" / "tiny_generate.toml"


def _streets(seed: int, **render):
    from rssim.dataset.config import load_config
    from rssim.dataset.procedural.street import build_street

    cfg = load_config(TINY)
    cfg = dataclasses.replace(cfg, render=dataclasses.replace(cfg.render, **render))
    return build_street(cfg, seed), build_street(cfg, seed, merge_static=False)


def test_batching_keeps_every_part_and_its_colour():
    """Every static part of the unmerged street is in the batched one (the same vertices,
    in world space), each colour-slot part reads its own colour from its palette texel,
    and the batched street has fewer shapes."""
    from rssim.dataset.procedural.snippets import colour_slot

    for seed in (1, 2):
        merged, unmerged = _streets(seed)
        count = lambda s: len(re.findall(r"<shape ", s.xml))  # noqa: E731
        assert count(merged) < count(unmerged) - 10
        meshes = lambda s: {a.name: a.data for a in s.assets if a.name.endswith(".obj")}  # noqa: E731
        before, after = meshes(unmerged), meshes(merged)
        statics = [n for n in after if n.startswith("static_")]
        total = sum(len(after[n].vertices) for n in statics) + sum(
            len(m.vertices) for n, m in after.items() if not n.startswith("static_")
        )
        # the tubes and boxes that stood in for Mitsuba's cylinders and cubes are new vertices
        assert total >= sum(len(m.vertices) for m in before.values())
        palettes = {a.name: a.data for a in merged.assets if a.name.startswith("palette_")}
        assert palettes
        for name, data in palettes.items():
            shape = next(s for s in merged.xml.split("<shape") if f"assets/{name}" in s)
            mesh = after[re.search(r"assets/(static_\d+\.obj)", shape)[1]]
            texel = np.floor(mesh.visual.uv[:, 0] * data.shape[1]).astype(int)
            assert set(texel) == set(range(data.shape[1]))  # each texel some part's
        # a BSDF without one RGB colour has no slot; one with it reads the palette
        assert colour_slot('<bsdf type="roughconductor"/>')[1] is None
        template, colour = colour_slot(
            '<bsdf type="diffuse"><rgb name="reflectance" value="0.1, 0.2, 0.3"/></bsdf>', "p.exr"
        )
        assert colour == (0.1, 0.2, 0.3) and "assets/p.exr" in template and "<rgb" not in template


@pytest.mark.parametrize("seed", [5, 6])
def test_a_batched_street_renders_the_unmerged_image_and_ground_truth(seed, tmp_path, variant):
    """Rendered with the same seed, the batched street's frame is the unmerged one's well
    within the Monte Carlo noise (a second seed of the unmerged street), in the mean and
    in every 16-px block, with the same object ids and depth but at the
    few pixels where a 24-sided tube stands for Mitsuba's cylinder."""
    from rssim.dataset.procedural.street import write_street
    from rssim.io import read_exr, read_gt

    merged, unmerged = _streets(seed, width=96, height=64, max_depth=3)
    frames = {}
    for name, scene, render_seed in (
        ("merged", merged, 0),
        ("unmerged", unmerged, 0),
        ("noise", unmerged, 9),
    ):
        xml = write_street(scene, tmp_path / name)
        out = tmp_path / name / "r"
        argv = ["render", str(xml), "--out", str(out), "--streams", "gs_sharp", "--spp", "8"]
        argv += ["--denoise", "none", "--seed", str(render_seed), "--no-progress"]
        assert main(argv + ["--gt", "depth,object_id"]) == 0
        frames[name] = out
    img = {k: read_exr(v / "gs_sharp" / "00000.exr") for k, v in frames.items()}

    def blocks(x):
        return x.reshape(4, 16, 6, 16, 3).mean((1, 3))

    diff = np.abs(blocks(img["merged"]) - blocks(img["unmerged"]))
    noise = np.abs(blocks(img["noise"]) - blocks(img["unmerged"]))
    assert noise.mean() > 0  # the seed draws the noise the comparison is scaled by
    # not zero: where the parts' sampling differs (a tube for a cylinder, a plastic's lobe
    # weight from its palette's mean), the paths decorrelate (measured: 0.0003-0.1 of it)
    assert diff.max() < noise.max() and diff.mean() < 0.3 * noise.mean()
    assert abs(img["merged"].mean() / img["unmerged"].mean() - 1) < 2e-3
    gt = {k: v / "gt" for k, v in frames.items() if k != "noise"}
    ids = [read_gt(g / "object_id" / "00000.exr", "object_id") for g in gt.values()]
    assert np.array_equal(*ids)
    depth = [read_gt(g / "depth" / "00000.exr", "depth") for g in gt.values()]
    same = np.isclose(depth[0], depth[1], rtol=1e-4) | (np.isinf(depth[0]) & np.isinf(depth[1]))
    assert same.mean() > 0.99


def test_frames_after_the_first_replay_the_first_frames_kernels(tmp_path, variant, monkeypatch):
    """#36 item 2: every frame-dependent value reaches the render and ground-truth kernels
    as an opaque variable, so a sequence's frames after the first compile nothing new:
    drjit's kernel cache replays the first frame's kernels (only the Python trace is
    repeated).  And the cached kernels give the same bytes as kernels compiled afresh for
    every frame (the cache flushed before each)."""
    import drjit as dr

    from rssim import render_job
    from rssim.dataset.procedural.street import write_street

    if not dr.is_jit_v(__import__("mitsuba").Float):
        pytest.skip("the kernel cache is the JIT variants'")
    merged, _ = _streets(4, width=48, height=32, max_depth=2)  # movers included
    xml = write_street(merged, tmp_path / "street")
    real = render_job._render_frame
    kernels: list[set[str]] = []

    def traced(*args, flush=False):
        if flush:
            dr.flush_kernel_cache()
        dr.kernel_history()  # read = cleared: this frame's launches only from here
        real(*args)
        jit = [e for e in dr.kernel_history() if e["type"] == dr.KernelType.JIT]
        kernels.append({e["hash"] for e in jit})

    argv = ["render", str(xml), "--frames", "3", "--spp", "2", "--gt", "all", "--no-progress"]
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        monkeypatch.setattr(render_job, "_render_frame", traced)
        assert main(argv + ["--out", str(tmp_path / "cached")]) == 0
        cached, kernels = kernels, []
        monkeypatch.setattr(render_job, "_render_frame", lambda *a: traced(*a, flush=True))
        assert main(argv + ["--out", str(tmp_path / "fresh")]) == 0
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
        dr.kernel_history()
    assert len(cached) == 3 and len(cached[0]) > 3
    for k in (1, 2):
        assert cached[k] and cached[k] <= cached[0], f"frame {k} compiled {cached[k] - cached[0]}"
    images = sorted(p.relative_to(tmp_path / "cached") for p in (tmp_path / "cached").rglob("*"))
    images = [p for p in images if p.suffix in (".exr", ".png") and "preview" not in str(p)]
    assert len(images) > 6
    for p in images:
        assert (tmp_path / "cached" / p).read_bytes() == (tmp_path / "fresh" / p).read_bytes(), p
