"""The command line's grammar: ``rssim``'s argument types and parser (`rssim.cli` runs it).

Every argument type raises argparse's error, so bad values print one line and exit 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .dataset.procedural.config import RenderConfig
from .description.gt_kinds import parse_gt_kinds
from .description.scene import OBJECT_MOTION
from .description.timing import DEFAULT_STREAMS, parse_streams
from .errors import RssimError


class _Parser(argparse.ArgumentParser):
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


_positive_int, _non_negative_int = _int_at_least(1), _int_at_least(0)


def _positive_float(text: str) -> float:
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


_streams, _gt_kinds = _argtype(parse_streams), _argtype(parse_gt_kinds)


def _size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit() or int(w) < 1 or int(h) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not WxH (e.g. 640x480)")
    return int(w), int(h)


def _splits(text: str) -> tuple[tuple[str, float], ...]:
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


def _shard(text: str) -> tuple[int, int]:
    k, sep, n = text.partition("/")
    if not sep or not k.isdigit() or not n.isdigit() or not 0 <= int(k) < int(n):
        raise argparse.ArgumentTypeError(f"{text!r} is not k/n with 0 <= k < n")
    return int(k), int(n)


def _gt_or_none(text: str) -> tuple[str, ...]:
    return () if text.strip() == "none" else _gt_kinds(text)


def _define(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    return name, value


def _add_generate_flags(g, rowcopy: bool) -> None:
    g.add_argument("out", type=Path)
    g.add_argument("--sequences", type=_positive_int, default=None, help="number of sequences N")
    r = RenderConfig()
    g.add_argument(
        "--frames",
        type=_positive_int,
        default=None,
        help=f"frames per sequence (default {r.frames})",
    )
    g.add_argument("--size", type=_size, default=None, help=f"WxH (default {r.width}x{r.height})")
    g.add_argument(
        "--spp",
        type=_positive_int,
        default=None,
        help=f"samples per pixel (default {r.spp} {r.sampler}, then denoised)",
    )
    g.add_argument("--seed", type=_non_negative_int, default=0, help="dataset seed")
    g.add_argument(
        "--splits",
        type=_splits,
        default=(("train", 50.0), ("valid", 15.0), ("test", 15.0)),
        help="split weights, e.g. train:50,valid:15,test:15",
    )
    g.add_argument(
        "--workers", type=_positive_int, default=1, help="local worker processes (or Ray CPUs)"
    )
    g.add_argument(
        "--threads",
        type=_positive_int,
        default=None,
        help="render threads per worker (default: cores / workers)",
    )
    g.add_argument(
        "--ray", default=None, metavar="ADDRESS", help="Ray cluster: host:port, auto or local"
    )
    g.add_argument(
        "--shard", type=_shard, default=(0, 1), help="k/n: only sequences j with j %% n == k"
    )
    g.add_argument("--config", type=Path, default=None, help="TOML/YAML/JSON generator config")
    g.add_argument(
        "--gt",
        type=_gt_or_none,
        default=None,
        help="ground truth kinds (default all; none for none)",
    )
    g.add_argument("--overwrite", action="store_true", help="replace a different dataset in OUT")
    g.add_argument(
        "--finalize", action="store_true", help="only write the manifest (all shards done)"
    )
    g.add_argument(
        "--preview", action="store_true", help="write a contact sheet and GIF per sequence"
    )
    g.add_argument(
        "--denoise",
        default=None,
        choices=("oidn", "none"),
        help="Monte Carlo denoising of every image (default: the config's, oidn)",
    )
    g.add_argument(
        "--object-motion",
        default=None,
        choices=OBJECT_MOTION,
        help="moving objects exact per ray or by time slices (default: the config's, auto)",
    )
    g.add_argument("--variant", default=None)
    g.add_argument(
        "--max-memory",
        type=_positive_float,
        default=None,
        metavar="GIB",
        help="memory limit of all workers together (default: 80%% of the available memory)",
    )
    g.add_argument("--no-progress", action="store_true")
    if rowcopy:
        from .dataset.rowcopy import DEFAULT_FPS, DEFAULT_GAIN_JITTER

        g.add_argument(
            "--rowcopy-fps",
            type=float,
            default=DEFAULT_FPS,
            help="frame rate of the high-speed GS video rows are copied from (default %(default)g)",
        )
        g.add_argument(
            "--rowcopy-average",
            type=int,
            default=0,
            help="sub-frames averaged per line: 0 = GOPRO-style round(t_e * fps) (default), "
            "1 = Fastec-RS (one sub-frame, no blur)",
        )
        g.add_argument(
            "--rowcopy-jitter",
            type=float,
            default=DEFAULT_GAIN_JITTER,
            help="std of each sub-frame's exposure/gain factor (default %(default)g)",
        )


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rssim", description="Physically based rolling-shutter rendering (Mitsuba 3).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("render", help="render the streams of a scene into DIR")
    r.add_argument("scene", type=Path)
    r.add_argument("--out", type=Path, required=True, help="output folder")
    r.add_argument("--frames", type=_positive_int, default=1, help="number of frames (default 1)")
    r.add_argument("--start-frame", type=_non_negative_int, default=0, help="first frame index k")
    r.add_argument(
        "--spp",
        type=_positive_int,
        default=None,
        help="samples per pixel per stream (default: the scene's sampler, else 16)",
    )
    r.add_argument("--seed", type=_non_negative_int, default=0)
    r.add_argument(
        "--streams",
        type=_streams,
        default=DEFAULT_STREAMS,
        help="comma-separated: rs_blur,gs_sharp,rs_sharp,gs_blur,gs_sharp_first,gs_sharp_last",
    )
    r.add_argument(
        "--variant", default=None, help="Mitsuba variant (default: cuda, else llvm, else scalar)"
    )
    r.add_argument(
        "--object-motion",
        default="auto",
        choices=OBJECT_MOTION,
        help="moving objects: exact (per ray, one pass), slices (Mitsuba's integrator per time "
        "slice) or auto (exact where the scene allows; default)",
    )
    r.add_argument(
        "--object-tolerance-px",
        type=float,
        default=0.25,
        help="with slices: bound on moving objects' image error (px, default 0.25)",
    )
    r.add_argument(
        "-D",
        dest="defines",
        type=_define,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a <default> parameter of the scene",
    )
    r.add_argument(
        "--gt",
        type=_gt_kinds,
        default=(),
        help="ground truth to write under gt/: all or depth,rs_to_gs,flow_fwd,flow_bwd,line_time,object_id",
    )
    r.add_argument(
        "--denoise",
        default="oidn",
        choices=("oidn", "none"),
        help="remove Monte Carlo noise (Open Image Denoise with albedo/normal guides; default) "
        "or keep the raw estimate",
    )
    r.add_argument(
        "--motion",
        type=Path,
        default=None,
        metavar="MOTION.toml",
        help="set the scene in motion: camera preset or keyframes, object tracks by id",
    )
    r.add_argument(
        "--overwrite",
        action="store_true",
        help="replace another render job's files in --out (else that is an error)",
    )
    r.add_argument(
        "--max-memory",
        type=_positive_float,
        default=None,
        metavar="GIB",
        help="memory limit (default: 80%% of the available memory)",
    )
    r.add_argument("--no-progress", action="store_true", help="hide the progress bar")

    for name, text in (
        ("generate", "generate a paired RS/GS dataset (BS-RSCD layout) into OUT"),
        ("synth-rowcopy", "the same dataset with the row-copy (Fastec/GOPRO) RS recipe"),
    ):
        _add_generate_flags(sub.add_parser(name, help=text), rowcopy=name == "synth-rowcopy")

    v = sub.add_parser(
        "preview",
        help="contact sheet PNG + GIF of a render folder or dataset sequence; "
        "a sheet of random sequences of a dataset",
    )
    v.add_argument("path", type=Path)
    v.add_argument(
        "--out", type=Path, default=None, help="folder for preview.png/.gif (default: PATH)"
    )
    v.add_argument(
        "--sequences",
        type=int,
        default=16,
        help="dataset roots: sequences on the sheet (default 16)",
    )
    v.add_argument("--seed", type=int, default=0, help="dataset roots: which sequences")

    t = sub.add_parser(
        "stats", help="striping index and blur/skew distributions of a dataset, per split"
    )
    t.add_argument("out", type=Path)

    k = sub.add_parser(
        "calibrate",
        help="RS-to-GS displacement of real (or any) pairs vs rssim data; fitted motion",
    )
    k.add_argument(
        "pairs", type=Path, help="a dataset of RS/GS pairs (BS-RSCD, Fastec-RS or pairs layout)"
    )
    k.add_argument("--layout", default="auto", choices=("bsrscd", "fastec", "pairs", "auto"))
    k.add_argument(
        "--rssim",
        type=Path,
        default=None,
        metavar="DATASET",
        help="an rssim dataset to measure with the same instrument (and its ground truth)",
    )
    k.add_argument(
        "--flow",
        default="dis",
        choices=("dis", "tvl1"),
        help="the instrument (default: OpenCV DIS)",
    )
    k.add_argument(
        "--fit",
        action="store_true",
        help="also fit the generator's motion ranges and RS exposure to the pairs (probe "
        "sequences, a few minutes)",
    )
    k.add_argument(
        "--config", type=Path, default=None, help="the generator config to fit (default: defaults)"
    )
    k.add_argument(
        "--out", type=Path, default=Path("calibration"), help="folder for the JSON, histogram, TOML"
    )

    c = sub.add_parser("check", help="validate a scene and report/draw its timing")
    c.add_argument("scene", type=Path)
    c.add_argument(
        "--diagram",
        type=Path,
        default=None,
        help="timing diagram PNG (default: <scene stem>_timing.png here)",
    )
    c.add_argument("--variant", default=None)
    c.add_argument(
        "-D",
        dest="defines",
        type=_define,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a <default> parameter of the scene",
    )
    return p
