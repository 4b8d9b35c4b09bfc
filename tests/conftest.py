"""Shared fixtures.  The Mitsuba variant is set once per test session (like the CLI)."""

import pytest

import rssim_testing  # noqa: F401  (puts the repository on sys.path)


@pytest.fixture(scope="session")
def variant():
    """A vectorised variant (llvm_ad_rgb, plugins registered); tests needing the renderer
    skip without one."""
    from rssim.errors import RssimError
    from rssim.variant import select_variant

    try:
        v = select_variant("llvm_ad_rgb")
    except RssimError as e:
        pytest.skip(f"llvm_ad_rgb unavailable: {e}")
    return v
