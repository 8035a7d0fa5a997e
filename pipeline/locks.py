"""Per-node write locks: ``<key>.zarr.lock`` holding host, pid and start time.

A lock is written aside and hard-linked into place (so it appears whole, and
only if absent) before a run writes a node, and removed when the run ends. A lock left by a killed run on this host (its pid
no longer running, or running but started after the lock was taken, i.e. a
reused pid) is stale: it is cleared with a warning naming the command that
does the same by hand, so re-running after a crash just works. A lock held by
a live process, or taken on another host (whose processes cannot be checked
from here), stops the run with exit code 2 and the ``holoflow unlock``
command to use once that run is known to be gone.
"""

from __future__ import annotations

import json
import os
import socket
import time
import uuid
from pathlib import Path

from .errors import LockError
from .fsutil import PARTIAL


def lock_path(node_path) -> Path:
    node_path = Path(node_path)
    return node_path.with_name(node_path.name + ".lock")


def _process_start(pid: int) -> float | None:
    """Start time of a local process (Unix time, s), or None if it is not running."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass
    try:
        with open(f"/proc/{pid}/stat") as f:
            ticks = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/stat") as f:
            boot = next(float(line.split()[1]) for line in f if line.startswith("btime"))
        return boot + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, StopIteration, IndexError):
        return 0.0  # running, start unknown


class NodeLock:
    """The lock of one node. ``label`` is how the user names the node (for messages)."""

    def __init__(self, node_path, label: str, *, unlock: str | None = None, on_stale=None):
        self.path = lock_path(node_path)
        self.label = label
        self.unlock = unlock or f"holoflow unlock {label}"
        self.on_stale = on_stale
        self.held = False

    def acquire(self) -> None:
        """Take the lock (the file appears whole: written aside, then hard-linked into place)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        record = {"host": socket.gethostname(), "pid": os.getpid(), "start": time.time()}
        tmp = self.path.with_name(f"{self.path.name}.{uuid.uuid4().hex[:12]}{PARTIAL}")
        tmp.write_text(json.dumps(record))
        try:
            for _ in range(3):
                try:
                    os.link(tmp, self.path)
                except FileExistsError:
                    self._handle_existing()
                    continue
                self.held = True
                return
        finally:
            tmp.unlink(missing_ok=True)
        raise LockError(f"node {self.label}: could not take its lock {self.path}")

    def _handle_existing(self) -> None:
        try:
            holder = json.loads(self.path.read_text() or "{}")
        except FileNotFoundError:
            return
        except (OSError, ValueError):
            holder = {}
        host, pid, start = holder.get("host"), holder.get("pid"), holder.get("start", 0.0)
        since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(start)) if start else "?"
        unlock = self.unlock
        if host == socket.gethostname() and isinstance(pid, int):
            began = _process_start(pid)
            alive = began is not None and (began == 0.0 or began <= start + 1.0)
            if not alive:
                self.path.unlink(missing_ok=True)
                if self.on_stale:
                    self.on_stale(f"node {self.label}: cleared a stale lock of pid {pid} (no longer running, "
                                  f"locked since {since}); `{unlock}` does this by hand", holder)
                return
            raise LockError(f"node {self.label} is being written by pid {pid} on {host} since {since}; "
                            f"wait for that run to finish (if it is not a holoflow run, clear the lock with `{unlock}`)")
        raise LockError(f"node {self.label} is locked by pid {pid} on host {host} since {since}; if that run "
                        f"is no longer running, clear the stale lock with `{unlock}`")

    def release(self) -> None:
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False
