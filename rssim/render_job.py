"""`rssim render`: a scene -> the docs/conventions.md output folder, resumably.

Layout: ``DIR/<stream>/<k:05d>.exr`` (linear float32 RGB) and ``.png`` (sRGB preview),
``DIR/meta.json`` written last.  ``DIR/.rssim-job.json`` identifies the job (scene bytes
and every setting) and ``DIR/.rssim-progress/<stream>_<k>.json`` marks a finished image
pair: a rerun of the same job skips those, so a killed run resumes and ends
byte-identical to an uninterrupted one.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from folderlock import FolderLock

from . import __version__
from .denoise import DEFAULT_METHOD as DEFAULT_DENOISE
from .denoise import check_available as check_denoiser
from .denoise import denoise
from .denoise import record as denoise_record
from .description.camera import to_opencv_pose
from .description.gt_kinds import GT_CHANNELS, GT_KINDS
from .description.motion_file import apply_motion, load_motion, motion_record, scene_xml_with_motion
from .description.scene import SceneDesc, check_object_motion, load_scene_description
from .description.timing import DEFAULT_STREAMS, STREAMS
from .errors import RssimError, WarningLog, say
from .io import (
    cannot_write,
    check_path,
    remove_stale_temps,
    write_exr,
    write_gt,
    write_json,
    write_png,
    write_text,
)
from .layout import RenderFolder, written_by_rssim
from .memory import check_fits, render_bytes
from .variant import select_variant
from .wall_time import stage

#: samples per pixel when neither --spp nor the scene's sampler says
DEFAULT_SPP = 16
#: the most samples per pixel (a pixel's samples share one 32-bit wavefront index space)
MAX_SPP = 1 << 20


@dataclass(frozen=True)
class RenderJobOptions:
    """What to render.  ``spp`` None means the scene's sampler sample_count (else DEFAULT_SPP)."""

    frames: int = 1
    start_frame: int = 0
    spp: int | None = None
    seed: int = 0
    streams: tuple[str, ...] = DEFAULT_STREAMS
    variant: str | None = None
    object_tolerance_px: float = 0.25
    #: moving objects: "exact" per ray, "slices", or "auto" (exact where the scene allows)
    object_motion: str = "auto"
    #: ``-D name=value`` overrides of the scene's ``<default>`` parameters.
    defines: tuple[tuple[str, str], ...] = ()
    #: ground-truth kinds (rssim.description.gt_kinds.GT_KINDS) written to ``gt/<kind>/``.
    gt: tuple[str, ...] = ()
    #: replace another job's files in the output folder (else that is an error)
    overwrite: bool = False
    #: memory limit in GiB (None: 80 % of what the machine has available; rssim.memory)
    max_memory_gib: float | None = None
    #: a motion file (rssim.description.motion_file) setting the scene in motion
    motion: Path | None = None
    #: Monte Carlo denoising of every image (rssim.denoise): "oidn" or "none"
    denoise: str = DEFAULT_DENOISE

    def argv(self, scene: str, out: str) -> list[str]:
        """The ``rssim render`` command line that renders these settings again: every
        setting that changes the images; the variant and memory limit (facts of a machine)
        and ``--overwrite`` are left out."""
        argv = ["rssim", "render", scene, "--out", out, "--frames", str(self.frames)]
        if self.start_frame:
            argv += ["--start-frame", str(self.start_frame)]
        if self.spp is not None:
            argv += ["--spp", str(self.spp)]
        argv += ["--seed", str(self.seed), "--streams", ",".join(self.streams)]
        if self.gt:
            argv += ["--gt", ",".join(self.gt)]
        for name, value in self.defines:
            argv += ["-D", f"{name}={value}"]
        if self.motion is not None:
            argv += ["--motion", str(self.motion)]
        if self.object_tolerance_px != RenderJobOptions.object_tolerance_px:
            argv += ["--object-tolerance-px", repr(self.object_tolerance_px)]
        return argv + ["--denoise", self.denoise, "--object-motion", self.object_motion]

    def validate(self) -> None:
        if self.frames < 1:
            raise RssimError(f"--frames must be >= 1, got {self.frames}")
        if self.start_frame < 0:
            raise RssimError(f"--start-frame must be >= 0, got {self.start_frame}")
        if self.spp is not None and not 1 <= self.spp <= MAX_SPP:
            raise RssimError(f"--spp must be in [1, {MAX_SPP}], got {self.spp}")
        if not 0 <= self.seed < 2**32:
            raise RssimError(f"--seed must be in [0, 2^32), got {self.seed}")
        for s in self.streams:
            if s not in STREAMS:
                raise RssimError(f"unknown stream {s!r}")
        for g in self.gt:
            if g not in GT_KINDS:
                raise RssimError(f"unknown ground-truth kind {g!r}")
        if self.max_memory_gib is not None and not self.max_memory_gib > 0:
            raise RssimError(f"--max-memory must be positive (GiB), got {self.max_memory_gib}")
        check_denoiser(self.denoise)
        check_object_motion(self.object_motion)


