"""`jcd infer`: restore a folder of RS frames or a video, at any resolution.

Frames are padded to multiples of 4 (replicate) and cropped back.  The first and last
frame have only one neighbour: the window repeats the current frame there.  Video is
read and written with PyAV (torchvision no longer decodes video).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import torch

from folderlock import FolderLock

from .config import resolve_device
from .data import MIN_SIDE, DataError, load_png, time_map
from .evaluate import corrector, restore
from .metrics import to_uint8

VIDEO_SUFFIXES = {".mp4", ".avi", ".mov", ".mkv", ".webm"}


def _natural(p: Path):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name)]


def read_frames(src: Path) -> tuple[list[torch.Tensor], float | None]:
    """(list of (3, H, W) float tensors, frame rate or None for a folder)."""
    if src.is_dir():
        files = sorted(
            (p for p in src.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg")),
            key=_natural,
        )
        if not files:
            raise DataError(f"{src}: no .png/.jpg frames")
        frames = [load_png(p) for p in files]
        return frames, None
    if src.suffix.lower() not in VIDEO_SUFFIXES:
        raise DataError(
            f"{src}: not a folder of frames or a video ({', '.join(sorted(VIDEO_SUFFIXES))})"
        )
    import av

    try:
        with av.open(str(src)) as container:
            stream = container.streams.video[0]
            rate = float(stream.average_rate or 15)
            frames = [
                torch.from_numpy(f.to_ndarray(format="rgb24").astype(np.float32) / 255).permute(
                    2, 0, 1
                )
                for f in container.decode(stream)
            ]
    except av.error.FFmpegError as e:
        raise DataError(f"{src}: cannot decode video ({e})")
    if not frames:
        raise DataError(f"{src}: no frames")
    return frames, rate


def write_video(path: Path, frames: list[np.ndarray], rate: float) -> None:
    import av

    with av.open(str(path), "w") as container:
        try:
            stream = container.add_stream("libx264", rate=round(rate))
        except (av.error.FFmpegError, ValueError):  # a build without x264
            stream = container.add_stream("mpeg4", rate=round(rate))
        stream.height, stream.width = frames[0].shape[:2]
        stream.pix_fmt = "yuv420p"
        for f in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(f, format="rgb24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def infer(
    ckpt: str | Path | None,
    src: str | Path,
    out: str | Path,
    device: str = "cpu",
    direction: str = "top_to_bottom",
    progress: bool = True,
    unroll_ratio: float | None = None,
    readout_ratio: float = 1.0,
    overwrite: bool = False,
) -> list[Path]:
    """Restore every frame of ``src`` with ``ckpt``'s model (or, with ``unroll_ratio``,
    the classical unroll) into ``out``; ``readout_ratio``: the camera's (models with
    correctors read it, `jcd.correctors`).  Files of ``out`` that the run would replace
    are an error unless ``overwrite``; ``out`` may never be the input folder."""
    from tqdm import tqdm

    device = resolve_device(device)
    src, out = Path(src), Path(out)
    if src.is_dir() and out.resolve() == src.resolve():
        raise DataError(f"--out {out}: is the --input folder (its frames would be replaced)")
    model, _ = corrector(ckpt, unroll_ratio, device)
    frames, rate = read_frames(src)
    names = [f"{i:05d}.png" for i in range(len(frames))]
    names += [] if rate is None else [f"{src.stem}_restored.mp4"]
    taken = [n for n in names if (out / n).exists()]
    if taken and not overwrite:
        raise DataError(
            f"--out {out}: holds {len(taken)} file(s) this run writes ({taken[0]}, ...); "
            f"--overwrite replaces them"
        )
    shape = frames[0].shape
    if min(shape[1:]) < MIN_SIDE:  # the flow and JCD's 1/4 scale need room
        raise DataError(
            f"{src}: {shape[2]}x{shape[1]} px: jcd needs frames of at least {MIN_SIDE} px a side"
        )
    for i, f in enumerate(frames):
        if f.shape != shape:
            raise DataError(
                f"{src}: frame {i} is {tuple(f.shape[1:])}, frame 0 is {tuple(shape[1:])}"
            )
    with FolderLock(out, error=DataError):  # one writer per output folder
        tm = time_map(shape[1], shape[2], direction).to(device)
        written, restored = [], []
        for i in tqdm(range(len(frames)), desc="jcd infer", disable=not progress, file=sys.stderr):
            window = torch.stack(
                [frames[max(i - 1, 0)], frames[i], frames[min(i + 1, len(frames) - 1)]]
            ).to(device)
            img = to_uint8(restore(model, window, tm, readout_ratio).cpu())
            from PIL import Image

            path = out / names[i]
            Image.fromarray(img).save(path)
            written.append(path)
            restored.append(img)
        if rate is not None:
            video = out / names[-1]
            write_video(video, restored, rate)
            written.append(video)
    return written
