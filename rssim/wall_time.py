"""Where a run's wall time goes: named stages, summed per process.

``with stage("denoise"): ...`` adds the block's wall time to that stage.  When the
environment names a file in ``RSSIM_STAGES``, `flush` appends the totals so far as one
JSON line ({"pid", "label", "seconds": {stage: s}}) and starts again from zero; `rssim
generate` flushes after every sequence, so pool and Ray workers report too
(benchmarks/generate_throughput.py reads the file).  Stages do not nest: each is a leaf,
and what no stage covers is the rest (imports, set-up, Python glue).

Stages: ``street`` (build and write the procedural street), ``scene_load`` (the Mitsuba
scene and the renderer), ``trace`` (Python tracing of the render kernels), ``kernel``
(running them, LLVM compilation included, and reading the sums back), ``denoise``,
``ground_truth`` (its ray pass and the motion statistics), ``camera`` (the camera
pipeline), ``write`` (EXR and PNG files).
"""

from __future__ import annotations

import json
import os
import time
from collections import defaultdict
from contextlib import contextmanager

ENV = "RSSIM_STAGES"
_totals: dict[str, float] = defaultdict(float)


@contextmanager
def stage(name: str):
    t = time.perf_counter()
    try:
        yield
    finally:
        _totals[name] += time.perf_counter() - t


def flush(label: str) -> None:
    """Append this process's totals since the last flush to $RSSIM_STAGES (if set)."""
    path = os.environ.get(ENV)
    if path:
        line = {"pid": os.getpid(), "label": label, "seconds": dict(_totals)}
        with open(path, "a") as f:
            f.write(json.dumps(line) + "\n")
    _totals.clear()
