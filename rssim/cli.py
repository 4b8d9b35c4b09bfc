"""Command line: ``rssim render SCENE --out DIR`` and ``rssim check SCENE``.

Bad input prints one line ``rssim: error: ...`` and exits with status 2.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import RssimError
from .timing import DEFAULT_STREAMS, parse_streams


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


def _streams(text: str) -> tuple[str, ...]:
    try:
        return parse_streams(text)
    except RssimError as e:
        raise argparse.ArgumentTypeError(str(e))


def _define(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    return name, value


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rssim", description="Physically based rolling-shutter rendering (Mitsuba 3).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("render", help="render the streams of a scene into DIR")
    r.add_argument("scene", type=Path)
    r.add_argument("--out", type=Path, required=True, help="output folder")
    r.add_argument("--frames", type=_positive_int, default=1, help="number of frames (default 1)")
    r.add_argument("--start-frame", type=_non_negative_int, default=0, help="first frame index k")
    r.add_argument("--spp", type=_positive_int, default=None,
                   help="samples per pixel per stream (default: the scene's sampler, else 16)")
    r.add_argument("--seed", type=_non_negative_int, default=0)
    r.add_argument("--streams", type=_streams, default=DEFAULT_STREAMS,
                   help="comma-separated: rs_blur,gs_sharp,rs_sharp,gs_blur,gs_sharp_first,gs_sharp_last")
    r.add_argument("--variant", default=None, help="Mitsuba variant (default: cuda, else llvm, else scalar)")
    r.add_argument("--object-tolerance-px", type=float, default=0.25,
                   help="bound on moving objects' image error from time slicing (px, default 0.25)")
    r.add_argument("-D", dest="defines", type=_define, action="append", default=[],
                   metavar="NAME=VALUE", help="override a <default> parameter of the scene")
    r.add_argument("--no-progress", action="store_true", help="hide the progress bar")

    c = sub.add_parser("check", help="validate a scene and report/draw its timing")
    c.add_argument("scene", type=Path)
    c.add_argument("--diagram", type=Path, default=None,
                   help="timing diagram PNG (default: <scene stem>_timing.png here)")
    c.add_argument("--variant", default=None)
    c.add_argument("-D", dest="defines", type=_define, action="append", default=[],
                   metavar="NAME=VALUE", help="override a <default> parameter of the scene")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        if args.command == "render":
            from .render_job import RenderSettings, render_scene

            settings = RenderSettings(frames=args.frames, start_frame=args.start_frame, spp=args.spp,
                                      seed=args.seed, streams=args.streams, variant=args.variant,
                                      object_tolerance_px=args.object_tolerance_px,
                                      defines=tuple(args.defines))
            meta = render_scene(args.scene, args.out, settings, argv=["rssim", *argv],
                                progress=not args.no_progress)
            print(f"wrote {meta.parent}")
        elif args.command == "check":
            from .check import check_scene

            diagram = args.diagram or Path(f"{args.scene.stem}_timing.png")
            print(check_scene(args.scene, diagram, variant=args.variant, defines=dict(args.defines)))
            print(f"timing diagram  {diagram}")
    except RssimError as e:
        print(f"rssim: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