def frame_meta(desc: SceneDesc, k: int, streams) -> dict:
    """Poses at t_k and per-line windows of frame k (no rendering needed)."""
    timing = desc.sensor.timing
    tk = timing.frame_time(k)
    windows = {}
    for s in streams:
        start, end = timing.windows(STREAMS[s], k)
        windows[s] = {"start": start.tolist(), "end": end.tolist()}
    return {
        "frame": k,
        "time": tk,
        "camera_to_world": to_opencv_pose(desc.sensor.camera.matrix_at(tk)).tolist(),
        "objects_to_world": {
            oid: tr.matrix_at(tk).tolist() for oid, tr in sorted(desc.objects.items())
        },
        "line_windows": windows,
    }


def _scene_sha(desc: SceneDesc) -> str:
    """sha256 of the scene file as written, and of the files it includes (not of the
    resolved XML, which holds absolute paths: a moved or copied folder stays the same job)."""
    h = hashlib.sha256(Path(desc.path).read_bytes())
    for f in desc.included:
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def _scene_ref(desc: SceneDesc, out: Path) -> str:
    """The scene's path for meta.json: relative when it lies inside ``out`` (a
    self-contained folder stays relocatable), else absolute."""
    scene, root = Path(desc.path).resolve(), out.resolve()
    return str(scene.relative_to(root)) if scene.is_relative_to(root) else str(scene)


def _job_key(
    desc: SceneDesc, settings: RenderJobOptions, spp: int, variant: str, motion=None
) -> dict:
    extra = (
        {}
        if motion is None
        else {"motion_sha256": hashlib.sha256(motion.text.encode()).hexdigest()}
    )
    if settings.denoise != "none":
        extra["denoise"] = settings.denoise
    if settings.object_motion != "auto":
        extra["object_motion"] = settings.object_motion
    return {
        **extra,
        "scene_sha256": _scene_sha(desc),
        "frames": [settings.start_frame, settings.frames],
        "spp": spp,
        "seed": settings.seed,
        "streams": list(settings.streams),
        "variant": variant,
        "object_tolerance_px": settings.object_tolerance_px,
        "defines": [list(d) for d in settings.defines],
        "gt": list(settings.gt),
        "rssim": __version__,
    }


@dataclass
class JobRecord:
    """What a render job did, for meta.json: the resolved spp and variant, the command
    line, per-frame poses and windows, time slices and object error bounds per stream
    and frame, and the job's warnings."""

    spp: int
    variant: str
    argv: list[str] | None
    per_frame: list[dict] = field(default_factory=list)
    passes: dict[str, list[int]] = field(default_factory=dict)
    object_error_px: dict[str, list[float]] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    #: how moving objects were rendered (`Renderer.method`): exact, slices or still
    method: str = "still"


def render_scene(
    scene: str | Path,
    out: str | Path,
    settings: RenderJobOptions,
    argv: list[str] | None = None,
    progress: bool = True,
    on_frame=None,
    finish=None,
) -> Path:
    """Render ``scene`` into ``out``; returns the meta.json path.  Python API of `rssim render`.

    ``on_frame(k)`` is called after frame k's files exist (progress reporting);
    ``finish(out, meta, renderer)`` may add files and meta.json entries just before meta.json,
    which is always written last, is written.
    """
    with WarningLog() as log:
        return _render(
            scene, RenderFolder(Path(out)), settings, argv, progress, log, on_frame, finish
        )


