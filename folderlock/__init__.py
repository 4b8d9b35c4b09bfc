"""One writer per output folder: a lock file with a heartbeat, safe across hosts.

Shared by rssim and jcd (which imports nothing of rssim), as strictconf is; each lock
raises its user's one-line error class (``FolderLock(folder, error=RssimError)``).

``FOLDER/.rssim-lock`` holds JSON {host, pid, token, started, heartbeat, command}.  It is
created atomically (written to a temp name, then ``os.link``-ed into place: the link fails
when a lock exists, also on NFS) and its ``heartbeat`` is refreshed every `HEARTBEAT_S`
seconds by a daemon thread while the job runs.  A second writer gets a one-line error
naming the holder.  A lock is *stale* -- and is then taken over -- when

* its host is this host and its process is gone, or
* its heartbeat is older than `STALE_AFTER_S` (any host: a crashed node, a lost mount).

Take-over renames the stale file away first (only one contender can), so two processes
never both believe they hold a folder.  Locks are re-entrant within a process (a dataset
sequence holds its folder, and the render inside it takes the same lock again).  A job
whose lock was taken over (it stalled past the timeout, or was stopped) writes nothing
more: every rename onto an output file (rssim's `rssim.io.atomic_path`) first checks that the
lock file still holds this job's token (`check_writes`), and the error names the new
holder.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import threading
import time
import uuid
from pathlib import Path

LOCK_NAME = ".rssim-lock"
#: seconds between heartbeats, and the age after which any host's lock counts as stale
HEARTBEAT_S = 10.0
STALE_AFTER_S = float(os.environ.get("RSSIM_LOCK_STALE_S", "120"))


class LockError(ValueError):
    """A folder another writer holds, or one this process lost (the default error)."""


_held: dict[Path, FolderLock] = {}
_held_guard = threading.Lock()


def process_alive(pid: int) -> bool:
    """True while process ``pid`` of this host runs (a zombie -- killed, not yet reaped --
    does not count)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except (OSError, IndexError):
        return True  # no procfs: trust kill(0)
    return state not in ("Z", "X")


def read_lock(folder: Path) -> dict | None:
    """The lock record of ``folder`` (None when unlocked or unreadable)."""
    try:
        return json.loads((Path(folder) / LOCK_NAME).read_text())
    except (OSError, ValueError):
        return None


def is_stale(record: dict, now: float | None = None) -> bool:
    now = time.time() if now is None else now
    if now - float(record.get("heartbeat", 0)) > STALE_AFTER_S:
        return True
    return record.get("host") == socket.gethostname() and not process_alive(
        int(record.get("pid", -1))
    )


def holder(record: dict) -> str:
    if "pid" not in record:
        return "another writer (the folder's lock file is gone: it finished or was removed)"
    age = time.time() - float(record.get("heartbeat", 0))
    return f"pid {record.get('pid')} on {record.get('host')} (heartbeat {age:.0f} s ago)"


def check_writes(path: Path) -> None:
    """Raise if ``path`` lies in a folder this process held and has lost (called before
    every rename onto an output file)."""
    with _held_guard:
        locks = list(_held.items())
    if not locks:  # most writes: no folder held, nothing to resolve
        return
    parent = Path(path).resolve().parent
    for folder, lk in locks:
        if parent == folder or folder in parent.parents:
            lk.check()


def live_lock_below(root: Path, pattern: str) -> tuple[Path, dict] | None:
    """The first folder matching ``root.glob(pattern)`` held by a live lock, if any."""
    for lock in sorted(Path(root).glob(f"{pattern}/{LOCK_NAME}")):
        record = read_lock(lock.parent)
        if record is not None and not is_stale(record) and record.get("token") not in _own_tokens():
            return lock.parent, record
    return None


def _own_tokens() -> set[str]:
    with _held_guard:
        return {lk.token for lk in _held.values()}


