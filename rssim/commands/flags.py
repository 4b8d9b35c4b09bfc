"""What the commands share: the parser class, the argument types and the flags that more
than one command takes, each declared once here.

Every argument type raises argparse's error, so bad values print one line and exit 2.
"""

from __future__ import annotations

import argparse
import math
import sys

from ..description.gt_kinds import parse_gt_kinds
from ..description.scene import OBJECT_MOTION
from ..description.timing import parse_streams
from ..errors import RssimError


class Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _int_at_least(low: int):
    """argparse type: an integer >= low."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer")
        if v < low:
            raise argparse.ArgumentTypeError(f"{text!r} must be >= {low}")
        return v

    return parse


positive_int, non_negative_int = _int_at_least(1), _int_at_least(0)


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number")
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return v


def _argtype(parse):
    """argparse type from a parser that raises RssimError (its message becomes argparse's)."""

    def wrapped(text: str):
        try:
            return parse(text)
        except RssimError as e:
            raise argparse.ArgumentTypeError(str(e))

    return wrapped


streams, gt_kinds = _argtype(parse_streams), _argtype(parse_gt_kinds)


def size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit() or int(w) < 1 or int(h) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not WxH (e.g. 640x480)")
    return int(w), int(h)


def splits(text: str) -> tuple[tuple[str, float], ...]:
    out = []
    for part in text.split(","):
        name, sep, weight = part.partition(":")
        try:
            w = float(weight)
        except ValueError:
            w = float("nan")
        if not sep or not name or not w > 0 or w == float("inf"):
            raise argparse.ArgumentTypeError(f"{part!r} is not name:positive-weight")
        out.append((name.strip(), w))
    return tuple(out)


def shard(text: str) -> tuple[int, int]:
    k, sep, n = text.partition("/")
    if not sep or not k.isdigit() or not n.isdigit() or not 0 <= int(k) < int(n):
        raise argparse.ArgumentTypeError(f"{text!r} is not k/n with 0 <= k < n")
    return int(k), int(n)


def gt_or_none(text: str) -> tuple[str, ...]:
    return () if text.strip() == "none" else gt_kinds(text)


def define(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    return name, value


def add_variant(p, help: str | None = None) -> None:
    p.add_argument("--variant", default=None, help=help)


def add_defines(p) -> None:
    p.add_argument(
        "-D",
        dest="defines",
        type=define,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a <default> parameter of the scene",
    )


def add_denoise(p, default: str | None, help: str) -> None:
    p.add_argument("--denoise", default=default, choices=("oidn", "none"), help=help)


def add_object_motion(p, default: str | None, help: str) -> None:
    p.add_argument("--object-motion", default=default, choices=OBJECT_MOTION, help=help)


def add_max_memory(p, what: str = "memory limit") -> None:
    p.add_argument(
        "--max-memory",
        type=positive_float,
        default=None,
        metavar="GIB",
        help=f"{what} (default: 80%% of the available memory)",
    )


def add_no_progress(p) -> None:
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def add_frames(p, default: int | None, help: str) -> None:
    p.add_argument("--frames", type=positive_int, default=default, help=help)


def add_spp(p, help: str) -> None:
    p.add_argument("--spp", type=positive_int, default=None, help=help)


def add_seed(p, help: str | None = None) -> None:
    p.add_argument("--seed", type=non_negative_int, default=0, help=help)
