"""Shared fixtures.  The Mitsuba variant is set once per test session (like the CLI)."""

import pytest

from rssim_testing import VARIANT  # (and the repository on sys.path)


@pytest.fixture(scope="session")
def variant():
    """A vectorised variant (`rssim_testing.VARIANT`, plugins registered); tests needing
    the renderer skip without one."""
    from rssim.errors import RssimError
    from rssim.variant import select_variant

    try:
        v = select_variant(VARIANT)
    except RssimError as e:
        pytest.skip(f"{VARIANT} unavailable: {e}")
    return v
