"""Make drjit's LLVM backend usable: find LLVM >= 16, else apt-get install libllvm19.

Run by `make install` with the venv's python.  Debian 12's LLVM 14/15 make drjit abort
("Cannot select ... fminimum"), so the probe runs a real kernel in a subprocess.
RSSIM_FORCE_LLVM_INSTALL=1 takes the install branch even when a usable LLVM exists.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from rssim.variant import find_libllvm  # noqa: E402

PROBE = (
    "import drjit as dr; from drjit.llvm import Float; "
    "x = dr.minimum(Float([1, 2, 3]), 2.0) + 1; assert list(x) == [2, 3, 3]"
)


def probe() -> bool:
    path, _ = find_libllvm()
    if not path:
        return False
    env = dict(os.environ, DRJIT_LIBLLVM_PATH=path)
    r = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, timeout=300)
    return r.returncode == 0


def install() -> None:
    apt = shutil.which("apt-get")
    if not apt:
        print(
            "ensure_llvm: no apt-get; install LLVM >= 16 (e.g. libllvm19) yourself", file=sys.stderr
        )
        return
    sudo = [] if os.geteuid() == 0 else ["sudo", "-n"]
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    print("ensure_llvm: installing libllvm19 with apt-get", file=sys.stderr)
    if subprocess.run(sudo + [apt, "install", "-y", "-q", "libllvm19"], env=env).returncode != 0:
        subprocess.run(sudo + [apt, "update", "-q"], env=env)
        subprocess.run(sudo + [apt, "install", "-y", "-q", "libllvm19"], env=env)


def main() -> int:
    forced = os.environ.get("RSSIM_FORCE_LLVM_INSTALL") == "1"
    if not forced and probe():
        print(f"ensure_llvm: drjit LLVM backend OK ({find_libllvm()[0]})")
        return 0
    install()
    if probe():
        print(f"ensure_llvm: drjit LLVM backend OK ({find_libllvm()[0]})")
        return 0
    print(
        "ensure_llvm: WARNING: no usable LLVM; rssim falls back to scalar_rgb "
        "(rendering needs llvm_ad_rgb or cuda_ad_rgb)",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
