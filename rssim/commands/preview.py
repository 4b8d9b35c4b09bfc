"""``rssim preview PATH``: a contact sheet and GIF of a render folder or dataset sequence,
or a sheet of random sequences of a dataset (`rssim.dataset.preview` draws them)."""

from __future__ import annotations

from pathlib import Path

from ..errors import RssimError
from . import flags

HELP = (
    "contact sheet PNG + GIF of a render folder or dataset sequence; "
    "a sheet of random sequences of a dataset"
)


def add_arguments(v) -> None:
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
    v.add_argument(
        "--seed", type=flags.non_negative_int, default=0, help="dataset roots: which sequences"
    )


def run(args, argv: list[str]) -> None:
    from ..dataset.preview import dataset_sheet, preview_folder
    from ..layout import RenderFolder

    dest = args.out or args.path
    if (args.path / "meta.json").is_file():
        target = RenderFolder(dest)
        sheet, gif = preview_folder(args.path, target.preview_sheet, target.preview_animation)
        print(f"wrote {sheet}\nwrote {gif}")
        return
    if args.sequences < 1:
        raise RssimError(f"--sequences {args.sequences}: must be >= 1")
    sheet = dataset_sheet(args.path, dest / RenderFolder.PREVIEW_SHEET, args.sequences, args.seed)
    print(f"wrote {sheet}")