def _render(
    scene,
    folder: RenderFolder,
    settings: RenderJobOptions,
    argv,
    progress: bool,
    log: WarningLog,
    on_frame=None,
    finish=None,
) -> Path:
    from tqdm import tqdm

    settings.validate()
    check_path(folder.root, "--out")
    desc = load_scene_description(scene, dict(settings.defines))  # validates before writing
    desc.sensor.timing.check_float32_times(
        settings.start_frame + settings.frames - 1, "--start-frame/--frames"
    )
    motion = None
    if settings.motion is not None:
        motion = load_motion(settings.motion)
        if Path(scene).resolve() == folder.scene.resolve():
            raise RssimError(
                f"--out {folder.root}: would overwrite the scene itself with the moving one; "
                f"choose another --out"
            )
        span = desc.sensor.timing.frames_span(
            settings.start_frame, settings.start_frame + settings.frames - 1
        )
        desc = apply_motion(desc, motion, span)
    film = desc.sensor.film
    check_fits(
        render_bytes(film.width * film.height),
        f"{desc.path}: rendering a {film.width}x{film.height} film",
        settings.max_memory_gib,
    )
    variant = select_variant(settings.variant)
    from .backend.renderer import Renderer

    with stage("scene_load"):
        renderer = Renderer(
            desc,
            object_tolerance_px=settings.object_tolerance_px,
            aovs=settings.denoise != "none",
            object_motion=settings.object_motion,
        )
    truth = None
    if settings.gt:
        from .backend.ground_truth import GroundTruth

        truth = GroundTruth(renderer)
    record = JobRecord(
        spp=settings.spp or desc.sensor.spp or DEFAULT_SPP, variant=variant, argv=argv
    )
    key = _job_key(desc, settings, record.spp, variant, motion)
    with FolderLock(folder.root, error=RssimError) as lock:
        resuming = _claim_folder(folder, key, settings.overwrite)
        if motion is not None:  # the scene as it moved: renders the same without the motion file
            write_text(folder.scene, scene_xml_with_motion(desc))
        frames = range(settings.start_frame, settings.start_frame + settings.frames)
        for k in tqdm(
            frames, desc="rssim render", unit="frame", disable=not progress, file=sys.stderr
        ):
            lock.check()
            _render_frame(folder, renderer, truth, settings, record, k, resuming)
            record.per_frame.append(frame_meta(desc, k, settings.streams))
            if on_frame is not None:
                on_frame(k)
        record.warnings = list(log.lines)
        record.method = renderer.method
        meta = build_meta(desc, settings, record, folder.root)
        meta["denoise"] = denoise_record(settings.denoise)
        if motion is not None:
            meta.update(
                scene=RenderFolder.SCENE,
                scene_sha256=hashlib.sha256(folder.scene.read_bytes()).hexdigest(),
                motion=motion_record(motion, desc),
            )
        if truth is not None:
            meta["gt"] = {
                "kinds": list(settings.gt),
                "object_ids": {name: i + 1 for i, name in enumerate(truth.object_names)},
                "channels": {k: list(GT_CHANNELS[k]) for k in settings.gt},
                "conventions": "docs/conventions.md ground-truth kinds; pixel centres at +0.5; "
                + (
                    "object points exact (per-ray object motion)"
                    if renderer.method == "exact"
                    else "object points within object_tolerance_px"
                ),
            }
        if finish is not None:
            finish(folder.root, meta, renderer)
        lock.check()
        write_json(folder.meta, meta)
    return folder.meta


def _claim_folder(folder: RenderFolder, key: dict, overwrite: bool) -> bool:
    """True when ``folder`` holds this very job (resume).  Otherwise make it this job's:
    another job's files there are an error, or with ``overwrite`` are removed first."""
    theirs = _read_json(folder.job) if folder.job.is_file() else None
    if theirs == key:  # resuming: a killed write's temp file goes (#37)
        for f in _rssim_frames(folder):
            if f.name.startswith("."):
                f.unlink()
        _remove_root_temps(folder)
        return True
    owned = [p for p in folder.owned(STREAMS) if p.exists()]
    if owned and not overwrite:
        what = "another render job" if theirs is not None else "files of an rssim render"
        raise RssimError(
            f"{folder.root}: holds {what} (a different scene, settings or rssim version; "
            f"see {owned[0].name}); use --overwrite to replace it, or another --out"
        )
    try:
        for f in list(_rssim_frames(folder)):  # never a file of someone else's (#37)
            f.unlink()
        for p in owned:
            if p == folder.progress_dir:
                shutil.rmtree(p)  # rssim's bookkeeping alone
            elif p.is_dir():
                kinds = list(p.glob("*/")) if p.name == "gt" else []
                for sub in [*kinds, p]:  # gt/<kind>/, then the folder: if left empty
                    if sub.is_dir() and not sub.is_symlink() and not any(sub.iterdir()):
                        sub.rmdir()
            else:
                p.unlink()
    except OSError as e:
        raise cannot_write(folder.root, e)
    _remove_root_temps(folder)
    write_json(folder.job, key)
    return False


def _remove_root_temps(folder: RenderFolder) -> None:
    """A killed run's temp files of the job's own top-level files (its frames' are
    `_rssim_frames`)."""
    names = [folder.job.name, folder.meta.name, *RenderFolder.PREVIEWS]
    remove_stale_temps(folder.root, names)


def _rssim_frames(folder: RenderFolder):
    """The files rssim writes in a render folder's streams and ground truth, where it
    writes them (``<stream>/<frame>``, ``gt/<kind>/<frame>``: frames and their temp files),
    and nothing else: ``--overwrite`` replaces a render, not a user's notes."""
    for p in folder.owned(STREAMS):
        if p == folder.progress_dir or not p.is_dir() or p.is_symlink():
            continue
        for f in p.glob("*/*" if p.name == "gt" else "*"):
            if f.is_file() and not f.is_symlink() and not f.parent.is_symlink():
                if written_by_rssim(f.name):
                    yield f


