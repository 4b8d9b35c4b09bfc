"""Choosing the Mitsuba variant, once per process, at the first render (never at import time).

Order: ``cuda_ad_rgb`` when a CUDA device is usable, else ``llvm_ad_rgb`` when a usable
LLVM is found, else ``scalar_rgb`` with a warning.  drjit's LLVM backend loads
``libLLVM.so`` at run time; Debian 12's LLVM 14/15 abort inside drjit ("Cannot select
... fminimum"), so when ``DRJIT_LIBLLVM_PATH`` is unset we point it at LLVM >= 16 if one
is installed (``libllvm19`` from apt) and skip the LLVM variant when only 14/15 exist.
"""

from __future__ import annotations

import glob
import os
import re

from .errors import RssimError, warn

AUTO_ORDER = ("cuda_ad_rgb", "llvm_ad_rgb")
SUPPORTED = ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
_LLVM_GLOBS = (
    "/usr/lib/*-linux-gnu/libLLVM-*.so",
    "/usr/lib/*-linux-gnu/libLLVM.so.*",
    "/usr/lib/llvm-*/lib/libLLVM*.so*",
    "/usr/lib64/libLLVM*.so*",
)


def find_libllvm(min_major: int = 16) -> tuple[str | None, list[int]]:
    """(path of the newest libLLVM with major >= min_major or None, all majors seen)."""
    found: dict[int, str] = {}
    for pattern in _LLVM_GLOBS:
        for path in glob.glob(pattern):
            m = re.search(r"libLLVM[-.](?:so\.)?(\d+)", os.path.basename(path)) or re.search(
                r"llvm-(\d+)", path
            )
            if m:
                found.setdefault(int(m.group(1)), path)
    good = [v for v in found if v >= min_major]
    return (found[max(good)] if good else None), sorted(found)


def _llvm_usable() -> bool:
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return True
    path, majors = find_libllvm()
    if path:
        os.environ["DRJIT_LIBLLVM_PATH"] = path
        return True
    if majors:
        warn(
            f"only LLVM {', '.join(map(str, majors))} found; drjit needs LLVM >= 16 "
            f"(apt-get install libllvm19)"
        )
    return False


_selected: str | None = None


def select_variant(requested: str | None = None) -> str:
    """Set the Mitsuba variant and register rssim's plugins, once per process; return it.

    Later calls return the variant already set; asking for a different one then is an
    error (drjit cannot switch backends under loaded scenes and compiled kernels).
    """
    global _selected
    if _selected is None:
        variant = _choose(requested)
        from .backend import register_plugins

        register_plugins()
        _selected = variant
    elif requested is not None and requested != _selected:
        _require_available(requested, usable_variants())
        raise RssimError(
            f"--variant {requested!r}: this process already renders with {_selected} "
            f"(the variant is set once per process)"
        )
    return _selected


def _require_available(requested: str, available) -> None:
    if requested not in SUPPORTED or requested not in available:
        raise RssimError(
            f"--variant {requested!r} is not available here "
            f"(choose from {', '.join(v for v in SUPPORTED if v in available)})"
        )


def usable_variants() -> list[str]:
    """The variants this machine can run: built into Mitsuba *and* with a usable backend
    (a CUDA device; LLVM >= 16)."""
    llvm_ok = _llvm_usable()  # sets DRJIT_LIBLLVM_PATH before drjit is imported
    import drjit as dr
    import mitsuba as mi

    return [
        v
        for v in mi.variants()
        if not (v.startswith("cuda") and not dr.has_backend(dr.JitBackend.CUDA))
        and not (v.startswith("llvm") and not (llvm_ok and dr.has_backend(dr.JitBackend.LLVM)))
    ]


def _choose(requested: str | None) -> str:
    """Pick and set the variant (module docstring's order)."""
    available = usable_variants()
    import mitsuba as mi

    if requested is not None:
        _require_available(requested, available)
        mi.set_variant(requested)
        return requested
    for variant in AUTO_ORDER:
        if variant in available:
            mi.set_variant(variant)
            return variant
    warn("no CUDA or LLVM backend: using scalar_rgb, about 200x slower (install libllvm19)")
    mi.set_variant("scalar_rgb")
    return "scalar_rgb"
