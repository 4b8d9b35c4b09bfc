"""``rssim calibrate PAIRS``: the instrument on real (or any) pairs and rssim data, and
with ``--fit`` the generator fitted to them (`rssim.dataset.measure.fit`)."""

from __future__ import annotations

from pathlib import Path

HELP = "RS-to-GS displacement of real (or any) pairs vs rssim data; fitted motion"


def add_arguments(k) -> None:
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
        "--readout-ratio",
        type=float,
        default=1.0,
        metavar="R",
        help="readout span / frame period of pairs that record none, for the unroll figures "
        "(default 1.0, the Fastec-RS and Carla-RS pairs'; rssim data records its own)",
    )
    k.add_argument(
        "--out", type=Path, default=Path("calibration"), help="folder for the JSON, histogram, TOML"
    )


def run(args, argv: list[str]) -> None:
    from ..dataset.measure.fit import calibrate

    for path in calibrate(
        args.pairs,
        args.layout,
        args.rssim,
        args.flow,
        args.fit,
        args.config,
        args.out,
        args.readout_ratio,
    ):
        print(f"wrote {path}")
