"""``rssim generate OUT`` and ``rssim synth-rowcopy OUT``: a paired RS/GS dataset in the
BS-RSCD layout, physically rendered or by the row-copy recipe (`rssim.dataset.generate`
does the work)."""

from __future__ import annotations

from pathlib import Path

from ..errors import RssimError
from . import flags

HELP = "generate a paired RS/GS dataset (BS-RSCD layout) into OUT"
ROWCOPY_HELP = "the same dataset with the row-copy (Fastec/GOPRO) RS recipe"


def add_arguments(g, rowcopy: bool = False) -> None:
    from ..dataset.config import RenderConfig

    g.add_argument("out", type=Path)
    g.add_argument(
        "--sequences", type=flags.positive_int, default=None, help="number of sequences N"
    )
    r = RenderConfig()
    flags.add_frames(g, None, f"frames per sequence (default {r.frames})")
    g.add_argument(
        "--size", type=flags.size, default=None, help=f"WxH (default {r.width}x{r.height})"
    )
    flags.add_spp(g, f"samples per pixel (default {r.spp} {r.sampler}, then denoised)")
    flags.add_seed(g, "dataset seed")
    g.add_argument(
        "--splits",
        type=flags.splits,
        default=(("train", 50.0), ("valid", 15.0), ("test", 15.0)),
        help="split weights, e.g. train:50,valid:15,test:15",
    )
    g.add_argument(
        "--workers",
        type=flags.positive_int,
        default=None,
        help="local worker processes, or Ray CPUs (default: one per core, as many as the "
        "sequences and the memory allow; said on stderr)",
    )
    g.add_argument(
        "--threads",
        type=flags.positive_int,
        default=None,
        help="render threads per worker (default: cores / workers)",
    )
    g.add_argument(
        "--ray", default=None, metavar="ADDRESS", help="Ray cluster: host:port, auto or local"
    )
    g.add_argument(
        "--shard", type=flags.shard, default=(0, 1), help="k/n: only sequences j with j %% n == k"
    )
    g.add_argument("--config", type=Path, default=None, help="TOML/YAML/JSON generator config")
    g.add_argument(
        "--gt",
        type=flags.gt_or_none,
        default=None,
        help="ground truth kinds (default all; none for none)",
    )
    g.add_argument("--overwrite", action="store_true", help="replace a different dataset in OUT")
    g.add_argument(
        "--finalize", action="store_true", help="only write the manifest (all shards done)"
    )
    g.add_argument(
        "--plan",
        action="store_true",
        help="print each sequence's split and seed as JSON and write nothing",
    )
    g.add_argument(
        "--preview", action="store_true", help="write a contact sheet and GIF per sequence"
    )
    flags.add_denoise(g, None, "Monte Carlo denoising of every image (default: the config's, oidn)")
    flags.add_object_motion(
        g, None, "moving objects exact per ray or by time slices (default: the config's, auto)"
    )
    flags.add_variant(g)
    flags.add_max_memory(g, "memory limit of all workers together")
    flags.add_no_progress(g)
    if rowcopy:
        from ..dataset.rowcopy import DEFAULT_FPS, DEFAULT_GAIN_JITTER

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


def add_rowcopy_arguments(g) -> None:
    add_arguments(g, rowcopy=True)


def settings_of(args):
    """The command line as validated `GenerateSettings` (before anything is written)."""
    import dataclasses

    from ..dataset.config import load_config
    from ..dataset.plan import GenerateSettings
    from ..description.gt_kinds import GT_KINDS

    if args.sequences is None:
        raise RssimError("--sequences N is required")
    cfg = load_config(args.config)
    r = cfg.render
    changes = {
        k: v
        for k, v in (
            ("frames", args.frames),
            ("spp", args.spp),
            ("denoise", args.denoise),
            ("object_motion", args.object_motion),
        )
        if v is not None
    }
    if args.size:
        changes.update(width=args.size[0], height=args.size[1])
    cfg = dataclasses.replace(cfg, render=dataclasses.replace(r, **changes))
    rowcopy = args.command == "synth-rowcopy"
    settings = GenerateSettings(
        sequences=args.sequences,
        config=cfg,
        seed=args.seed,
        splits=args.splits,
        gt=GT_KINDS if args.gt is None else args.gt,
        workers=args.workers or 1,
        threads=args.threads,
        ray=args.ray,
        shard=args.shard,
        overwrite=args.overwrite,
        preview=args.preview,
        variant=args.variant,
        max_memory_gib=args.max_memory,
        recipe="rowcopy" if rowcopy else "rssim",
        **(
            {
                "rowcopy_fps": args.rowcopy_fps,
                "rowcopy_average": args.rowcopy_average,
                "rowcopy_jitter": args.rowcopy_jitter,
            }
            if rowcopy
            else {}
        ),
    )
    return (_machine_workers(settings) if machine_chooses(args) else settings).validate()


def machine_chooses(args) -> bool:
    """Whether the worker and thread counts are the machine's choice (no --workers)."""
    return args.workers is None and not args.ray and not args.plan and not args.finalize


def _machine_workers(settings):
    """One worker per core, no more than the sequences of this shard or than the memory
    holds (`rssim.memory`), each with cores / workers render threads.  Two workers of one
    thread made 1.77-1.85x the pairs of one on two cores (benchmarks/HISTORY.md)."""
    import dataclasses

    from ..dataset import runners
    from ..memory import memory_limit

    k, n = settings.shard
    sequences = len(range(k, settings.sequences, n))
    by_memory = int(memory_limit(settings.max_memory_gib)[0] // settings.memory_per_sequence())
    workers = max(1, min(runners.cores(), sequences, by_memory))
    threads = settings.threads or runners.default_threads(workers)
    return dataclasses.replace(settings, workers=workers, threads=threads)


def run(args, argv: list[str]) -> None:
    from ..dataset import runners
    from ..dataset.generate import finalize, generate

    settings = settings_of(args)
    if args.plan:
        import json

        from ..dataset.plan import plan

        tasks = plan(args.out, settings)
        print(
            json.dumps(
                {"sequences": [{"name": t.name, "split": t.split, "seed": t.seed} for t in tasks]}
            )
        )
        return
    if args.finalize:
        print(f"wrote {finalize(args.out, settings)}")
        return
    manifest = generate(args.out, settings, progress=not args.no_progress)
    chosen = (
        f" ({settings.workers} worker(s) x {settings.threads} render thread(s), chosen for "
        f"{runners.cores()} core(s); --workers and --threads set them)"
        if machine_chooses(args)
        else ""
    )
    print(
        f"wrote {manifest}{chosen}"
        if manifest
        else f"shard {args.shard[0]}/{args.shard[1]} done{chosen}; other sequences are "
        f"incomplete: run the remaining shards, then rssim generate {args.out} --finalize"
    )
