"""Weathering of the procedural street's textures (#25): structure at every scale, from a
stream of its own."""

from __future__ import annotations

import numpy as np

from rssim_testing import ROOT

TINY = ROOT / "tests" / "data" / "tiny_generate.toml"


def test_fractal_keeps_the_structure_that_grain_averages_away():
    """`fractal`'s power falls as k**(-2 * exponent) (the realism figures' own slope
    instrument), it wraps like a tile, and 8 x 8 texel means keep most of its deviation
    where white grain keeps 1/8: a distant pixel still shows it."""
    from rssim.dataset.measure.image_figures import spectrum_slope
    from rssim.dataset.procedural.assets import fractal

    rng = np.random.default_rng(0)
    f = fractal(rng, (256, 256), 1.3)
    assert abs(f.mean()) < 1e-9 and abs(f.std() - 1) < 1e-9
    assert abs(spectrum_slope(f) - (-2.6)) < 0.25, spectrum_slope(f)
    across_wrap = np.abs(f[0] - f[-1]).mean()
    assert across_wrap < 1.5 * np.abs(np.diff(f, axis=0)).mean()
    block_means = lambda a: a.reshape(32, 8, 32, 8).mean((1, 3))  # noqa: E731
    assert block_means(f).std() > 0.6
    assert block_means(rng.standard_normal((256, 256))).std() < 0.15


def test_cracks_are_thin_wandering_lines():
    """Each crack is a connected walk of about its length, not a blob or a straight cut."""
    from rssim.dataset.procedural.assets import cracks

    mask = cracks(np.random.default_rng(3), (256, 256), 1, 200)
    assert 60 < mask.sum() <= 200  # a walk of unit steps covers at most one texel a step
    ys, xs = np.nonzero(mask)
    assert np.ptp(ys) > 10 or np.ptp(xs) > 10
    assert mask.mean() < 0.005


def test_weathering_draws_from_its_own_stream(monkeypatch):
    """Another weathering stream changes the road, pavement and facade textures and nothing
    else: the street's layout, motion, light and every other asset stay as drawn."""
    from rssim.dataset.config import load_config
    from rssim.dataset.procedural import street as S

    cfg = load_config(TINY)
    a = S.build_street(cfg, 7)
    own = S._Builder.wear
    monkeypatch.setattr(S._Builder, "wear", lambda self, name: own(self, name + "?"))
    b = S.build_street(cfg, 7)
    assert a.xml == b.xml and a.summary == b.summary
    assert [x.name for x in a.assets] == [x.name for x in b.assets]
    changed = {
        x.name
        for x, y in zip(a.assets, b.assets)
        if isinstance(x.data, np.ndarray) and not np.array_equal(x.data, y.data)
    }
    facades = {x.name for x in a.assets if x.name.startswith("facade_")}
    assert facades and changed == {"asphalt.png", "pavement.png", *facades}
    for x in a.assets:
        if x.name in changed:
            assert x.data.min() >= 0 and x.data.max() <= 1, x.name
