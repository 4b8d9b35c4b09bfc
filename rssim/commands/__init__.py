"""rssim's subcommands, one module each: ``HELP``, ``add_arguments(parser)`` (its own
flags; the shared ones are declared once in `rssim.commands.flags`) and
``run(args, argv)``.  `COMMANDS` is the table `rssim.cli` builds the parser from and
dispatches through; a new command is a module here and a row there."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from . import calibrate, check, generate, preview, render, stats


@dataclass(frozen=True)
class Command:
    help: str
    add_arguments: Callable
    run: Callable


COMMANDS: dict[str, Command] = {
    "render": Command(render.HELP, render.add_arguments, render.run),
    "generate": Command(generate.HELP, generate.add_arguments, generate.run),
    "synth-rowcopy": Command(generate.ROWCOPY_HELP, generate.add_rowcopy_arguments, generate.run),
    "preview": Command(preview.HELP, preview.add_arguments, preview.run),
    "stats": Command(stats.HELP, stats.add_arguments, stats.run),
    "calibrate": Command(calibrate.HELP, calibrate.add_arguments, calibrate.run),
    "check": Command(check.HELP, check.add_arguments, check.run),
}