class FolderLock:
    """``with FolderLock(folder):`` -- hold ``folder`` for this process (creates it);
    ``error``: the exception class its one-line errors are raised as."""

    def __init__(self, folder: Path, error: type[Exception] = LockError):
        self.folder = Path(folder)
        self.error = error
        self.path = self.folder / LOCK_NAME
        self.token = uuid.uuid4().hex
        self.lost: dict | None = None  # set by the heartbeat when another writer took over
        self._outer: FolderLock | None = None  # the lock this process already holds here
        self._made = False  # whether acquiring created the folder
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ---- acquisition -------------------------------------------------------------------
    def __enter__(self) -> FolderLock:
        key = self.folder.resolve()
        with _held_guard:
            mine = _held.get(key)
        if mine is not None:  # re-entrant: the outer holder keeps the lock
            self._outer = mine
            return mine
        made = not self.folder.exists()
        try:
            self._acquire()
        except BaseException:
            self._remove_if_empty(made)
            raise
        self._made = made
        with _held_guard:
            _held[key] = self
        self._thread = threading.Thread(
            target=self._beat, name="folder-lock-heartbeat", daemon=True
        )
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        if self._outer is not None:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        with _held_guard:
            _held.pop(self.folder.resolve(), None)
        record = read_lock(self.folder)
        if record is not None and record.get("token") == self.token:
            try:
                self.path.unlink()
            except OSError:
                pass
        self._remove_if_empty(self._made)

    def _remove_if_empty(self, made: bool) -> None:
        """A folder this lock created and nothing was written into goes again: a job
        refused after taking its lock leaves no folder behind."""
        try:
            if made and self.folder.is_dir() and not any(self.folder.iterdir()):
                self.folder.rmdir()
        except OSError:
            pass

    def _record(self) -> dict:
        now = time.time()
        return {
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "token": self.token,
            "heartbeat": now,
            "stale_after_s": STALE_AFTER_S,  # the threshold this writer takes locks over at
            "command": sys.argv,
        }

    def _write_temp(self) -> Path:
        tmp = self.folder / f".{LOCK_NAME}.{self.token}.tmp"
        tmp.write_text(json.dumps(self._record()))
        return tmp

    def _acquire(self) -> None:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            for _ in range(5):
                tmp = self._write_temp()
                try:
                    os.link(tmp, self.path)
                    return
                except FileExistsError:
                    pass
                finally:
                    tmp.unlink(missing_ok=True)
                record = read_lock(self.folder)
                if record is None:  # vanished meanwhile, or a torn write: try again
                    if (
                        self.path.exists()
                        and time.time() - self.path.stat().st_mtime > STALE_AFTER_S
                    ):
                        self.path.unlink(missing_ok=True)
                    time.sleep(0.05)
                    continue
                if not is_stale(record):
                    raise self.error(
                        f"{self.folder}: in use by another process, {holder(record)}; "
                        f"wait for it, or use another output folder"
                    )
                self._take_over(record)
        except OSError as e:
            raise self.error(f"{self.folder}: cannot write: {e.strerror or e}")
        raise self.error(
            f"{self.folder}: could not take its lock ({self.path}); another process keeps taking it"
        )

    def _take_over(self, stale: dict) -> None:
        """Move the stale lock aside; if what moved was a fresh lock, put it back."""
        aside = self.folder / f".{LOCK_NAME}.stale-{self.token}"
        try:
            os.rename(self.path, aside)
        except FileNotFoundError:
            return  # another contender moved it first
        try:
            moved = json.loads(aside.read_text())
        except (OSError, ValueError):
            moved = None
        if moved is not None and moved.get("token") != stale.get("token"):
            try:  # we took someone's fresh lock: restore it (fails only if a third one exists)
                os.link(aside, self.path)
            except FileExistsError:
                pass
        aside.unlink(missing_ok=True)

    # ---- heartbeat --------------------------------------------------------------------
    def _beat(self) -> None:
        while not self._stop.wait(min(HEARTBEAT_S, STALE_AFTER_S / 4)):
            record = read_lock(self.folder)
            if record is None or record.get("token") != self.token:
                self.lost = record or {}
                return
            try:
                tmp = self._write_temp()
                os.replace(tmp, self.path)
            except OSError:
                pass  # a transient failure; the next beat retries

    def check(self) -> None:
        """Raise when another writer has taken this folder over: the heartbeat saw it, or
        the lock file holds another token now (read here: a job that was stopped and
        continued would otherwise write until its next beat)."""
        if self.lost is None:
            record = read_lock(self.folder)
            if record is None or record.get("token") != self.token:
                self.lost = record or {}
        if self.lost is not None:
            how = (
                f"to {holder(self.lost)}, which judged it stale (its heartbeat older than "
                f"{self.lost.get('stale_after_s', STALE_AFTER_S):.0f} s, or its process gone)"
                if "pid" in self.lost
                else "(its lock file was removed)"
            )
            raise self.error(f"{self.folder}: lost its lock {how}; nothing more is written")
