"""Command line: ``rssim <command> ...``, dispatched through `rssim.commands.COMMANDS`.

Bad input prints one line ``rssim: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys

from .commands import COMMANDS
from .commands.flags import Parser
from .errors import RssimError

#: the longest error line printed (values echoed from a file are cut, not the line's start)
MAX_ERROR = 1000


def _one_line(message: str) -> str:
    text = " ".join(message.split())
    return text if len(text) <= MAX_ERROR else text[: MAX_ERROR - 3] + "..."


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="rssim", description="Physically based rolling-shutter rendering (Mitsuba 3).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name, command in COMMANDS.items():
        command.add_arguments(sub.add_parser(name, help=command.help))
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        COMMANDS[args.command].run(args, argv)
    except RssimError as e:
        print(f"rssim: error: {_one_line(str(e))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # finished files are kept: the same command resumes
        print("rssim: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
