"""The classical rolling-shutter correction, without learning (``jcd unroll``, ``jcd test
--unroll R``): the baseline every learned corrector must beat.

OpenCV's DIS optical flow (medium preset, on grey levels) from the current RS frame to the
previous one gives each pixel's motion over one frame period, read as a constant
velocity: F(x) = -v.  A line whose exposure is centred ``r * tm`` frame periods after the
middle line's (tm: the time map, ``line / (M - 1) - 0.5`` in scan order; r: the readout
span over the frame period) shows at x what the middle line's instant shows at
x - v r tm = x + F r tm.  The unrolled frame therefore fetches every pixel from
``x - F(x) r tm(x)`` (a backward remap, bilinear, borders replicated), using the flow at
the target pixel: exact for uniform motion, first order otherwise.  r = 0 is the identity.

It follows the model interface of `jcd.evaluate` (``frames_needed``, ``forward`` returning
``{"images": [...]}``), so it is scored by the same protocol and restores the same inputs
as a trained JCD.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np
import torch
import torch.nn as nn

from .conventions import is_readout_ratio
from .metrics import to_uint8

#: the most bytes of flows `dis_flow` keeps: a training run reads each window once an
#: epoch and a study scores the unroll and the oracle once per arm, so each pair's flow is
#: computed once (320x240: 0.6 MB a flow; a mirrored window is another pair)
FLOW_CACHE_BYTES = 2 * 2**30
_flows: OrderedDict[bytes, np.ndarray] = OrderedDict()


def dis_flow(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(H, W, 2) float32 flow from image a to image b: a(x) ~ b(x + F(x)).  a, b: (H, W, 3)
    or (H, W) uint8.  Read-only: the same two images give the same (cached) array."""
    import cv2

    digest = hashlib.blake2b(digest_size=16)
    for x in (a, b):
        digest.update(repr((x.shape, x.dtype.str)).encode())
        digest.update(np.ascontiguousarray(x).data)
    key = digest.digest()
    if key in _flows:
        _flows.move_to_end(key)
        return _flows[key]
    grey = [cv2.cvtColor(x, cv2.COLOR_RGB2GRAY) if x.ndim == 3 else x for x in (a, b)]
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)  # type: ignore[attr-defined]
    flow = dis.calc(grey[0], grey[1], None)
    flow.setflags(write=False)
    _flows[key] = flow
    while sum(f.nbytes for f in _flows.values()) > FLOW_CACHE_BYTES and len(_flows) > 1:
        _flows.popitem(last=False)
    return flow


def flow_batch(source: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """`dis_flow` over a batch: source, target (B, 3, H, W) in [0, 1] (read on uint8
    levels).  Returns (B, 2, H, W) float32, the flow from each source image to its target
    in pixels, without gradient."""
    flows = [
        dis_flow(*(np.ascontiguousarray(to_uint8(x[i].detach())) for x in (source, target)))
        for i in range(source.shape[0])
    ]
    return torch.from_numpy(np.stack(flows)).permute(0, 3, 1, 2).to(source.device)


def unroll(
    current: np.ndarray, previous: np.ndarray, time_map: np.ndarray, readout_ratio: float
) -> np.ndarray:
    """The current RS frame unrolled to its middle line's instant.

    current, previous: (H, W, 3) uint8 RS frames; time_map: (H, W) float, each pixel's line
    time in scan order (``line / (M - 1) - 0.5``).  Returns (H, W, 3) uint8.
    """
    import cv2

    if readout_ratio == 0:
        return current.copy()
    flow = dis_flow(current, previous)
    h, w = current.shape[:2]
    ys, xs = np.mgrid[:h, :w].astype(np.float32)
    shift = flow * (readout_ratio * time_map.astype(np.float32))[..., None]
    return cv2.remap(
        current,
        xs - shift[..., 0],
        ys - shift[..., 1],
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )


def unroll_batch(
    previous: torch.Tensor,
    current: torch.Tensor,
    time_map: torch.Tensor,
    readout_ratio: torch.Tensor | float | None = None,
) -> torch.Tensor:
    """`unroll` over a batch: previous, current (B, 3, H, W) in [0, 1]; time_map
    (B, 1, H, W); readout_ratio (B,), one number, or None (1.0).  Returns (B, 3, H, W) in
    [0, 1] on uint8 levels, without gradient (OpenCV's flow is not differentiable)."""
    b = current.shape[0]
    ratios = torch.ones(b) if readout_ratio is None else torch.as_tensor(readout_ratio).float()
    ratios = ratios.expand(b) if ratios.dim() == 0 else ratios
    out = []
    for i in range(b):
        prev, cur = (np.ascontiguousarray(to_uint8(x[i].detach())) for x in (previous, current))
        img = unroll(cur, prev, time_map[i, 0].detach().cpu().numpy(), float(ratios[i]))
        out.append(torch.from_numpy(img).permute(2, 0, 1).float() / 255.0)
    return torch.stack(out).to(current.device)


class ClassicalUnroll(nn.Module):
    """`unroll` behind JCD's interface.

    forward(frames, time_map): frames (B, n >= 2, 3, H, W) RS frames in [0, 1], previous
    first and current second; time_map (B, 1, H, W).  Returns {"images": [(B, 3, H, W)]},
    the unrolled current frames, quantised to uint8 levels as the protocol scores them.
    Its own readout ratio is used (a study scores it with each test set's).
    """

    def __init__(self, readout_ratio: float = 1.0, frames_needed: int = 2):
        super().__init__()
        if not is_readout_ratio(readout_ratio):
            raise ValueError(f"readout ratio {readout_ratio}: must be in [0, 2]")
        self.readout_ratio = readout_ratio
        #: the window it is given (2: pairs; 3: scored like a three-frame JCD); it reads two
        self.frames_needed = frames_needed

    def forward(self, frames: torch.Tensor, time_map: torch.Tensor, readout_ratio=None) -> dict:
        return {"images": [unroll_batch(frames[:, 0], frames[:, 1], time_map, self.readout_ratio)]}
