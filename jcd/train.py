"""`jcd train`: the published optimisation, resumable and multi-process.

Determinism: the data order comes from a DistributedSampler seeded with train.seed (one
replica when not distributed) and crops depend only on (seed, epoch, item), the model
has no stochastic layers, and a checkpoint stores model, optimiser, scheduler and the
position inside the epoch, so a killed and resumed run reaches the same weights as an
uninterrupted one (bitwise on CPU).  Under torchrun (WORLD_SIZE > 1) it runs DDP, gloo on
CPU and nccl on CUDA; only rank 0 logs and writes checkpoints.

Run folder: config copy, ``checkpoint.pt`` (latest), ``scalars.csv``, ``curves.png``.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader, DistributedSampler

from folderlock import FolderLock

from . import checkpoint
from .config import Config, TrainConfig, load_config, resolve_device
from .correctors import build_model
from .data import Mixture, RSCDWindows, WeightedDistributedSampler, scan
from .losses import JCDLoss, WeightsUnavailable

SCALARS = ("step", "epoch", "lr", "loss", "psnr")


class TrainError(ValueError):
    pass


def _dist_setup(device: torch.device) -> tuple[int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world == 1:
        return 0, 1
    dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return dist.get_rank(), world


def batch_psnr(pred: torch.Tensor, target: torch.Tensor) -> float:
    mse = torch.mean((pred.detach().clamp(0, 1) - target) ** 2).item()
    return float("inf") if mse == 0 else 10 * math.log10(1 / mse)


@dataclass
class Position:
    """Where training stands: optimiser steps done, current epoch, batches of it done."""

    step: int = 0
    epoch: int = 0
    batch_in_epoch: int = 0


def build_loader(cfg: Config, rank: int, world: int):
    """(dataset, sampler, loader) of the configured source or weighted mixture."""
    window = 2 if cfg.model.single_warp else 3
    parts = [
        RSCDWindows(
            scan(src.root, cfg.data.split, src.layout),
            crop=cfg.data.crop,
            seed=cfg.train.seed,
            frames=window,
            mirror=cfg.data.mirror,
            cache=cfg.data.cache,
        )
        for src in cfg.data.source_list()
    ]
    dataset: RSCDWindows | Mixture
    sampler: DistributedSampler | WeightedDistributedSampler
    if len(parts) == 1:
        dataset = parts[0]
        sampler = DistributedSampler(
            dataset,
            num_replicas=world,
            rank=rank,
            shuffle=True,
            seed=cfg.train.seed,
            drop_last=True,
        )
    else:
        mixture = Mixture(parts, [src.weight for src in cfg.data.source_list()])
        dataset, sampler = (
            mixture,
            WeightedDistributedSampler(mixture.item_weights(), world, rank, cfg.train.seed),
        )
    loader = DataLoader(
        dataset,
        batch_size=cfg.data.batch_size,
        sampler=sampler,
        num_workers=cfg.data.workers,
        drop_last=True,
    )
    if len(loader) == 0:
        raise TrainError(
            f"{cfg.data.source_list()[0].root}: {len(dataset)} windows give no full batch of "
            f"{cfg.data.batch_size} per process"
        )
    return dataset, sampler, loader


RUN_FILES = (
    "checkpoint.pt",
    "scalars.csv",
    "curves.png",
    "config.toml",
    "config.yaml",
    "config.yml",
)


def _start_run_folder(out: Path, config_path: Path, overwrite: bool) -> None:
    """A fresh run folder; one holding a run is refused unless ``overwrite`` (then cleared)."""
    held = [out / f for f in RUN_FILES if (out / f).exists()]
    if held and not overwrite:
        raise TrainError(
            f"{out}: holds a training run ({held[0].name}); use --resume to continue it "
            f"or --overwrite to start over"
        )
    for f in held:
        f.unlink()
    out.mkdir(parents=True, exist_ok=True)
    shutil.copy(config_path, out / f"config{config_path.suffix}")
    with open(out / "scalars.csv", "w", newline="") as table:
        csv.writer(table).writerow(SCALARS)


def _drop_rows_after(table: Path, step: int) -> None:
    """Keep the rows of ``table`` up to ``step``: a killed run logged steps past its last
    checkpoint, which the resumed run logs again."""
    if not table.is_file():
        return
    with open(table, newline="") as f:
        rows = list(csv.reader(f))
    kept = rows[:1] + [r for r in rows[1:] if r and r[0].isdigit() and int(r[0]) <= step]
    if len(kept) != len(rows):
        with open(table, "w", newline="") as f:
            csv.writer(f).writerows(kept)


def schedule(opt: torch.optim.Optimizer, t: TrainConfig, total: int):
    """Cosine from lr to lr_min over ``total`` steps, after ``warmup_steps`` of linear rise
    (from lr / warmup_steps) when there are any."""
    w = min(t.warmup_steps, max(0, total - 1))
    lr = torch.optim.lr_scheduler
    cosine = lr.CosineAnnealingLR(opt, T_max=max(1, total - w), eta_min=t.lr_min)
    if w == 0:
        return cosine
    # steps 0 .. w-1 at lr (k + 1) / w
    rise = lr.LinearLR(opt, start_factor=1.0 / w, end_factor=1.0, total_iters=max(1, w - 1))
    return lr.SequentialLR(opt, [rise, cosine], milestones=[w])


def _restore(path: Path, model, opt, sched, config_path: Path) -> Position:
    state = checkpoint.load(path)
    if state.get("config") != config_path.read_text():
        raise TrainError(
            f"{path}: the run was started with another config than {config_path}; resume with "
            f"that config, or --overwrite to start over"
        )
    checkpoint.load_weights(
        model,
        state["model"],
        path,
        "the model of this config (--resume needs the config the run was started with)",
    )
    try:
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        return Position(state["step"], state["epoch"], state["batch_in_epoch"])
    except (KeyError, ValueError, TypeError) as e:
        raise TrainError(f"{path}: cannot resume from it ({type(e).__name__}: {e})")


def _save(path: Path, model, opt, sched, pos: Position, config_path: Path) -> None:
    checkpoint.save(
        path,
        {
            **checkpoint.architecture(model),
            "model": model.state_dict(),
            "optimizer": opt.state_dict(),
            "scheduler": sched.state_dict(),
            "step": pos.step,
            "epoch": pos.epoch,
            "batch_in_epoch": pos.batch_in_epoch,
            "config": config_path.read_text(),
        },
    )


def train(
    config_path: str | Path,
    out: str | Path,
    resume: bool = False,
    max_steps: int | None = None,
    progress: bool = True,
    on_step=None,
    overwrite: bool = False,
) -> Path:
    """Train; returns the checkpoint path (always written on return).

    ``max_steps`` stops early and saves; ``on_step(step)`` is called after every
    optimiser step (progress reporting; tests raise from it to simulate a kill);
    ``overwrite`` replaces a run already in ``out`` (else that is an error).
    """
    config_path, out = Path(config_path), Path(out)
    if max_steps is not None and max_steps < 1:
        raise TrainError(
            f"--max-steps {max_steps}: must be >= 1 (0 steps would save an untrained model)"
        )
    if resume and overwrite:
        raise TrainError(
            "--resume continues the run in --out and --overwrite replaces it: give one"
        )
    cfg: Config = load_config(config_path)
    device = resolve_device(cfg.train.device, "train.device")
    rank, world = _dist_setup(device)
    if device.type == "cuda":
        device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
    torch.manual_seed(cfg.train.seed)
    dataset, sampler, loader = build_loader(cfg, rank, world)
    steps_per_epoch = len(loader)

    model = build_model(cfg.model, cfg.corrector)
    if cfg.train.init and not resume:
        init = Path(cfg.train.init)
        checkpoint.load_weights(
            model,
            checkpoint.load(init)["model"],
            init,
            f"the model of {config_path} ([train] init must come from the same architecture)",
        )
    model = model.to(device)
    try:
        criterion = JCDLoss(cfg.loss, cfg.corrector.displacement_weight).to(device)
    except WeightsUnavailable as e:
        raise TrainError(str(e))
    opt = torch.optim.Adam(model.parameters(), lr=cfg.train.lr)
    sched = schedule(opt, cfg.train, cfg.train.epochs * steps_per_epoch)
    ckpt_path = out / "checkpoint.pt"
    lock = contextlib.ExitStack()
    if rank == 0:  # one writer per run folder; the other ranks write nothing
        lock.enter_context(FolderLock(out, error=TrainError))
    bar, log = None, None
    try:
        if resume:
            pos = _restore(ckpt_path, model, opt, sched, config_path)
            if rank == 0:
                _drop_rows_after(out / "scalars.csv", pos.step)
        else:
            pos = Position()
            if rank == 0:
                _start_run_folder(out, config_path, overwrite)
        net = DistributedDataParallel(model) if world > 1 else model

        def save() -> None:
            if rank == 0:
                _save(ckpt_path, model, opt, sched, pos, config_path)

        from tqdm import tqdm

        bar = tqdm(
            total=cfg.train.epochs * steps_per_epoch,
            initial=pos.step,
            desc="jcd train",
            disable=not progress or rank != 0,
            file=sys.stderr,
        )
        log = open(out / "scalars.csv", "a", newline="") if rank == 0 else None
        while pos.epoch < cfg.train.epochs:
            sampler.set_epoch(pos.epoch)
            dataset.set_epoch(pos.epoch)
            skip = pos.batch_in_epoch
            for b, batch in enumerate(loader):
                if b < skip:
                    continue
                loss, psnr = _step(
                    net, model, criterion, opt, sched, batch, device, cfg.train.grad_clip
                )
                pos.step, pos.batch_in_epoch = pos.step + 1, b + 1
                bar.update(1)
                if log is not None and (pos.step % cfg.train.log_every == 0 or pos.step == 1):
                    csv.writer(log).writerow(
                        [pos.step, pos.epoch, sched.get_last_lr()[0], loss, psnr]
                    )
                    log.flush()
                if pos.step % cfg.train.checkpoint_every == 0:
                    save()
                if on_step is not None:
                    on_step(pos.step)
                if max_steps is not None and pos.step >= max_steps:
                    save()
                    return ckpt_path
            pos.epoch, pos.batch_in_epoch = pos.epoch + 1, 0
        save()
        if rank == 0:
            plot_curves(out / "scalars.csv", out / "curves.png")
        return ckpt_path
    finally:
        if bar is not None:
            bar.close()
        if log is not None:
            log.close()
        if world > 1:
            dist.destroy_process_group()
        lock.close()  # a folder it created and nothing was written into goes again


def _step(
    net, model, criterion, opt, sched, batch: dict, device, grad_clip: float
) -> tuple[float, float]:
    """One optimiser step on ``batch``; returns (loss, PSNR of the finest output)."""
    frames, tm = batch["frames"].to(device), batch["time_map"].to(device)
    target = batch["target"].to(device)
    outputs = net(frames, tm, batch["readout_ratio"].to(device))
    loss, _ = criterion(outputs, target, batch["rs_to_gs"].to(device))
    if not torch.isfinite(loss):  # before the step: the weights stay as last saved
        raise TrainError(
            f"the loss is {float(loss.detach())} at step {sched.last_epoch + 1}; stopped, nothing saved "
            f"after the last checkpoint (lower train.lr?)"
        )
    opt.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), grad_clip)
    opt.step()
    sched.step()
    return float(loss.detach()), batch_psnr(outputs["images"][0], target)


def plot_curves(csv_path: Path, png_path: Path) -> None:
    """Loss and PSNR against step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader(open(csv_path)))
    if not rows:
        return
    steps = [int(r["step"]) for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.2), dpi=100)
    a.plot(steps, [float(r["loss"]) for r in rows])
    a.set_yscale("log")
    a.set_xlabel("step")
    a.set_title("training loss")
    b.plot(steps, [float(r["psnr"]) for r in rows])
    b.set_xlabel("step")
    b.set_title("batch PSNR (dB)")
    fig.tight_layout()
    fig.savefig(png_path)
    plt.close(fig)
