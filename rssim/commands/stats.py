"""``rssim stats DATASET``: striping index and blur/skew distributions, per split, as
JSON (`rssim.dataset.measure.stats` measures them)."""

from __future__ import annotations

from pathlib import Path

HELP = "striping index and blur/skew distributions of a dataset, per split"


def add_arguments(t) -> None:
    t.add_argument("out", type=Path)


def run(args, argv: list[str]) -> None:
    import json

    from ..dataset.measure.stats import dataset_stats

    print(json.dumps(dataset_stats(args.out), indent=2))
