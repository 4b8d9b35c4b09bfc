"""One dataset sequence: build its street, render it, and write its dataset frames.

`run_sequence` is the job that every runner (serial, process pool, Ray) executes: it
writes the procedural street into ``<split>/rssim/<seq>/``, renders it with
`rssim.render_job.render_scene` (resumable frame by frame) and, just before the render's
meta.json, `write_dataset_frames` turns the rendered EXRs into the dataset's PNGs.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from folderlock import FolderLock, check_writes

from ..errors import RssimError
from ..io import read_exr, remove_stale_temps, write_exr, write_png8
from ..layout import DatasetLayout, RenderFolder, frame_name
from ..wall_time import flush, stage
from .plan import STREAMS, GenerateSettings, SequenceTask, is_complete
from .rowcopy import rowcopy_frame

#: the camera pipeline's noise stream ids (rs, gs) of SeedSequence([seed, k, id])
_NOISE_STREAM = {"rs": 1, "gs": 2}


def run_sequence(task: SequenceTask, settings: GenerateSettings, on_frame=None) -> dict:
    """Generate one sequence (skips it when complete); returns its summary."""
    folder = task.render_folder()
    if is_complete(task):
        return _summary(task)
    # the sequence folder is this job's unit (shards, Ray tasks)
    with FolderLock(folder.root, error=RssimError):
        _render_sequence(task, settings, folder, on_frame)
    flush(task.name)
    return _summary(task)


def _render_sequence(task: SequenceTask, settings: GenerateSettings, folder, on_frame) -> None:
    from ..render_job import RenderJobOptions, render_scene
    from .procedural.street import build_street, write_street

    cfg = settings.config
    layout = DatasetLayout(Path(task.out))
    frames = [frame_name(k, "png") for k in range(cfg.render.frames)]
    for kind in (layout.ROLLING, layout.GLOBAL):  # a killed run's half-written PNGs
        remove_stale_temps(layout.sequence(task.split, kind, task.name), frames)
    with stage("street"):
        scene = build_street(cfg, task.seed)
        xml = write_street(scene, folder.root)
    r = cfg.render
    render = RenderJobOptions(
        frames=r.frames,
        spp=r.spp,
        seed=task.seed,
        streams=STREAMS,
        gt=settings.gt,
        variant=settings.variant,
        max_memory_gib=settings.max_memory_gib,
        denoise=r.denoise,
        object_motion=r.object_motion,
    )
    command = render.argv(RenderFolder.SCENE, ".")

    def finish(out: Path, meta: dict, renderer) -> None:
        meta["generator"] = write_dataset_frames(task, settings, scene, renderer)
        if settings.preview:
            from .preview import write_preview

            write_preview(out, meta, folder.preview_sheet, folder.preview_animation)

    render_scene(
        xml, folder.root, render, argv=command, progress=False, on_frame=on_frame, finish=finish
    )


def write_dataset_frames(task: SequenceTask, settings: GenerateSettings, scene, renderer) -> dict:
    """The rendered sequence -> ``rolling/`` and ``global/`` PNGs through the camera
    pipeline (and, for the row-copy recipe, its ``rs_rowcopy`` EXRs); returns the
    ``generator`` record of meta.json (camera profiles, motion statistics, assets)."""
    from ..backend.ground_truth import GroundTruth
    from ..io import to_uint8
    from .camera_pipeline import (
        auto_exposure,
        develop,
        draw_profiles,
        exposure_target,
        response_curve,
    )

    cfg = settings.config
    folder = task.render_folder()
    layout = DatasetLayout(Path(task.out))
    rng = np.random.default_rng(np.random.SeedSequence([task.seed, 0xCA3E7A]))
    profiles = draw_profiles(
        cfg.camera,
        rng,
        (cfg.render.exposure_time, cfg.render.gs_exposure_time),
        cfg.render.width,
    )
    gain = auto_exposure(read_exr(folder.image("gs_sharp", 0)), exposure_target(cfg.camera))
    timing = renderer.desc.sensor.timing
    exposure = {"rs": timing.exposure_time, "gs": timing.gs_exposure_time}
    truth = GroundTruth(renderer)
    stats, rowcopy = [], {}
    for k in range(cfg.render.frames):
        for cam, stream, kind in (
            ("rs", "rs_blur", layout.ROLLING),
            ("gs", "gs_sharp", layout.GLOBAL),
        ):
            noise = np.random.default_rng(
                np.random.SeedSequence([task.seed, k, _NOISE_STREAM[cam]])
            )
            if cam == "rs" and settings.recipe == "rowcopy":
                copy = rowcopy_frame(
                    renderer,
                    k,
                    cfg.render.spp,
                    task.seed,
                    profiles["rs"],
                    noise,
                    fps=settings.rowcopy_fps,
                    gain_jitter=settings.rowcopy_jitter,
                    exposure_gain=gain,
                    average=settings.rowcopy_average or None,
                    denoise_method=cfg.render.denoise,
                )
                rowcopy = copy.info
                write_exr(folder.image("rs_rowcopy", k), copy.radiance)  # noise-free, as all EXRs
                png = to_uint8(response_curve(copy.sensor, profiles["rs"]))
            else:
                radiance = read_exr(folder.image(stream, k))
                with stage("camera"):
                    png = develop(radiance, profiles[cam], exposure[cam], noise, gain)
            with stage("write"):
                check_writes(folder.meta)  # the PNGs lie outside the locked sequence folder
                write_png8(layout.frame(task.split, kind, task.name, k), png)
        with stage("ground_truth"):
            blur, skew = truth.motion_lengths(k)
        stats.append({"frame": k, "blur_px": _percentiles(blur), "skew_px": _percentiles(skew)})
    return {
        "dataset_seed": settings.seed,
        "index": task.index,
        "split": task.split,
        "sequence_seed": task.seed,
        "scene": scene.summary,
        "exposure_gain": gain,
        "recipe": settings.recipe,
        "rowcopy": rowcopy or None,
        "camera_pipeline": {c: dataclasses.asdict(p) for c, p in profiles.items()},
        "motion_stats": stats,
        "motion_stats_note": "per frame, over every 8th pixel: blur = image path length over the RS "
        "exposure of the point seen at the line centre; skew = |rs_to_gs|",
        "assets": [
            {"name": a.name, "source": a.source, "licence": a.licence} for a in scene.assets
        ],
    }


def _percentiles(x: np.ndarray) -> dict:
    x = x[np.isfinite(x)]
    if not len(x):
        return {"p50": 0.0, "p95": 0.0, "max": 0.0}
    return {
        "p50": float(np.percentile(x, 50)),
        "p95": float(np.percentile(x, 95)),
        "max": float(x.max()),
    }


def _summary(task: SequenceTask) -> dict:
    meta = json.loads(task.render_folder().meta.read_text())
    gen = meta.get("generator", {})
    return {
        "index": task.index,
        "split": task.split,
        "seed": task.seed,
        "name": task.name,
        "ego": gen.get("scene", {}).get("ego", {}).get("mode"),
        "frames": len(meta["frames"]),
    }
