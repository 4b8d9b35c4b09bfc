"""Running many independent jobs: serially, on a local process pool, or on a Ray cluster.

A *job* is a picklable callable ``job(item, on_frame=None) -> result`` (for `rssim
generate`, `functools.partial(run_sequence, settings=...)` over sequence tasks); it calls
``on_frame(k)`` after each finished frame, for the progress bar.  `make_runner` picks the
runner from the flags and connects to Ray at once, so that a bad address fails before
anything is written.  Each worker limits drjit, BLAS/OpenMP and torch to its share of
the cores (`limit_threads`) and collects its warnings in its own `WarningLog`.

Ray (``--ray ADDRESS``): ``host:port`` of a running cluster's head (``ray start --head``
prints it), ``auto`` (the cluster this machine belongs to) or ``local`` (a private
instance with ``workers`` CPUs: for tests and single machines).  Each item is one Ray
task reserving ``threads`` CPUs; every task writes into the shared OUT (a network file
system on a multi-node cluster) and results do not depend on which node ran what.
"""

from __future__ import annotations

import logging
import os
import socket
import sys
from collections.abc import Callable

from folderlock import process_alive

from ..errors import RssimError, WarningLog

Job = Callable  # job(item, on_frame=None) -> result


def limit_threads(threads: int | None) -> None:
    """Each worker renders with its own share of the cores (drjit, BLAS, OpenMP, torch)."""
    if threads is None:
        return
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(threads)
    import drjit as dr

    dr.set_thread_count(threads)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)


def cores() -> int:
    """The machine's cores (what the worker and thread defaults share out)."""
    return max(1, os.cpu_count() or 1)


def default_threads(workers: int) -> int:
    """Render threads per local worker when --threads is not given: the cores shared out."""
    return max(1, cores() // workers)


def make_runner(workers: int, threads: int | None, ray: str | None):
    """``runner(job, items, frames_per_item, progress, desc)`` for these flags."""
    if ray:
        return _ray_runner(ray, workers, threads)
    if workers == 1:
        return lambda job, items, frames, progress, desc: _serial(
            job, items, frames, progress, desc, threads
        )
    return lambda job, items, frames, progress, desc: _pool(
        job, items, frames, progress, desc, workers, threads
    )


def _bar(total: int, progress: bool, desc: str, items: int):
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=desc,
        unit="frame",
        disable=not progress,
        file=sys.stderr,
        postfix={"sequences": f"0/{items}"},
    )


def _serial(job: Job, items, frames: int, progress: bool, desc: str, threads: int | None) -> None:
    bar = _bar(len(items) * frames, progress, desc, len(items))
    limit_threads(threads)
    for i, item in enumerate(items):
        job(item, on_frame=lambda k: bar.update(1))
        bar.set_postfix(sequences=f"{i + 1}/{len(items)}")
    bar.close()


# --------------------------------------------------------------------------- orphans
def exit_with_parent(host: str, pid: int, interval: float = 1.0) -> None:
    """A worker's watchdog: leave at once when the process that started the run (``pid``
    on ``host``) is gone -- a ``kill -9`` of ``rssim generate`` must not leave workers
    rendering on.  Only a process on the same host can be watched this way; on other
    hosts Ray itself stops the tasks of a driver that went away."""
    import threading
    import time

    if host != socket.gethostname() or pid == os.getpid():
        return

    def watch():
        while process_alive(pid):
            time.sleep(interval)
        os._exit(3)

    threading.Thread(target=watch, name="rssim-parent-watchdog", daemon=True).start()


# --------------------------------------------------------------------------- process pool
_QUEUE = None


def _pool_init(threads, queue, parent):
    global _QUEUE
    _QUEUE = queue
    exit_with_parent(*parent)
    limit_threads(threads)


def _pool_task(job: Job, item):
    with WarningLog():
        queue = _QUEUE
        assert queue is not None  # set by the pool's initializer
        return job(item, on_frame=lambda k: queue.put(1))


def _pool(
    job: Job, items, frames: int, progress: bool, desc: str, workers: int, threads: int | None
) -> None:
    import multiprocessing as mp
    import queue as queue_mod
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    threads = threads or default_threads(workers)
    ctx = mp.get_context("spawn")  # drjit's thread pool does not survive fork
    q = ctx.Queue()  # inherited by the workers at start (no manager process to orphan)
    bar = _bar(len(items) * frames, progress, desc, len(items))
    done = 0
    parent = (socket.gethostname(), os.getpid())
    with ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_pool_init, initargs=(threads, q, parent)
    ) as pool:
        pending = {pool.submit(_pool_task, job, item) for item in items}
        while pending:
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in finished:
                f.result()  # re-raises a worker's RssimError
                done += 1
                bar.set_postfix(sequences=f"{done}/{len(items)}")
            try:
                while True:
                    bar.update(q.get_nowait())
            except queue_mod.Empty:
                pass
    bar.close()
    q.close()


# --------------------------------------------------------------------------- Ray
def _reachable(address: str) -> None:
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise RssimError(f"--ray {address!r}: expected host:port, auto or local")
    try:
        socket.create_connection((host, int(port)), timeout=3).close()
    except OSError as e:
        raise RssimError(f"--ray {address}: cannot reach a Ray head there ({e.strerror or e})")


def _ray_runner(address: str, workers: int, threads: int | None):
    """Connect now; return the runner."""
    try:
        import ray
    except ImportError:
        raise RssimError("--ray needs Ray: pip install 'rssim[ray]'")
    if address not in ("auto", "local"):
        _reachable(address)
    try:
        if address == "local":
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                log_to_driver=False,
                ignore_reinit_error=True,
                logging_level=logging.ERROR,
            )
        else:  # Ray's own INFO lines came before a failure's one line (#37)
            ray.init(
                address=address,
                log_to_driver=False,
                ignore_reinit_error=True,
                logging_level=logging.ERROR,
            )
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise RssimError(f"--ray {address}: cannot connect: {str(e).splitlines()[0]}")

    def run(job: Job, items, frames: int, progress: bool, desc: str) -> None:
        from tqdm import tqdm

        per_task = threads or 1
        remote = ray.remote(num_cpus=per_task)(_ray_task)
        driver = (socket.gethostname(), os.getpid())
        pending = [remote.remote(job, item, per_task, driver) for item in items]
        bar = tqdm(
            total=len(items) * frames,
            desc=f"{desc} (ray)",
            unit="frame",
            disable=not progress,
            file=sys.stderr,
        )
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


def _ray_task(job: Job, item, threads: int, driver: tuple[str, int]):
    exit_with_parent(*driver)
    limit_threads(threads)
    with WarningLog():
        return job(item)
