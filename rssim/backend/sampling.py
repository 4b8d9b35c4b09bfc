"""How a render's samples are drawn and batched (no scene, no integrator): equal time
slices of a frame's span, wavefronts, per-launch seeds and the aligned
buffers that keep drjit's kernel cache warm.  The time of each sample is
`rssim.description.timing.sample_times`; the estimator that uses all this is
`rssim.backend.renderer`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mitsuba as mi
import numpy as np

#: Most rays traced in one wavefront (bounds memory: a few dozen bytes per lane; 640x480
#: at 16 spp peaked 0.11 GiB higher than with 2^20, and ran 1.2x faster with moving objects).
CHUNK = 1 << 22
#: Most samples binned at once (Npix x samples-per-block); float64 times, 8 B each.
BLOCK = 1 << 23


@dataclass(frozen=True)
class TimeSlices:
    """``count`` equal time slices of [t0, t1]; moving objects are posed at slice centres,
    which keeps them within ``error_px`` of their exact image position."""

    t0: float
    t1: float
    count: int
    error_px: float

    @property
    def width(self) -> float:
        return (self.t1 - self.t0) / self.count if self.t1 > self.t0 else 1.0

    def slot(self, times: np.ndarray) -> np.ndarray:
        """Slice index (int64, same shape) of each time."""
        return np.clip(((times - self.t0) / self.width).astype(np.int64), 0, self.count - 1)

    def centre(self, j: int) -> float:
        return (self.t0 + self.t1) / 2 if self.count == 1 else self.t0 + (j + 0.5) * self.width

    def bounds(self, j: int) -> tuple[float, float]:
        return self.t0 + j * self.width, self.t0 + (j + 1) * self.width


def wavefronts(n: int, chunk: int = CHUNK) -> list[tuple[int, int, int]]:
    """Split n items into the fewest (start, stop, size) launches of at most ``chunk``,
    all of one size (the last one padded).  Each launch costs a trace of the integrator
    (~0.1-0.6 s); drjit 1.5 keeps the wavefront size out of the kernel, so any size
    reuses the compiled kernel."""
    count = -(-n // chunk)
    size = -(-n // count)
    return [(i * size, min((i + 1) * size, n), size) for i in range(count)]


def multijitter_count(spp: int) -> int:
    """The sample_count to give Mitsuba's ``multijitter`` for pixels of ``spp`` samples:
    spp itself where it keeps it (a grid of isqrt(n) x ceil(n / isqrt(n)) cells), else the
    smallest multiple of spp it keeps (a pixel then takes the first spp of its pattern)."""
    count = spp
    while math.isqrt(count) * -(-count // math.isqrt(count)) != count:
        count += spp
    return count


def jit_float(a: np.ndarray) -> mi.Float:
    """mi.Float over a 64-byte-aligned float32 copy of ``a``.

    drjit maps numpy memory without copying and writes the buffer's alignment into
    the kernel, so unaligned inputs would recompile the kernel on every pass.
    """
    a = np.asarray(a, dtype=np.float32).ravel()
    buf = np.empty(a.size + 16, dtype=np.float32)
    off = (-buf.ctypes.data % 64) // 4
    out = buf[off : off + a.size]
    out[...] = a
    return mi.Float(out)


def seed32(*parts: int) -> int:
    return int(np.random.SeedSequence([int(p) & 0xFFFFFFFF for p in parts]).generate_state(1)[0])
