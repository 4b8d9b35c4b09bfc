"""JCD speed: parameters, training steps/s, inference time, forward-warp throughput.

    python benchmarks/jcd_speed.py [--quick]

* parameter count of the published configuration ``JCD()``;
* training steps/s at batch 2 x 128^2 (published model; quick: width 0.5, 64^2), with
  jcd's deformable convolution and, in the same run, with torchvision's
  ``deform_conv2d`` in its place (the speed-up the rewrite bought);
* training steps/s of the study's CPU profile (configs/study/cpu.toml: its model,
  crop and batch; quick: 64^2);
* inference seconds per 640x480 frame (quick: 320x240), CPU, and CUDA when available;
* `forward_warp` throughput against a naive per-pixel Python loop (the same maths),
  measured on a map small enough for the loop, as pixels per second and their ratio.

The last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jcd.losses import charbonnier  # noqa: E402
from jcd.model import JCD, parameter_count  # noqa: E402
from jcd.ops import forward_warp  # noqa: E402


def naive_forward_warp(f: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
    """Per-source-pixel loop: the reference semantics, for timing only."""
    b, c, h, w = f.shape
    num = torch.zeros_like(f)
    den = torch.zeros(b, 1, h, w)
    for n in range(b):
        for y in range(h):
            for x in range(w):
                qx, qy = x + float(d[n, 0, y, x]), y + float(d[n, 1, y, x])
                rx, ry = round(qx), round(qy)
                for ty in range(ry - 2, ry + 3):
                    for tx in range(rx - 2, rx + 3):
                        if 0 <= tx < w and 0 <= ty < h:
                            wgt = math.exp(-((tx - qx) ** 2 + (ty - qy) ** 2))
                            num[n, :, ty, tx] += wgt * f[n, :, y, x]
                            den[n, 0, ty, tx] += wgt
    return num / (den + 1e-8)


def inputs(b, h, w, device="cpu"):
    frames = torch.rand(b, 3, 3, h, w, device=device)
    tm = (
        (torch.arange(h, device=device, dtype=torch.float32) / (h - 1) - 0.5)
        .view(1, 1, h, 1)
        .expand(b, 1, h, w)
    )
    return frames, tm.contiguous()


def train_steps_per_s(model, size, steps, batch=2):
    opt = torch.optim.Adam(model.parameters(), lr=3e-4)
    frames, tm = inputs(batch, size, size)
    frames = frames[:, : model.frames_needed]
    target = torch.rand(batch, 3, size, size)

    def step():
        opt.zero_grad()
        charbonnier(model(frames, tm)["images"][0], target).backward()
        opt.step()

    step()
    t = time.perf_counter()
    for _ in range(steps):
        step()
    return steps / (time.perf_counter() - t)


class TorchvisionDCN:
    """Swap jcd's deformable convolution for torchvision's while in the block."""

    def __enter__(self):
        from torchvision.ops import deform_conv2d

        import jcd.model as M

        self.module, self.saved = M, M.deform_conv3x3
        M.deform_conv3x3 = lambda x, off, mask, w, b, groups: deform_conv2d(
            x, off, w, b, padding=1, mask=mask
        )

    def __exit__(self, *exc):
        self.module.deform_conv3x3 = self.saved


def infer_seconds(model, h, w, device, repeats):
    model = model.to(device).eval()
    frames, tm = inputs(1, h, w, device)
    with torch.no_grad():
        model(frames, tm)
        if device == "cuda":
            torch.cuda.synchronize()
        t = time.perf_counter()
        for _ in range(repeats):
            model(frames, tm)
        if device == "cuda":
            torch.cuda.synchronize()
    return (time.perf_counter() - t) / repeats


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    q = args.quick
    torch.manual_seed(0)
    published = JCD()
    result = {
        "benchmark": "jcd_speed",
        "quick": q,
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "torch": torch.__version__,
            "threads": torch.get_num_threads(),
        },
        "parameters": parameter_count(published),
    }
    train_model = JCD(width=0.5) if q else published
    size = 64 if q else 128
    steps = 2 if q else 5
    ours = train_steps_per_s(train_model, size, steps)
    with TorchvisionDCN():
        theirs = train_steps_per_s(train_model, size, steps)
    result["train"] = {
        "batch": 2,
        "crop": size,
        "width": train_model.config.width,
        "steps_per_s": ours,
        "steps_per_s_torchvision_dcn": theirs,
        "dcn_speedup": ours / theirs,
    }
    import tomllib

    from jcd.model import JCDConfig

    study = tomllib.loads(
        (Path(__file__).resolve().parents[1] / "configs" / "study" / "cpu.toml").read_text()
    )
    crop = 64 if q else study["data"]["crop"][0]
    study_model = JCD(JCDConfig(**study["model"]))
    result["train_study_cpu"] = {
        "batch": study["data"]["batch_size"],
        "crop": crop,
        **study["model"],
        "steps_per_s": train_steps_per_s(
            study_model, crop, 3 if q else 10, study["data"]["batch_size"]
        ),
    }
    h, w = (240, 320) if q else (480, 640)
    result["infer"] = {
        "size": f"{w}x{h}",
        "cpu_seconds_per_frame": infer_seconds(published, h, w, "cpu", 1 if q else 3),
    }
    if torch.cuda.is_available():
        result["infer"]["cuda_seconds_per_frame"] = infer_seconds(published, h, w, "cuda", 10)
    f = torch.rand(1, 8, 24, 24)
    d = torch.randn(1, 2, 24, 24) * 2
    t = time.perf_counter()
    naive = naive_forward_warp(f, d)
    t_naive = time.perf_counter() - t
    big_f, big_d = torch.rand(1, 8, 240, 320), torch.randn(1, 2, 240, 320) * 2
    forward_warp(big_f, big_d)
    t = time.perf_counter()
    forward_warp(big_f, big_d)
    t_vec = time.perf_counter() - t
    assert torch.allclose(naive, forward_warp(f, d), atol=1e-5)
    result["forward_warp"] = {
        "naive_pixels_per_s": 24 * 24 / t_naive,
        "torch_pixels_per_s": 240 * 320 / t_vec,
        "speedup": (240 * 320 / t_vec) / (24 * 24 / t_naive),
        "channels": 8,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
