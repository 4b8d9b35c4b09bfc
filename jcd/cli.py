"""`jcd train | test | study | infer | unroll | convert-official`.

Bad input gives one line ``jcd: error: ...`` and exit 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .conventions import DIRECTIONS, LAYOUTS, is_readout_ratio


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


#: `jcd.correctors.readout_ratio_readers()`, written out so that --help does not import
#: torch (a test checks that the two agree)
READOUT_RATIO_READERS = (
    "base = unroll, base = unroll_velocity, base = line_profile, time_in_frame_periods"
)


#: the longest error line printed (values echoed from a file are cut, not the line's start)
MAX_ERROR = 1000


def one_line(message: str) -> str:
    """An error as one line of at most `MAX_ERROR` characters."""
    text = " ".join(message.split())
    return text if len(text) <= MAX_ERROR else text[: MAX_ERROR - 3] + "..."


def _readout_ratio(text: str) -> float:
    """Readout span over frame period: a finite number in [0, 2]."""
    try:
        r = float(text)
    except ValueError:
        r = math.nan
    if not is_readout_ratio(r):
        raise argparse.ArgumentTypeError(f"{text!r}: a readout ratio in [0, 2]")
    return r


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="jcd", description="JCD rolling-shutter correction and deblurring (PyTorch).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    t = sub.add_parser("train", help="train from a TOML/YAML config")
    t.add_argument("--config", type=Path, required=True)
    t.add_argument("--out", type=Path, required=True, help="run folder")
    t.add_argument("--resume", action="store_true", help="continue from RUN/checkpoint.pt")
    t.add_argument("--overwrite", action="store_true", help="replace a run already in --out")
    t.add_argument("--max-steps", type=int, default=None, help="stop after this many steps")
    t.add_argument("--no-progress", action="store_true")
    e = sub.add_parser("test", help="the published evaluation protocol")
    which = e.add_mutually_exclusive_group(required=True)
    which.add_argument("--checkpoint", type=Path)
    which.add_argument(
        "--unroll",
        type=_readout_ratio,
        metavar="R",
        help="score the classical unroll (no learning) with readout ratio R instead",
    )
    e.add_argument("--data", type=Path, required=True)
    e.add_argument("--split", default="test")
    e.add_argument("--layout", default="auto", choices=LAYOUTS)
    e.add_argument("--out", type=Path, default=Path("eval"))
    e.add_argument("--device", default="cpu")
    e.add_argument("--save-frames", action="store_true")
    e.add_argument(
        "--readout-direction",
        default="top_to_bottom",
        choices=DIRECTIONS,
        help="scan direction of sequences without meta.json (Fastec-RS, pairs)",
    )
    e.add_argument(
        "--readout-ratio",
        type=_readout_ratio,
        default=1.0,
        metavar="R",
        help="readout span / frame period of sequences without meta.json (default 1.0; "
        f"read by the correctors {READOUT_RATIO_READERS})",
    )
    s = sub.add_parser(
        "study", help="train arms alike on different data, score every arm on every test set"
    )
    s.add_argument(
        "config",
        type=Path,
        help="study config (jcd/study_config.py; e.g. configs/study/cpu.toml)",
    )
    s.add_argument("--out", type=Path, required=True, help="study folder")
    s.add_argument("--resume", action="store_true", help="continue the study already in --out")
    s.add_argument("--overwrite", action="store_true", help="replace what --out holds")
    s.add_argument(
        "--test",
        action="append",
        default=[],
        metavar="NAME=PATH[:r=R]",
        help="a test set besides the config's [[tests]] (R: its camera's readout ratio, default 1)",
    )
    i = sub.add_parser("infer", help="restore a folder of frames or a video")
    i.add_argument("--checkpoint", type=Path, required=True)
    i.add_argument("--input", type=Path, required=True)
    i.add_argument("--out", type=Path, required=True)
    i.add_argument("--device", default="cpu")
    i.add_argument("--readout-direction", default="top_to_bottom", choices=DIRECTIONS)
    i.add_argument(
        "--readout-ratio",
        type=_readout_ratio,
        default=1.0,
        metavar="R",
        help="readout span / frame period of the camera (default 1.0; read by the "
        f"correctors {READOUT_RATIO_READERS})",
    )
    i.add_argument(
        "--overwrite", action="store_true", help="replace files of --out that this run writes"
    )
    i.add_argument("--no-progress", action="store_true")
    u = sub.add_parser(
        "unroll", help="correct RS frames or a video without learning (flow + constant velocity)"
    )
    u.add_argument("--input", type=Path, required=True, help="a folder of frames or a video")
    u.add_argument("--out", type=Path, required=True)
    u.add_argument(
        "--readout-ratio",
        type=_readout_ratio,
        default=1.0,
        metavar="R",
        help="readout span / frame period of the camera (1.0: Fastec-RS; ~0.25: BS-RSCD)",
    )
    u.add_argument("--readout-direction", default="top_to_bottom", choices=DIRECTIONS)
    u.add_argument(
        "--overwrite", action="store_true", help="replace files of --out that this run writes"
    )
    u.add_argument("--no-progress", action="store_true")
    c = sub.add_parser(
        "convert-official", help="an official JCD checkpoint (model_best.pth.tar) as jcd weights"
    )
    c.add_argument("checkpoint", type=Path, help="the authors' checkpoint (RSCD repository)")
    c.add_argument("--out", type=Path, required=True, help="jcd weights file to write (.pt)")
    c.add_argument("--overwrite", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from .checkpoint import CheckpointError
    from .config import ConfigError
    from .data import DataError
    from .study import StudyError
    from .train import TrainError

    try:
        if args.command == "train":
            from .train import train

            run = train(
                args.config,
                args.out,
                args.resume,
                args.max_steps,
                not args.no_progress,
                overwrite=args.overwrite,
            )
            print(f"wrote {run}")
        elif args.command == "test":
            from .evaluate import evaluate

            evaluate(
                args.checkpoint,
                args.data,
                args.split,
                args.layout,
                args.out,
                args.device,
                args.save_frames,
                args.readout_direction,
                unroll_ratio=args.unroll,
                readout_ratio=args.readout_ratio,
            )
            print((args.out / "results.md").read_text(), end="")
        elif args.command == "study":
            from .study import run_study

            report = run_study(
                args.config, args.out, args.resume, args.overwrite, tests=tuple(args.test)
            )
            print(report.read_text(), end="")
        elif args.command == "convert-official":
            from .official import convert_official

            print(f"wrote {convert_official(args.checkpoint, args.out, args.overwrite)}")
        else:
            from .infer import infer

            unroll = args.command == "unroll"
            files = infer(
                None if unroll else args.checkpoint,
                args.input,
                args.out,
                "cpu" if unroll else args.device,
                args.readout_direction,
                not args.no_progress,
                unroll_ratio=args.readout_ratio if unroll else None,
                readout_ratio=args.readout_ratio,
                overwrite=args.overwrite,
            )
            print(f"wrote {len(files)} files to {args.out}")
    except (ConfigError, DataError, CheckpointError, TrainError, StudyError) as e:
        print(f"jcd: error: {one_line(str(e))}", file=sys.stderr)
        return 2
    except OSError as e:  # an output path that is a file, a full disk, no permission
        where = e.filename or getattr(args, "out", "")
        print(f"jcd: error: {where}: cannot write: {e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # checkpoints and finished files are kept
        again = "with --resume " if args.command in ("train", "study") else ""
        print(f"jcd: interrupted; run the same command {again}to continue", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
