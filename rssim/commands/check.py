"""`rssim check`: validate a scene without rendering; report and draw the timing."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..description.scene import SceneDesc, load_scene_description
from ..description.timing import STREAMS
from ..io import atomic_path
from ..memory import check_fits, render_bytes
from . import flags


def scene_facts(desc: SceneDesc, scene=None) -> dict:
    """What rssim makes of a scene: the camera, the film and -- when the loaded Mitsuba
    ``scene`` is given -- the shapes and emitters Mitsuba built from rssim's XML (tests
    compare these with what plain Mitsuba loads from the original file)."""
    sensor, film = desc.sensor, desc.sensor.film
    o = sensor.optics
    facts: dict = {
        "sensor": {
            "type": sensor.source_type,
            "fov_x": o.fov,
            "K": sensor.K.tolist(),
            "near_clip": o.near_clip,
            "far_clip": o.far_clip,
            "aperture_radius": o.aperture_radius,
            "focus_distance": o.focus_distance,
            "camera_to_world_t0": sensor.camera.matrix_at(0.0).tolist(),
        },
        "film": {
            "size": [film.width, film.height],
            "crop_offset": list(film.crop_offset),
            "crop_size": list(film.crop_size),
            "pixel_format": film.pixel_format,
            "component_format": film.component_format,
        },
    }
    if scene is not None:
        facts["shapes"] = sorted(
            [sh.id(), [float(v) for v in sh.bbox().min], [float(v) for v in sh.bbox().max]]
            for sh in scene.shapes()
        )
        facts["emitters"] = len(scene.emitters())
    return facts


def timing_report(desc: SceneDesc, facts: dict | None = None) -> str:
    t = desc.sensor.timing
    s = t.summary()
    film = desc.sensor.film
    o = desc.sensor.optics
    ms = 1e3
    lens = (
        f"thin lens r {o.aperture_radius:g}, focus {o.focus_distance:g}"
        if o.aperture_radius > 0
        else "pinhole"
    )
    lines = [
        f"scene            {desc.path}",
        f"camera           {desc.sensor.source_type} as rolling_shutter: fov_x {o.fov:.3f} deg, principal point "
        f"({desc.sensor.K[0, 2]:.2f}, {desc.sensor.K[1, 2]:.2f}) px, {lens}",
        f"film             {film.width}x{film.height} (crop {film.crop_size[0]}x{film.crop_size[1]} "
        f"at {film.crop_offset[0]},{film.crop_offset[1]}), focal length {desc.sensor.K[0, 0]:.2f} px, "
        f"{film.pixel_format} {film.component_format}",
        f"readout          {t.readout_direction}, M = {t.num_lines} lines, "
        f"line time {t.line_time * 1e6:.3f} us",
        f"frame period     {s['frame_period'] * ms:.3f} ms ({t.frame_rate:g} fps)",
        f"readout span     {s['readout_time'] * ms:.3f} ms",
        f"RS exposure      {t.exposure_time * ms:.3f} ms; GS exposure {t.gs_exposure_time * ms:.3f} ms",
        f"RS frame span    {s['rs_frame_span'] * ms:.3f} ms (first line start to last line end)",
        f"overlap w/ next  {s['overlap_with_next_frame'] * ms:.3f} ms",
        f"camera keyframes {len(desc.sensor.camera.times)}; moving objects {len(desc.objects)}"
        + (f" ({', '.join(sorted(desc.objects))})" if desc.objects else ""),
    ]
    if facts is not None and "shapes" in facts:
        ids = [i for i, _, _ in facts["shapes"] if i]
        lines.append(
            f"shapes           {len(facts['shapes'])}"
            + (f" ({', '.join(ids)})" if ids else "")
            + f"; emitters {facts['emitters']}"
        )
    return "\n".join(lines)


def timing_diagram(desc: SceneDesc, path: Path, frames: int = 2) -> None:
    """PNG: each line's exposure window (time on x, line on y) for RS and GS cameras."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = desc.sensor.timing
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    lines = np.arange(t.num_lines)
    colours = {"rs_blur": "tab:blue", "gs_sharp": "tab:orange"}
    for k in range(frames):
        for name, colour in colours.items():
            start, end = t.windows(STREAMS[name], k)
            ax.fill_betweenx(
                lines,
                start * 1e3,
                end * 1e3,
                color=colour,
                alpha=0.35 if name == "rs_blur" else 0.8,
                label=f"{name} ({'RS' if name == 'rs_blur' else 'GS'} camera)" if k == 0 else None,
                linewidth=0,
            )
        ax.axvline(t.frame_time(k) * 1e3, color="k", lw=0.8, ls="--")
    ax.set_ylim(t.num_lines - 1, 0)
    ax.set_xlabel("time (ms); dashed: frame centres t_k = k / frame_rate")
    ax.set_ylabel(f"line ({t.readout_direction})")
    ax.set_title(
        f"{Path(desc.path).name}: {t.num_lines} lines x {t.line_time * 1e6:.2f} us, "
        f"t_e {t.exposure_time * 1e3:g} ms, t_gs {t.gs_exposure_time * 1e3:g} ms"
    )
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def check_scene(
    scene: str | Path,
    diagram: str | Path | None,
    load_backend: bool = True,
    variant: str | None = None,
    defines: dict | None = None,
) -> str:
    """Validate (description and, by default, Mitsuba loading); return the report."""
    desc = load_scene_description(scene, defines)
    facts = None
    if load_backend:
        film = desc.sensor.film
        check_fits(
            render_bytes(film.width * film.height),
            f"{desc.path}: loading a {film.width}x{film.height} film",
        )
        from ..variant import select_variant

        select_variant(variant)
        from ..backend.renderer import load_mitsuba_scene

        facts = scene_facts(desc, load_mitsuba_scene(desc))
    if diagram is not None:
        timing_diagram(desc, Path(diagram))
    return timing_report(desc, facts)


HELP = "validate a scene and report/draw its timing"


def add_arguments(c) -> None:
    c.add_argument("scene", type=Path)
    c.add_argument(
        "--diagram",
        type=Path,
        default=None,
        help="timing diagram PNG (default: <scene stem>_timing.png here)",
    )
    flags.add_variant(c)
    flags.add_defines(c)


def run(args, argv: list[str]) -> None:
    diagram = args.diagram or Path(f"{args.scene.stem}_timing.png")
    print(check_scene(args.scene, diagram, variant=args.variant, defines=dict(args.defines)))
    print(f"timing diagram  {diagram}")
