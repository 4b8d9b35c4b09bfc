"""How a render's samples are drawn and batched (no scene, no integrator): equal time
slices of a frame's span, power-of-two wavefronts, per-launch seeds and the aligned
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
#: A launch's fixed cost (tracing the sensor and integrator) in traced samples: 0.1 s
#: (Mitsuba's path) to 0.2 s (rssim's, with moving objects) on two cores, ~2^17 samples.
LAUNCH_COST = 1 << 17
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
    """Split n samples into (start, stop, padded size) launches of power-of-two sizes.

    Mitsuba's sampler writes the wavefront size into the kernel as a literal, so every
    distinct size compiles a new kernel; sizes are therefore powers of two (at most
    CHUNK), reused across passes, streams and frames.  The remainder below CHUNK is
    padded to its top 1, 2 or 3 binary digits (1 to 3 launches), whichever is cheapest
    when a launch costs as much as tracing LAUNCH_COST samples.
    """
    out, start = [], 0
    while n - start >= chunk:
        out.append((start, start + chunk, chunk))
        start += chunk
    rest = n - start
    if not rest:
        return out

    def padded(bits: int) -> int:
        quantum = 1 << max(0, rest.bit_length() - bits)
        return -(-rest // quantum) * quantum

    total = min(
        (padded(b) for b in (1, 2, 3)),
        key=lambda p: p * CHUNK // chunk + LAUNCH_COST * bin(p).count("1"),
    )
    bit = 1 << total.bit_length()
    while total:
        bit >>= 1
        if total & bit:
            stop = min(start + bit, n)
            out.append((start, stop, bit))
            start, total = stop, total - bit
    return out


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
