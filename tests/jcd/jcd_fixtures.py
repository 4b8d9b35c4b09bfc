"""Tiny on-disk datasets in each layout, and a tiny training config."""

from pathlib import Path

import numpy as np
from PIL import Image


def _frame(rng, h, w, shift):
    y, x = np.mgrid[:h, :w]
    img = np.stack([np.sin((x + shift) / 3.0), np.cos(y / 4.0), np.sin((x + y + shift) / 5.0)], -1)
    img = 0.5 + 0.4 * img + rng.normal(0, 0.02, img.shape)
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)


def make_bsrscd(root: Path, splits=("train", "test"), seqs=2, frames=5, h=32, w=32, seed=0):
    rng = np.random.default_rng(seed)
    for split in splits:
        for s in range(seqs):
            for kind, off in (("rolling", 0.7), ("global", 0.0)):
                d = root / split / kind / f"{s:04d}"
                d.mkdir(parents=True, exist_ok=True)
                for k in range(frames):
                    Image.fromarray(_frame(rng, h, w, 2 * k + off)).save(d / f"{k:05d}.png")
    return root


def make_fastec(root: Path, split="train", seqs=2, frames=4, h=32, w=32, seed=1):
    rng = np.random.default_rng(seed)
    for s in range(seqs):
        d = root / split / f"seq{s}"
        d.mkdir(parents=True, exist_ok=True)
        for k in range(frames):
            Image.fromarray(_frame(rng, h, w, 2 * k + 0.7)).save(d / f"{k:03d}_rolling.png")
            Image.fromarray(_frame(rng, h, w, 2 * k)).save(d / f"{k:03d}_global_middle.png")
    return root


TINY_CONFIG = """
[model]
width = 0.25

[loss]
perceptual_weight = 0.0

[data]
root = "{root}"
crop = [16, 16]
batch_size = 2

[train]
epochs = 2
lr = 1e-3
seed = 5
checkpoint_every = 2
log_every = 1
device = "cpu"
"""


#: holds the folder given as its argument as any rssim or jcd writer does, says "locked" on
#: stdout, then waits for stdin to close
HOLD_LOCK = """
import sys
from pathlib import Path
from folderlock import FolderLock
with FolderLock(Path(sys.argv[1])):
    print("locked", flush=True)
    sys.stdin.read()
"""
