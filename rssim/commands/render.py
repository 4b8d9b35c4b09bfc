"""``rssim render SCENE --out DIR``: the streams of a scene into a render folder
(`rssim.render_job` does the work)."""

from __future__ import annotations

from pathlib import Path

from ..description.timing import DEFAULT_STREAMS
from . import flags

HELP = "render the streams of a scene into DIR"


def add_arguments(r) -> None:
    r.add_argument("scene", type=Path)
    r.add_argument("--out", type=Path, required=True, help="output folder")
    flags.add_frames(r, 1, "number of frames (default 1)")
    r.add_argument(
        "--start-frame", type=flags.non_negative_int, default=0, help="first frame index k"
    )
    flags.add_spp(r, "samples per pixel per stream (default: the scene's sampler, else 16)")
    flags.add_seed(r)
    r.add_argument(
        "--streams",
        type=flags.streams,
        default=DEFAULT_STREAMS,
        help="comma-separated: rs_blur,gs_sharp,rs_sharp,gs_blur,gs_sharp_first,gs_sharp_last",
    )
    flags.add_variant(r, "Mitsuba variant (default: cuda, else llvm, else scalar)")
    flags.add_object_motion(
        r,
        "auto",
        "moving objects: exact (per ray, one pass), slices (Mitsuba's integrator per time "
        "slice) or auto (exact where the scene allows; default)",
    )
    r.add_argument(
        "--object-tolerance-px",
        type=float,
        default=0.25,
        help="with slices: bound on moving objects' image error (px, default 0.25)",
    )
    flags.add_defines(r)
    r.add_argument(
        "--gt",
        type=flags.gt_kinds,
        default=(),
        help="ground truth to write under gt/: all or depth,rs_to_gs,flow_fwd,flow_bwd,line_time,object_id",
    )
    flags.add_denoise(
        r,
        "oidn",
        "remove Monte Carlo noise (Open Image Denoise with albedo/normal guides; default) "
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
    flags.add_max_memory(r)
    flags.add_no_progress(r)


def run(args, argv: list[str]) -> None:
    from ..render_job import RenderJobOptions, render_scene

    settings = RenderJobOptions(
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
