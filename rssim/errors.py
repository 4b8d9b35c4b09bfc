"""Errors and warnings shared by every rssim module.

`RssimError` carries a one-line, user-facing message (it names the file, element or
value at fault); the CLI prints it and exits with status 2.  `warn` (and `note`) prints
a one-line warning to stderr, once per distinct message within the innermost
`WarningLog` (a render job opens one, so its meta.json lists exactly the warnings of
that job).
"""

from __future__ import annotations

import sys


class RssimError(Exception):
    """A user error: bad scene, bad parameter, bad CLI value.  One line, exit code 2."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


class WarningLog:
    """Collects the warnings said while it is open (``with WarningLog() as log``).

    ``echo=False`` collects without printing: a render job records each image's warnings
    with its progress and replays them (`warn`) into the job's log, so meta.json lists the
    same warnings whether or not a resumed run had to render that image again.
    """

    def __init__(self, echo: bool = True):
        self.lines: list[str] = []
        self.echo = echo

    def __enter__(self) -> WarningLog:
        _open_logs.append(self)
        return self

    def __exit__(self, *exc) -> None:
        _open_logs.remove(self)


_open_logs: list[WarningLog] = []
_process_log = WarningLog()


def _key(line: str) -> str:
    # "... (e.g. frame 3 ...)" details do not make a warning new
    return line.split(" (e.g.")[0]


def warn(message: str) -> None:
    """Print a one-line warning unless the current log already holds the same one."""
    say(" ".join(str(message).split()))


def note(message: str) -> None:
    """Like `warn`, for what is worth knowing but not wrong (a parameter accepted and
    not used); recorded as ``note: ...`` among the job's warnings."""
    say(NOTE + " ".join(str(message).split()))


NOTE = "note: "


def say(line: str) -> None:
    """Record ``line`` (a warning, or a ``note: ...``) in the innermost log and print it,
    once per log; render jobs replay recorded lines through here."""
    log = _open_logs[-1] if _open_logs else _process_log
    if any(_key(seen) == _key(line) for seen in log.lines):
        return
    log.lines.append(line)
    if log.echo:
        text = (
            f"rssim: note: {line[len(NOTE) :]}"
            if line.startswith(NOTE)
            else f"rssim: warning: {line}"
        )
        print(text, file=sys.stderr)
