"""Command line: ``rssim render SCENE --out DIR`` and ``rssim check SCENE``.

Bad input prints one line ``rssim: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .cli_args import build_parser
from .errors import RssimError


def _generate_settings(args):
    import dataclasses

    from .dataset.plan import GenerateSettings
    from .dataset.procedural.config import load_config
    from .description.gt_kinds import GT_KINDS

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
    return GenerateSettings(
        sequences=args.sequences,
        config=cfg,
        seed=args.seed,
        splits=args.splits,
        gt=GT_KINDS if args.gt is None else args.gt,
        workers=args.workers,
        threads=args.threads,
        ray=args.ray,
        shard=args.shard,
        overwrite=args.overwrite,
        preview=args.preview,
        variant=args.variant,
        max_memory_gib=args.max_memory,
        recipe="rowcopy" if args.command == "synth-rowcopy" else "rssim",
        **(
            {
                "rowcopy_fps": args.rowcopy_fps,
                "rowcopy_average": args.rowcopy_average,
                "rowcopy_jitter": args.rowcopy_jitter,
            }
            if args.command == "synth-rowcopy"
            else {}
        ),
    ).validate()


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        if args.command == "render":
            from .render_job import RenderSettings, render_scene

            settings = RenderSettings(
                frames=args.frames,
                start_frame=args.start_frame,
                spp=args.spp,
                seed=args.seed,
                streams=args.streams,
                variant=args.variant,
                object_tolerance_px=args.object_tolerance_px,
                object_motion=args.object_motion,
                defines=tuple(args.defines),
                gt=args.gt,
                overwrite=args.overwrite,
                max_memory_gib=args.max_memory,
                motion=args.motion,
                denoise=args.denoise,
            )
            meta = render_scene(
                args.scene, args.out, settings, argv=["rssim", *argv], progress=not args.no_progress
            )
            print(f"wrote {meta.parent}")
        elif args.command in ("generate", "synth-rowcopy"):
            from .dataset.generate import finalize, generate

            settings = _generate_settings(args)
            if args.finalize:
                print(f"wrote {finalize(args.out, settings)}")
            else:
                manifest = generate(args.out, settings, progress=not args.no_progress)
                print(
                    f"wrote {manifest}"
                    if manifest
                    else f"shard {args.shard[0]}/{args.shard[1]} done; other sequences are incomplete: "
                    f"run the remaining shards, then rssim generate {args.out} --finalize"
                )
        elif args.command == "preview":
            from .dataset.preview import dataset_sheet, preview_folder
            from .layout import RenderFolder

            dest = args.out or args.path
            if (args.path / "meta.json").is_file():
                target = RenderFolder(dest)
                sheet, gif = preview_folder(
                    args.path, target.preview_sheet, target.preview_animation
                )
                print(f"wrote {sheet}\nwrote {gif}")
            else:
                if args.sequences < 1:
                    raise RssimError(f"--sequences {args.sequences}: must be >= 1")
                print(
                    f"wrote {dataset_sheet(args.path, dest / RenderFolder.PREVIEW_SHEET, args.sequences, args.seed)}"
                )
        elif args.command == "stats":
            import json

            from .dataset.stats import dataset_stats

            print(json.dumps(dataset_stats(args.out), indent=2))
        elif args.command == "calibrate":
            from .dataset.calibration_fit import calibrate

            for path in calibrate(
                args.pairs, args.layout, args.rssim, args.flow, args.fit, args.config, args.out
            ):
                print(f"wrote {path}")
        elif args.command == "check":
            from .check import check_scene

            diagram = args.diagram or Path(f"{args.scene.stem}_timing.png")
            print(
                check_scene(args.scene, diagram, variant=args.variant, defines=dict(args.defines))
            )
            print(f"timing diagram  {diagram}")
    except RssimError as e:
        print(f"rssim: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # finished files are kept: the same command resumes
        print("rssim: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
