"""Dataset statistics: motion distributions (and, in `rssim stats`, the striping index).

Blur length and RS skew come from each sequence's meta.json (``generator.motion_stats``,
computed from the renderer's own poses and geometry: see rssim.backend.ground_truth).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...layout import DatasetLayout, RenderFolder


def motion_values(metas: list[dict], key: str, stat: str = "p95") -> np.ndarray:
    """Per-frame ``stat`` of ``key`` ("blur_px" or "skew_px") over the given sequences."""
    return np.array(
        [f[key][stat] for m in metas for f in m["generator"]["motion_stats"]], dtype=float
    )


def motion_histogram(metas: list[dict], splits: list[str], path: Path) -> None:
    """Histogram PNG of per-frame p95 blur length and RS skew, one colour per split."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ...io import atomic_path

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, key, title in (
        (axes[0], "blur_px", "blur length (p95 per frame)"),
        (axes[1], "skew_px", "RS skew |rs_to_gs| (p95 per frame)"),
    ):
        every = motion_values(metas, key)
        hi = max(float(every.max()) if len(every) else 1.0, 1.0)
        bins = np.linspace(0, hi * 1.05, 30)
        for split in sorted(set(splits)):
            vals = motion_values([m for m, s in zip(metas, splits) if s == split], key)
            ax.hist(vals, bins=bins, alpha=0.6, label=f"{split} ({len(vals)} frames)")
        ax.set_xlabel("pixels")
        ax.set_ylabel("frames")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8)
    fig.suptitle(f"rssim motion distribution: {len(metas)} sequences", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)


def sequence_pngs(folder: Path, meta: dict, kind: str, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``kind`` ("rolling" or "global") PNG of frame k of the dataset sequence whose
    rssim folder is ``folder``, and its noise-free reference: (H, W, 3) float64 each.

    The reference is `metrics.noise_free_reference` of the EXR the PNG was developed from
    (rs_blur, rs_rowcopy for the row-copy recipe, gs_sharp) through the camera recorded
    in meta.json: what the PNG would be without noise (and, for row copy, jitter).
    """
    from ...errors import RssimError
    from ...io import read_exr, read_png
    from ..camera_pipeline import profile_from_record
    from .image_figures import noise_free_reference

    gen, timing = meta["generator"], meta["timing"]
    cam, stream, exposure = {
        "rolling": (
            "rs",
            "rs_rowcopy" if gen.get("recipe") == "rowcopy" else "rs_blur",
            timing["exposure_time"],
        ),
        "global": ("gs", "gs_sharp", timing["gs_exposure_time"]),
    }[kind]
    exr = RenderFolder(folder).image(stream, k)
    if not exr.is_file():
        raise RssimError(f"{exr}: missing (the striping reference of {kind} frame {k})")
    profile = profile_from_record(
        gen["camera_pipeline"][cam], f"{folder / 'meta.json'}: camera_pipeline.{cam}"
    )
    ref = noise_free_reference(read_exr(exr), profile, exposure, gen["exposure_gain"])
    located = DatasetLayout.of_render_folder(folder)
    if located is None:
        raise RssimError(f"{folder}: not a dataset sequence's render folder (<split>/rssim/<seq>)")
    layout, split, name = located
    path = layout.frame(split, kind, name, k)
    png = read_png(path).astype(np.float64)
    if png.shape != ref.shape:
        raise RssimError(
            f"{path}: {png.shape[1::-1]} image, but its EXR {exr.name} is {ref.shape[1::-1]}"
        )
    return png, ref.astype(np.float64)


def _calibrate_figures(metas: list[dict]) -> dict:
    """`rssim calibrate`'s figures of the ground truth: quantiles over frames of the
    per-frame p50 and p95 |rs_to_gs|, scaled to calibrate's width."""
    from .instrument import WIDTH, summarize

    frames = [
        {stat: f["skew_px"][stat] * WIDTH / m["film"]["crop_size"][0] for stat in ("p50", "p95")}
        for m in metas
        for f in m["generator"]["motion_stats"]
    ]
    return summarize(frames)


def dataset_stats(out: Path) -> dict:
    """Per split: median striping index of the rolling and the global PNGs, each against
    its noise-free reference (`sequence_pngs`), blur/skew distributions from the
    sequences' meta.json (also as `rssim calibrate` reports them), and the picture
    figures of `rssim calibrate` (edge density, spectrum slope, brightness, colourfulness,
    RS/GS sharpness ratio)."""
    from ...errors import RssimError
    from ...io import read_json
    from .image_figures import image_figures, striping_index, summarize_figures, to_grey

    layout = DatasetLayout(Path(out))
    sequences = layout.complete_sequences()
    if not sequences:
        raise RssimError(f"{out}: no complete rssim sequences (no <split>/rssim/<seq>/meta.json)")
    per_split: dict[str, dict] = {}
    for split, name in sequences:
        folder = layout.render_folder(split, name)
        meta_path = folder.meta
        meta = read_json(meta_path, "meta.json")
        s = per_split.setdefault(
            split, {"sequences": 0, "rolling": [], "global": [], "metas": [], "pictures": []}
        )
        s["sequences"] += 1
        s["metas"].append(meta)
        try:
            for k in meta["frames"]:
                frame = {}
                for kind in ("rolling", "global"):
                    png, ref = sequence_pngs(folder.root, meta, kind, k)
                    s[kind].append(striping_index(png, ref))
                    frame[kind] = png / 255  # each PNG read once for both figures
                s["pictures"].append(image_figures(to_grey(frame["rolling"]), frame["global"]))
            motion_values([meta], "blur_px")
        except (KeyError, TypeError) as e:
            raise RssimError(
                f"{meta_path}: not a meta.json written by rssim generate ({type(e).__name__}: {e})"
            )
    report = {}
    for split, s in sorted(per_split.items()):
        blur, skew = motion_values(s["metas"], "blur_px"), motion_values(s["metas"], "skew_px")
        report[split] = {
            "sequences": s["sequences"],
            "frames": len(s["rolling"]),
            "striping_index_rolling": float(np.median(s["rolling"])),
            "striping_index_global": float(np.median(s["global"])),
            "blur_px_p95": {"median": float(np.median(blur)), "max": float(blur.max())},
            "skew_px_p95": {"median": float(np.median(skew)), "max": float(skew.max())},
            "rs_to_gs_at_640px": _calibrate_figures(s["metas"]),
            "image_at_320px": summarize_figures(s["pictures"]),
            "recipe": s["metas"][0]["generator"].get("recipe", "rssim"),
        }
    return report
