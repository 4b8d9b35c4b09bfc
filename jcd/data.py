"""Datasets: BS-RSCD layout (which rssim writes), Fastec-RS and pairs layouts, mixtures.

The layouts are the on-disk contract of docs/conventions.md (jcd imports nothing from rssim).

* BS-RSCD / rssim: ``ROOT/<split>/rolling/<seq>/<int>.png`` (RS blurry input) and
  ``ROOT/<split>/global/<seq>/<int>.png`` (GS sharp target).  For rssim data the scan
  direction and the readout ratio come from ``ROOT/<split>/rssim/<seq>/meta.json`` when
  present, and the RS -> GS displacement from ``.../rssim/<seq>/gt/rs_to_gs/<int>.exr``
  (channels dx, dy) where rssim wrote it.
* Fastec-RS: ``ROOT/<split>/<seq>/NNN_rolling.png`` and ``NNN_global_middle.png``.
* pairs: ``ROOT/<seq>/rs_0.png, rs_1.png, gs_1.png`` (no split folders: the split is
  ignored): two RS frames and the GS target of the second.

Each item is a window of 3 frames (previous, current, next) around a current frame that
has both neighbours, or of 2 (previous, current) for single-warp models, with the
row-time map of the reference, built on the full frame before cropping (so a crop keeps
each row's place in the readout).  Sequences without meta.json (Fastec-RS, pairs, real
BS-RSCD) scan in the direction and have the readout ratio the caller gives (default top to
bottom, 1.0).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from PIL import Image
from torch.utils.data import ConcatDataset, Dataset, Sampler

from .conventions import DIRECTIONS, LAYOUTS, PAIR_FILES


class DataError(ValueError):
    """A missing or malformed data folder or file; the message names it."""


@dataclass
class Sequence:
    """RS frames and their GS targets (None where a frame has no target: a pair's first)."""

    name: str
    inputs: list[Path]
    targets: list[Path | None]
    readout_direction: str | None = None  # None: not recorded (the caller's default applies)
    #: readout span / frame period of the camera; None: not recorded (the caller's default)
    readout_ratio: float | None = None
    #: per frame, rssim's rs_to_gs ground truth (EXR) or None
    rs_to_gs: list[Path | None] | None = None


def _frames(folder: Path, pattern: str) -> dict[int, Path]:
    rx = re.compile(pattern)
    out = {}
    for p in folder.iterdir():
        m = rx.fullmatch(p.name)
        if m:
            out[int(m.group(1))] = p
    return out


def scan_bsrscd(root: Path, split: str) -> list[Sequence]:
    rolling, glob_ = root / split / "rolling", root / split / "global"
    for d in (rolling, glob_):
        if not d.is_dir():
            raise DataError(f"{d}: missing folder (BS-RSCD layout: <split>/rolling|global/<seq>/)")
    seqs = []
    for seq in sorted(p.name for p in rolling.iterdir() if p.is_dir()):
        ins = _frames(rolling / seq, r"(\d+)\.png")
        if not (glob_ / seq).is_dir():
            raise DataError(f"{glob_ / seq}: missing folder for sequence {seq}")
        outs = _frames(glob_ / seq, r"(\d+)\.png")
        if sorted(ins) != sorted(outs):
            raise DataError(f"{rolling / seq}: frames differ from {glob_ / seq}")
        meta = root / split / "rssim" / seq / "meta.json"
        direction = readout_direction_of(meta) if meta.is_file() else None
        ratio = readout_ratio_in(meta) if meta.is_file() else None
        keys = sorted(ins)
        gt = root / split / "rssim" / seq / "gt" / "rs_to_gs"
        disp = [gt / f"{k:05d}.exr" for k in keys]
        seqs.append(
            Sequence(
                seq,
                [ins[k] for k in keys],
                [outs[k] for k in keys],
                direction,
                ratio,
                [p if p.is_file() else None for p in disp],
            )
        )
    if not seqs:
        raise DataError(f"{rolling}: no sequences")
    return seqs


def readout_direction_of(meta: Path) -> str:
    """The scan direction an rssim sequence's meta.json records (timing.readout_direction)."""
    try:
        direction = json.loads(meta.read_text())["timing"]["readout_direction"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise DataError(f"{meta}: no timing.readout_direction ({type(e).__name__})")
    if direction not in DIRECTIONS:
        raise DataError(f"{meta}: unknown readout_direction {direction!r}")
    return direction


def readout_ratio_in(meta: Path) -> float | None:
    """Readout span / frame period an rssim meta.json records (None: it records none)."""
    try:
        timing = json.loads(meta.read_text())["timing"]
        return float(timing["readout_time"]) * float(timing["frame_rate"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def read_displacement(path: Path) -> torch.Tensor:
    """(2, H, W) float32 (dx, dy) of an rssim ``rs_to_gs`` EXR; non-finite where undefined."""
    import OpenEXR

    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            ch = f.channels()
            arr = np.stack([np.asarray(ch[c].pixels, dtype=np.float32) for c in ("dx", "dy")])
    except (OSError, RuntimeError, KeyError) as e:
        raise DataError(f"{path}: cannot read the rs_to_gs channels dx, dy ({e})")
    return torch.from_numpy(arr)


def scan_fastec(root: Path, split: str) -> list[Sequence]:
    base = root / split
    if not base.is_dir():
        raise DataError(f"{base}: missing folder (Fastec-RS layout: <split>/<seq>/NNN_rolling.png)")
    seqs = []
    for seq in sorted(p.name for p in base.iterdir() if p.is_dir()):
        ins = _frames(base / seq, r"(\d+)_rolling\.png")
        outs = _frames(base / seq, r"(\d+)_global_middle\.png")
        if sorted(ins) != sorted(outs):
            raise DataError(
                f"{base / seq}: NNN_rolling.png and NNN_global_middle.png do not pair up"
            )
        keys = sorted(ins)
        seqs.append(Sequence(seq, [ins[k] for k in keys], [outs[k] for k in keys]))
    if not seqs:
        raise DataError(f"{base}: no sequences")
    return seqs


def scan_pairs(root: Path) -> list[Sequence]:
    """``ROOT/<seq>/rs_0.png, rs_1.png, gs_1.png``, sequences sorted by name."""
    if not root.is_dir():
        raise DataError(
            f"{root}: missing folder (pairs layout: <seq>/rs_0.png, rs_1.png, gs_1.png)"
        )
    seqs = []
    for seq in sorted(p for p in root.iterdir() if p.is_dir()):
        missing = [f for f in PAIR_FILES if not (seq / f).is_file()]
        if missing:
            raise DataError(
                f"{seq}: a pairs sequence needs {', '.join(PAIR_FILES)} (missing {missing[0]})"
            )
        seqs.append(
            Sequence(seq.name, [seq / "rs_0.png", seq / "rs_1.png"], [None, seq / "gs_1.png"])
        )
    if not seqs:
        raise DataError(f"{root}: no sequences (pairs layout: <seq>/rs_0.png, rs_1.png, gs_1.png)")
    return seqs


def detect_layout(root: Path, split: str) -> str:
    if (root / split / "rolling").is_dir():
        return "bsrscd"
    if (root / split).is_dir() and any((root / split).glob("*/*_rolling.png")):
        return "fastec"
    if root.is_dir() and any(root.glob("*/rs_1.png")):
        return "pairs"
    raise DataError(f"{root / split}: neither the BS-RSCD, the Fastec-RS nor the pairs layout")


def scan(
    root: str | Path,
    split: str,
    layout: str = "auto",
    readout_direction: str = "top_to_bottom",
    readout_ratio: float = 1.0,
) -> list[Sequence]:
    """The sequences of ``split`` (pairs: all of them); ``readout_direction`` and
    ``readout_ratio`` for those whose files do not record them."""
    root = Path(root)
    if layout not in LAYOUTS:
        raise DataError(f"--layout {layout!r}: choose one of {', '.join(LAYOUTS)}")
    if readout_direction not in DIRECTIONS:
        raise DataError(
            f"--readout-direction {readout_direction!r}: choose one of {', '.join(DIRECTIONS)}"
        )
    if layout == "auto":
        layout = detect_layout(root, split)
    seqs = {
        "bsrscd": lambda: scan_bsrscd(root, split),
        "fastec": lambda: scan_fastec(root, split),
        "pairs": lambda: scan_pairs(root),
    }[layout]()
    for seq in seqs:
        seq.readout_direction = seq.readout_direction or readout_direction
        seq.readout_ratio = readout_ratio if seq.readout_ratio is None else seq.readout_ratio
    return seqs


def time_map(h: int, w: int, direction: str = "top_to_bottom") -> torch.Tensor:
    """(1, H, W): each line's readout time, ``line / (M - 1) - 0.5`` in scan order."""
    if direction in ("top_to_bottom", "bottom_to_top"):
        t = torch.arange(h, dtype=torch.float32) / max(h - 1, 1) - 0.5
        t = t if direction == "top_to_bottom" else -t
        return t.view(1, h, 1).expand(1, h, w).clone()
    if direction not in ("left_to_right", "right_to_left"):
        raise DataError(f"unknown readout_direction {direction!r}")
    t = torch.arange(w, dtype=torch.float32) / max(w - 1, 1) - 0.5
    t = t if direction == "left_to_right" else -t
    return t.view(1, 1, w).expand(1, h, w).clone()


#: the smallest frame side jcd reads
MIN_SIDE = 16


def load_png(path: Path) -> torch.Tensor:
    """(3, H, W) float32 in [0, 1], scaled by the file's bit depth (8 or 16 bit; grey
    images become three equal channels)."""
    try:
        with Image.open(path) as im:
            if im.mode in (
                "I;16",
                "I;16B",
                "I;16L",
                "I",
            ):  # 16-bit grey (PIL reads 16-bit RGB as 8-bit)
                arr = np.asarray(im, dtype=np.float32) / 65535.0
                arr = np.repeat(arr[..., None], 3, -1)
            else:
                arr = np.asarray(im.convert("RGB"), dtype=np.float32) / 255.0
    except Image.DecompressionBombError as e:  # PIL's guard: ~179 M pixels and up
        raise DataError(f"{path}: too large to read safely ({e})")
    except (OSError, ValueError) as e:
        raise DataError(f"{path}: cannot read image ({e})")
    return torch.from_numpy(np.clip(arr, 0, 1)).permute(2, 0, 1).contiguous()


class RSCDWindows(Dataset):
    """Windows of ``frames`` (3: previous, current, next; 2: previous, current) over sequences.

    Item: {"frames": (frames, 3, h, w), "time_map": (1, h, w), "target": (3, h, w),
    "readout_ratio": () float32, "rs_to_gs": (2, h, w) the current frame's RS -> GS
    displacement in pixels (NaN where the data has none), "sequence": str, "index": int
    (the current frame's position)}.  Every frame with the
    neighbours its window needs and a target is a current frame.  With ``crop`` = (h, w)
    a random crop is taken; with ``mirror`` each window is also mirrored left-right and
    up-down with probability 1/2 each: frames, target, time map and rs_to_gs together,
    the field's component along the mirrored axis negated (a mirrored world seen by a
    camera whose scan is mirrored with it: the same physics).  Crop and mirrors depend
    only on (seed, epoch, item), so every worker and every resumed run sees the same.
    ``cache`` keeps each decoded window in memory (training reads every window each
    epoch; about 1.3 MB a window at 320x240).
    """

    def __init__(
        self,
        sequences: list[Sequence],
        crop: tuple[int, int] | None = None,
        seed: int = 0,
        frames: int = 3,
        mirror: bool = False,
        cache: bool = False,
    ):
        if frames not in (2, 3):
            raise DataError(f"windows of {frames} frames: jcd uses 2 or 3")
        self.sequences, self.crop, self.seed, self.epoch, self.frames = (
            sequences,
            crop,
            seed,
            0,
            frames,
        )
        self.mirror = mirror
        self._decoded: dict[int, tuple] | None = {} if cache else None
        self.items = []
        for s_idx, seq in enumerate(sequences):
            if len(seq.inputs) < frames:
                where = seq.inputs[0].parent if seq.inputs else seq.name
                hint = (
                    " (a single_warp model scores two-frame sequences)"
                    if len(seq.inputs) == 2
                    else ""
                )
                raise DataError(
                    f"{where}: sequence {seq.name} has {len(seq.inputs)} frames, a {frames}-frame "
                    f"model needs at least {frames}{hint}"
                )
            last = len(seq.inputs) - (1 if frames == 3 else 0)
            self.items += [(s_idx, i) for i in range(1, last) if seq.targets[i] is not None]

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, n: int) -> dict:
        s_idx, i = self.items[n]
        seq = self.sequences[s_idx]
        if self._decoded is not None and n in self._decoded:
            x, tm, target, disp = self._decoded[n]
        else:
            x, tm, target, disp = self._decode(seq, i)
            if self._decoded is not None:
                self._decoded[n] = (x, tm, target, disp)
        g = torch.Generator().manual_seed(hash((self.seed, self.epoch, n)) & 0x7FFFFFFF)
        if self.crop is not None:
            ch, cw = self.crop
            h, w = x.shape[-2:]
            if ch > h or cw > w:
                raise DataError(f"{seq.inputs[i]}: crop {ch}x{cw} is larger than the frame {h}x{w}")
            y0 = int(torch.randint(0, h - ch + 1, (1,), generator=g))
            x0 = int(torch.randint(0, w - cw + 1, (1,), generator=g))
            x, tm, target, disp = (
                t[..., y0 : y0 + ch, x0 : x0 + cw] for t in (x, tm, target, disp)
            )
        if self.mirror:
            for axis, component in ((-1, 0), (-2, 1)):
                if int(torch.randint(0, 2, (1,), generator=g)):
                    x, tm, target, disp = (t.flip(axis) for t in (x, tm, target, disp))
                    disp[component] = -disp[component]  # flip made a copy: the cache keeps its own
        ratio = 1.0 if seq.readout_ratio is None else seq.readout_ratio
        return {
            "frames": x,
            "time_map": tm,
            "target": target,
            "readout_ratio": torch.tensor(ratio, dtype=torch.float32),
            "rs_to_gs": disp,
            "sequence": seq.name,
            "index": i,
        }

    def _decode(self, seq: Sequence, i: int) -> tuple:
        """The full-frame window around frame i: (frames, time map, target, rs_to_gs)."""
        paths = seq.inputs[i - 1 : i - 1 + self.frames]
        frames = [load_png(p) for p in paths]
        target_path = seq.targets[i]
        assert target_path is not None  # items are the frames with targets
        target = load_png(target_path)
        for p, f in zip([*paths, target_path], [*frames, target]):
            if f.shape != frames[1].shape:
                raise DataError(
                    f"{p}: size {tuple(f.shape[1:])} differs from {seq.inputs[i]} "
                    f"{tuple(frames[1].shape[1:])}"
                )
        x = torch.stack(frames)
        _, _, h, w = x.shape
        if min(h, w) < MIN_SIDE:  # the flow, the SSIM window and JCD's 1/4 scale need room
            raise DataError(
                f"{paths[1]}: {w}x{h} px: jcd needs frames of at least {MIN_SIDE} px a side"
            )
        tm = time_map(h, w, seq.readout_direction or "top_to_bottom")
        gt_path = seq.rs_to_gs[i] if seq.rs_to_gs else None
        disp = read_displacement(gt_path) if gt_path else torch.full((2, h, w), math.nan)
        if disp.shape[1:] != (h, w):
            raise DataError(f"{gt_path}: size {tuple(disp.shape[1:])} differs from {paths[1]}")
        return x, tm, target, disp


class Mixture(ConcatDataset):
    """Several `RSCDWindows` with sampling weights (probability of a source ~ weight)."""

    def __init__(self, parts: list[RSCDWindows], weights: list[float]):
        super().__init__(parts)
        self.parts, self.weights = parts, [float(w) for w in weights]

    def set_epoch(self, epoch: int) -> None:
        for p in self.parts:
            p.set_epoch(epoch)

    def item_weights(self) -> torch.Tensor:
        """(N,) sampling weight of every item: its source's weight / the source's size."""
        return torch.cat(
            [
                torch.full((len(p),), w / len(p), dtype=torch.float64)
                for p, w in zip(self.parts, self.weights)
            ]
        )


class WeightedDistributedSampler(Sampler):
    """Draws len(dataset) items with replacement, probability ~ item weight, from a
    generator seeded with (seed, epoch); each of ``num_replicas`` ranks takes every
    num_replicas-th draw.  Deterministic for a given seed and epoch."""

    def __init__(self, weights: torch.Tensor, num_replicas: int = 1, rank: int = 0, seed: int = 0):
        self.weights, self.num_replicas, self.rank, self.seed, self.epoch = (
            weights,
            num_replicas,
            rank,
            seed,
            0,
        )
        self.per_rank = len(weights) // num_replicas

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __iter__(self):
        g = torch.Generator().manual_seed(self.seed * 1000003 + self.epoch)
        draws = torch.multinomial(
            self.weights, self.per_rank * self.num_replicas, replacement=True, generator=g
        )
        return iter(draws[self.rank :: self.num_replicas].tolist())

    def __len__(self) -> int:
        return self.per_rank
