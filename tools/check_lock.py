"""Check that the environment is exactly constraints.txt (the full lock), and rewrite it.

    python tools/check_lock.py          # exit 1, naming each difference, unless they match
    python tools/check_lock.py --write  # constraints.txt := what is installed now

Installed distributions are read with importlib.metadata (what ``pip freeze`` lists);
the project itself and pip are not pinned here.
"""

from __future__ import annotations

import argparse
import re
import sys
from importlib import metadata
from pathlib import Path

LOCK = Path(__file__).resolve().parents[1] / "constraints.txt"
SKIP = {"rssim", "pip", "setuptools", "wheel"}
HEADER = """# The full lock: every package `make` installs, at the exact version (pyproject.toml holds the
# ranges).  Regenerate after changing dependencies: make lock (tools/check_lock.py checks it).
# torch 2.14.1 + torchvision 0.29.1 (and torch's CUDA runtime packages) lie on this machine's disk.
"""


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def installed() -> dict[str, tuple[str, str]]:
    out = {}
    for d in metadata.distributions():
        name = d.metadata["Name"]
        if name and _norm(name) not in SKIP:
            out[_norm(name)] = (name, d.version)
    return out


def locked() -> dict[str, str]:
    pins = {}
    for line in LOCK.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            pins[_norm(name)] = version
    return pins


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true")
    args = p.parse_args()
    have = installed()
    if args.write:
        LOCK.write_text(
            HEADER
            + "".join(f"{n}=={v}\n" for n, v in sorted(have.values(), key=lambda x: x[0].lower()))
        )
        print(f"wrote {LOCK} ({len(have)} packages)")
        return 0
    pins = locked()
    problems = [
        f"{have[k][0]} {have[k][1]} is installed but not in constraints.txt"
        for k in sorted(set(have) - set(pins))
    ]
    problems += [
        f"{k}=={pins[k]} is in constraints.txt but not installed"
        for k in sorted(set(pins) - set(have))
    ]
    problems += [
        f"{have[k][0]} {have[k][1]} is installed, constraints.txt pins {pins[k]}"
        for k in sorted(set(have) & set(pins))
        if have[k][1] != pins[k]
    ]
    for line in problems:
        print(f"check_lock: {line}", file=sys.stderr)
    if not problems:
        print(f"check_lock: the environment is the lock ({len(pins)} packages)")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
