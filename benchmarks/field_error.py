"""Field error: how far a warped-base corrector's RS->GS field is from rssim's exact ``rs_to_gs``.

    python benchmarks/field_error.py --data ROOT [--split test] [--quick] [WEIGHTS ...]

On every two-frame window of the split of an rssim dataset (its ``rs_to_gs`` ground truth),
the mean end-point error in pixels of three or more full-scale fields against the truth:

- ``zero``: no correction (the input);
- ``classical``: the classical unroll's field (`jcd.unroll`'s DIS flow from the current
  frame to the previous one x the time map in frame periods x the readout ratio), which is
  where an ``unroll_velocity`` corrector starts;
- each WEIGHTS file (a jcd checkpoint or weights file of a corrector with a geometric
  field: ``own_warp``, ``unroll_velocity``, ``line_profile``): its field.

Pixels whose truth is unknown (NaN) are left out; with a three-frame model every field is
scored on three-frame windows (the current frames that have both neighbours).  The study reports it beside PSNR because
the image score mixes geometry with colour: a field closer to the truth is the part of a
gain that transfers to another camera.  ``--quick``: the first 4 windows.  The last line is
one JSON object: {"windows": n, "epe_px": {name: mean}}.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jcd import checkpoint  # noqa: E402
from jcd.correctors import CorrectorConfig, build_model  # noqa: E402
from jcd.data import RSCDWindows, scan  # noqa: E402
from jcd.evaluate import forward_padded  # noqa: E402
from jcd.model import JCDConfig  # noqa: E402


def end_point_error(field: torch.Tensor, truth: torch.Tensor) -> tuple[float, int]:
    """(2, H, W) field and truth -> (sum of |field - truth| over known pixels, their count)."""
    known = torch.isfinite(truth).all(0)
    err = (field - torch.nan_to_num(truth)).norm(dim=0)
    return float(err[known].sum()), int(known.sum())


def full_scale_field(model: torch.nn.Module, item: dict) -> torch.Tensor:
    """The (2, H, W) displacement the model applies to the current frame at full scale."""
    out, size = forward_padded(
        model, item["frames"], item["time_map"], float(item["readout_ratio"])
    )
    return out["displacements"][0][0, :, : size[0], : size[1]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("weights", nargs="*", type=Path)
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--split", default="test")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    models: dict[str, torch.nn.Module] = {
        # a fresh unroll_velocity corrector's field is the classical unroll's (tested)
        "classical": build_model(
            JCDConfig(width=0.25, single_warp=True), CorrectorConfig(base="unroll_velocity")
        )
    }
    for w in a.weights:
        m = checkpoint.model_from(checkpoint.load(w), w)
        if not getattr(m, "geometric_field", False):
            sys.exit(f"{w}: not a warped-base corrector (it has no field to score)")
        models[w.stem] = m.eval()
    frames = max([2, *(m.frames_needed for m in models.values())])
    windows = RSCDWindows(scan(a.data, a.split, "bsrscd"), frames=frames)
    n = min(len(windows), 4) if a.quick else len(windows)
    if n == 0:
        sys.exit(f"{a.data}: no windows in split {a.split!r}")
    sums = {name: [0.0, 0] for name in ["zero", *models]}
    for i in range(n):
        item = windows[i]
        truth = item["rs_to_gs"]
        fields = {"zero": torch.zeros_like(truth)}
        fields.update({name: full_scale_field(m, item) for name, m in models.items()})
        for name, f in fields.items():
            s, k = end_point_error(f, truth)
            sums[name][0] += s
            sums[name][1] += k
    epe = {name: round(s / max(k, 1), 3) for name, (s, k) in sums.items()}
    for name, v in epe.items():
        print(f"{name:>24s}  {v:7.3f} px")
    print(json.dumps({"windows": n, "data": a.data.name, "split": a.split, "epe_px": epe}))


if __name__ == "__main__":
    main()
