"""Refusing jobs that cannot fit in memory, before they start.

The figures are measured peaks (``/usr/bin/time -f %M`` of ``rssim render`` on the demo
street, one frame, 16 spp, ``--gt all``, llvm_ad_rgb, two cores; 2026-12-18, moving cars
exact): about 0.9 GB of fixed cost (drjit, Mitsuba, the static and per-object scenes,
kernels and wavefronts, bounded by the renderer's CHUNK) plus about 1.3 KB per film pixel
(64x48: 0.88 GiB, 640x480: 1.34 GiB, 1280x960: 2.47 GiB).  Estimates use 1 GiB plus
1.5 KB per pixel, so they err on the safe side.  A job whose estimate exceeds the limit -- 80 %
of the memory this machine has available, or ``--max-memory GIB`` -- is refused with one
line saying both numbers and how to override.
"""

from __future__ import annotations

import os

from .errors import RssimError

GIB = 1 << 30
FIXED_BYTES = 1 << 30
RENDER_BYTES_PER_PIXEL = 1536
#: the camera pipeline (float64 copies of an RGB frame, CFA, demosaic) per developed frame
DEVELOP_BYTES_PER_PIXEL = 256
#: a row-copy sub-frame is kept clean and exposed, float32 RGB each
SUBFRAME_BYTES_PER_PIXEL = 24


def available_bytes() -> int:
    """MemAvailable of /proc/meminfo (Linux), else the physical memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def render_bytes(pixels: int) -> int:
    """Peak memory of one render job on a film of ``pixels`` (full film) pixels."""
    return FIXED_BYTES + RENDER_BYTES_PER_PIXEL * pixels


def memory_limit(max_memory_gib: float | None = None) -> tuple[float, str]:
    """(the bytes a job may use, where that limit comes from)."""
    if max_memory_gib is not None:
        return max_memory_gib * GIB, f"--max-memory {max_memory_gib:g}"
    return (
        0.8 * available_bytes(),
        "80% of this machine's available memory; override with --max-memory GIB",
    )


def check_fits(need: int, what: str, max_memory_gib: float | None = None) -> None:
    """Raise a one-line RssimError when ``need`` bytes exceed the limit."""
    limit, source = memory_limit(max_memory_gib)
    if need > limit:
        raise RssimError(
            f"{what} needs about {need / GIB:.1f} GiB of memory, more than the limit of "
            f"{limit / GIB:.1f} GiB ({source})"
        )
