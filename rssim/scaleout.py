"""Spreading `rssim generate` over a Ray cluster (``--ray ADDRESS``).

``ADDRESS`` is ``host:port`` of a running cluster's head (``ray start --head`` prints
it), ``auto`` (the cluster this machine belongs to) or ``local`` (start a private
instance with ``--workers`` CPUs: for tests and single machines).  Each sequence is one
Ray task reserving ``threads`` CPUs, and limits drjit's own thread pool to the same
number so tasks on one node do not oversubscribe its cores.  Every task writes into the
shared OUT (a network file system on a multi-node cluster); results do not depend on
which node ran what.
"""
from __future__ import annotations

import os
import socket

from .errors import RssimError


def _reachable(address: str) -> None:
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise RssimError(f"--ray {address!r}: expected host:port, auto or local")
    try:
        socket.create_connection((host, int(port)), timeout=3).close()
    except OSError as e:
        raise RssimError(f"--ray {address}: cannot reach a Ray head there ({e.strerror or e})")


def ray_runner(address: str, workers: int):
    """Connect now (so a bad address fails before anything is written); return the runner."""
    try:
        import ray
    except ImportError:
        raise RssimError("--ray needs Ray: pip install 'rssim[ray]'")
    if address not in ("auto", "local"):
        _reachable(address)
    try:
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                     ignore_reinit_error=True)
        else:
            ray.init(address=address, log_to_driver=False, ignore_reinit_error=True)
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise RssimError(f"--ray {address}: cannot connect: {str(e).splitlines()[0]}")

    def run(tasks, settings, progress):
        from tqdm import tqdm
        import sys

        threads = settings.threads or 1
        remote = ray.remote(num_cpus=threads)(_ray_task)
        refs = [remote.remote(t, settings, threads) for t in tasks]
        frames = settings.config.render.frames
        bar = tqdm(total=len(tasks) * frames, desc="rssim generate (ray)", unit="frame",
                   disable=not progress, file=sys.stderr)
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                ray.get(done)  # re-raises a task's error
                bar.update(frames)
        except ray.exceptions.RayTaskError as e:
            cause = e.cause if isinstance(getattr(e, "cause", None), RssimError) else None
            raise cause or RssimError(f"a Ray task failed: {str(e).splitlines()[0]}")
        finally:
            bar.close()
            if address == "local":
                ray.shutdown()

    return run


def _ray_task(task, settings, threads):
    from .errors import WarningLog
    from .generate import _limit_threads, run_sequence

    _limit_threads(threads)
    with WarningLog():
        return run_sequence(task, settings)