def _render_frame(
    folder: RenderFolder,
    renderer,
    truth,
    settings: RenderJobOptions,
    record: JobRecord,
    k: int,
    resuming: bool,
) -> None:
    """Every stream (and the ground truth) of frame k, skipping what a resumed job has.
    Each image's warnings are kept in its progress file and replayed, so the job's
    warnings do not depend on which run rendered which image."""
    for s in settings.streams:
        exr, png = folder.image(s, k, "exr"), folder.image(s, k, "png")
        info = folder.progress(s, k)  # written after the images
        stats = (
            _read_json(info)
            if resuming and exr.is_file() and png.is_file() and info.is_file()
            else None
        )
        if stats is None:
            with WarningLog(echo=False) as said:
                res = renderer.render(s, k, record.spp, settings.seed)
            with stage("denoise"):
                image = denoise(res.image, res.albedo, res.normal, settings.denoise, res.variance)
            film = renderer.desc.sensor.film
            with stage("write"):
                write_exr(
                    exr, image, film.pixel_format, film.component_format == "float16", res.alpha
                )
                write_png(png, image)
            stats = {
                "passes": res.passes,
                "object_error_px": res.object_error_px,
                "warnings": said.lines,
            }
            write_json(info, stats)
        for line in stats.get("warnings", []):
            say(line)
        record.passes.setdefault(s, []).append(stats["passes"])
        record.object_error_px.setdefault(s, []).append(stats["object_error_px"])
    if truth is not None:
        done = folder.progress("gt", k)
        stats = _read_json(done) if resuming and done.is_file() else None
        if stats is None:
            with WarningLog(echo=False) as said, stage("ground_truth"):
                fields = truth.frame(k, settings.gt)
            with stage("write"):
                for kind, values in fields.items():
                    write_gt(folder.gt(kind, k), kind, values)
            stats = {"gt": list(settings.gt), "warnings": said.lines}
            write_json(done, stats)
        for line in stats.get("warnings", []):
            say(line)


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


#: meta.json's pose_sampling.objects, by `Renderer.method`
OBJECT_SAMPLING = {
    "exact": "per ray, at the ray's own time (camera, bounce and shadow rays; one pass, object error 0)",
    "slices": "frozen at the centre of each time slice; passes and object_error_px per stream and frame "
    "bound the image error",
    "still": "no moving objects",
}


def build_meta(desc: SceneDesc, settings: RenderJobOptions, record: JobRecord, out: Path) -> dict:
    """meta.json of a render job (docs/conventions.md lists what it must hold)."""
    import drjit
    import mitsuba

    sensor = desc.sensor
    film = sensor.film
    return {
        "versions": {
            "rssim": __version__,
            "mitsuba": mitsuba.__version__,
            "drjit": drjit.__version__,
            "numpy": np.__version__,
        },
        "command": list(record.argv) if record.argv is not None else None,
        "scene": _scene_ref(desc, out),
        "scene_sha256": _scene_sha(desc),
        "variant": record.variant,
        "seed": settings.seed,
        "defines": dict(settings.defines),
        "streams": list(settings.streams),
        "spp": {s: record.spp for s in settings.streams},
        "sampler": desc.sensor.sampler,
        "frames": [settings.start_frame + i for i in range(settings.frames)],
        "timing": sensor.timing.summary(),
        "film": {
            "width": film.width,
            "height": film.height,
            "crop_offset": list(film.crop_offset),
            "crop_size": list(film.crop_size),
            "pixel_filter": "box",
        },
        "K": sensor.K.tolist(),
        "distortion": {"k1": sensor.distortion[0], "k2": sensor.distortion[1]},
        "conventions": {
            "K": "OpenCV: x right, y down, origin at the top-left pixel corner, pixels",
            "distortion": "OpenCV radial: pixel = K (x (1 + k1 r^2 + k2 r^4)), x = (X/Z, Y/Z), r = |x|",
            "camera_to_world": "4x4 at t_k, OpenCV camera axes (x right, y down, z forward)",
            "objects_to_world": "4x4 object-to-world at t_k (the scene's to_world)",
            "line_windows": "seconds; line i of the full film along readout_direction",
        },
        "pose_sampling": {
            "camera": "per ray, at the ray's own time (keyframes: lerp translation, slerp rotation)",
            "objects": OBJECT_SAMPLING[record.method],
            "object_motion": record.method,
            "object_tolerance_px": settings.object_tolerance_px,
            "passes": record.passes,
            "object_error_px": record.object_error_px,
        },
        "per_frame": record.per_frame,
        "warnings": list(record.warnings),
    }
