"""`rssim preview PATH`: a contact sheet PNG and an animated GIF of a render or sequence,
or, for a dataset root, one sheet of random sequences (`dataset_sheet`).

PATH is an `rssim render` folder (holds meta.json) or a dataset sequence's rssim folder
(``OUT/<split>/rssim/<seq>``), whose ``rolling``/``global`` PNGs (after the camera
pipeline) are then shown instead of the plain previews.  Sheet rows: first, middle and
last frame; columns: rolling, global, |rolling - global| (x4), and ground truth in false
colour when present (depth: inverse depth; rs_to_gs and flow_fwd: flow colour wheel;
object_id: one colour per object).  The GIF plays rolling | global
side by side at the frame rate.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import RssimError
from ..io import atomic_path, read_gt, read_png
from ..layout import DatasetLayout, RenderFolder, frame_name


def _load_png(path: Path) -> np.ndarray:
    """(H, W, 3) uint8 of a frame PNG (grey, alpha and 16-bit files too); one-line errors."""
    a = read_png(path)
    if a.dtype == np.uint16:
        a = (a >> 8).astype(np.uint8)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, -1)
    return np.ascontiguousarray(a[..., :3].astype(np.uint8))


def _sources(folder: Path, meta: dict) -> tuple:
    """(rolling dir, global dir): the developed dataset PNGs when this is a sequence."""
    located = DatasetLayout.of_render_folder(folder)
    if located is not None:
        layout, split, name = located
        return layout.sequence(split, layout.ROLLING, name), layout.sequence(
            split, layout.GLOBAL, name
        )
    streams = meta.get("streams", [])
    if not streams:
        raise RssimError(f"{folder}: meta.json lists no streams")
    # an RS and a GS stream when both were rendered, else the streams there are
    rs = next((s for s in ("rs_blur", "rs_sharp") if s in streams), streams[0])
    gs = next((s for s in ("gs_sharp", "gs_blur") if s in streams), streams[-1])
    return folder / rs, folder / gs


def flow_colour(flow: np.ndarray, scale: float | None = None) -> np.ndarray:
    """(H, W, 2) px -> (H, W, 3) uint8: hue = direction, saturation = magnitude."""
    import matplotlib.colors as mcolors

    mag = np.hypot(flow[..., 0], flow[..., 1])
    scale = scale or max(float(np.percentile(mag, 99)), 1e-6)
    hue = (np.arctan2(flow[..., 1], flow[..., 0]) / (2 * np.pi)) % 1.0
    hsv = np.stack([hue, np.clip(mag / scale, 0, 1), np.ones_like(hue)], -1)
    return (mcolors.hsv_to_rgb(hsv) * 255).astype(np.uint8)


def _false_colour(kind: str, a: np.ndarray) -> np.ndarray:
    import matplotlib

    if kind == "depth":
        inv = np.where(np.isfinite(a), 1.0 / np.maximum(a, 1e-6), 0.0)
        inv = inv / max(float(np.percentile(inv, 99)), 1e-9)
        return (matplotlib.colormaps["magma"](np.clip(inv, 0, 1))[..., :3] * 255).astype(np.uint8)
    if kind in ("rs_to_gs", "flow_fwd", "flow_bwd"):
        return flow_colour(a)
    if kind == "object_id":
        lut = (matplotlib.colormaps["tab20"](np.arange(20))[:, :3] * 255).astype(np.uint8)
        out = lut[(a.astype(int) - 1) % 20]
        out[a == 0] = 40
        return out
    t = (a - a.min()) / max(float(a.max() - a.min()), 1e-12)
    return (matplotlib.colormaps["viridis"](t)[..., :3] * 255).astype(np.uint8)


def preview_folder(folder: str | Path, sheet: Path, gif: Path) -> tuple[Path, Path]:
    """Write the contact sheet and GIF of ``folder``; returns their paths."""
    folder = Path(folder)
    meta_path = RenderFolder(folder).meta
    if not meta_path.is_file():
        raise RssimError(f"{folder}: not an rssim render folder (no meta.json)")
    try:
        meta = json.loads(meta_path.read_text())
        list(meta["frames"])
    except (ValueError, KeyError, TypeError):
        raise RssimError(f"{meta_path}: not an rssim meta.json")
    return write_preview(folder, meta, sheet, gif)


def write_preview(folder: Path, meta: dict, sheet: Path, gif: Path) -> tuple[Path, Path]:
    """`preview_folder` with the folder's meta.json content given (``rssim generate
    --preview`` previews a sequence just before its meta.json is written)."""
    from PIL import Image, ImageDraw

    frames = list(meta["frames"])
    rs_dir, gs_dir = _sources(folder, meta)
    render = RenderFolder(folder)
    kinds = [
        k for k in ("depth", "rs_to_gs", "flow_fwd", "object_id") if render.gt(k, 0).parent.is_dir()
    ]
    picks = sorted({frames[0], frames[len(frames) // 2], frames[-1]})
    rows, labels = [], ["rolling", "global", "|diff| x4", *kinds]
    for k in picks:
        try:
            rs, gs = (
                _load_png(rs_dir / frame_name(k, "png")),
                _load_png(gs_dir / frame_name(k, "png")),
            )
        except OSError as e:
            raise RssimError(f"{folder}: frame {k} is missing ({e.strerror or e})")
        diff = np.clip(np.abs(rs.astype(int) - gs.astype(int)) * 4, 0, 255).astype(np.uint8)
        tiles = [rs, gs, diff] + [_false_colour(g, read_gt(render.gt(g, k), g)) for g in kinds]
        rows.append(np.concatenate(tiles, 1))
    grid = np.concatenate(rows, 0)
    h, w = rs.shape[:2]
    img = Image.fromarray(np.concatenate([np.full((18, grid.shape[1], 3), 255, np.uint8), grid], 0))
    draw = ImageDraw.Draw(img)
    for i, text in enumerate(labels):
        draw.text((i * w + 4, 3), text, fill=(0, 0, 0))
    with atomic_path(sheet) as tmp:
        img.save(tmp, format="PNG")
    fps = float(meta.get("timing", {}).get("frame_rate", 15))
    gif_frames = [
        Image.fromarray(
            np.concatenate(
                [
                    _load_png(rs_dir / frame_name(k, "png")),
                    _load_png(gs_dir / frame_name(k, "png")),
                ],
                1,
            )
        )
        for k in frames
    ]
    with atomic_path(gif) as tmp:
        gif_frames[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=gif_frames[1:],
            duration=int(1000 / fps),
            loop=0,
        )
    return sheet, gif


def dataset_sheet(
    root: str | Path, sheet: Path, count: int = 16, seed: int = 0, columns: int = 4
) -> Path:
    """PNG of ``count`` sequences of a dataset drawn at random (``seed``; all when it has
    fewer), each as its middle frame's rolling | global pair, ``columns`` pairs a row,
    labelled split/name."""
    from PIL import Image, ImageDraw

    layout = DatasetLayout(Path(root))
    sequences = layout.complete_sequences()
    if not sequences:
        raise RssimError(f"{root}: no complete sequences (neither a dataset nor a render folder)")
    rng = np.random.default_rng(seed)
    picks = sorted(rng.choice(len(sequences), size=min(count, len(sequences)), replace=False))
    tiles = []
    for i in picks:
        split, name = sequences[i]
        frames = sorted(layout.sequence(split, layout.ROLLING, name).glob("*.png"))
        if not frames:
            raise RssimError(f"{layout.sequence(split, layout.ROLLING, name)}: no frames")
        middle = frames[len(frames) // 2].name
        pair = [
            _load_png(layout.sequence(split, kind, name) / middle)
            for kind in (layout.ROLLING, layout.GLOBAL)
        ]
        tile = Image.fromarray(np.concatenate(pair, 1))
        ImageDraw.Draw(tile).text((4, 3), f"{split}/{name} RS | GS", fill=(255, 255, 0))
        tiles.append(tile)
    w, h = tiles[0].size
    rows = -(-len(tiles) // columns)
    img = Image.new("RGB", (w * min(columns, len(tiles)), h * rows), "white")
    for k, tile in enumerate(tiles):
        img.paste(tile, ((k % columns) * w, (k // columns) * h))
    with atomic_path(sheet) as tmp:
        img.save(tmp, format="PNG")
    return sheet
