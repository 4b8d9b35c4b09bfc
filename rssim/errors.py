"""Errors and warnings shared by every rssim module.

`RssimError` carries a one-line, user-facing message (it names the file, element or
value at fault); the CLI prints it and exits with status 2.  `warn` prints a one-line
warning to stderr and keeps a record so tests and meta.json can see what was said.
"""
from __future__ import annotations

import sys


class RssimError(Exception):
    """A user error: bad scene, bad parameter, bad CLI value.  One line, exit code 2."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


_seen: list[str] = []


def warn(message: str) -> None:
    """Print a one-line warning once per distinct message (text up to " (e.g." counts)."""
    line = " ".join(str(message).split())
    key = line.split(" (e.g.")[0]
    if any(s.split(" (e.g.")[0] == key for s in _seen):
        return
    _seen.append(line)
    print(f"rssim: warning: {line}", file=sys.stderr)


def warnings_so_far() -> list[str]:
    return list(_seen)
