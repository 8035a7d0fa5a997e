"""Atomic file writes: temporary name in the same folder, flush, ``os.replace``."""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path

#: Every temporary file or folder the engine writes has this in its name; resume sweeps them.
PARTIAL = ".partial"


def atomic_write_bytes(path, data: bytes, *, fsync: bool = False) -> None:
    """Write ``data`` to ``path`` so readers see the old file or the whole new one.

    ``fsync=True`` also survives power loss; a killed process never leaves a
    half-written ``path`` either way, only a ``*.partial`` file to sweep.
    """
    path = Path(path)
    tmp = path.with_name(f"{path.name}.{uuid.uuid4().hex[:12]}{PARTIAL}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            if fsync:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_json(path, obj, *, fsync: bool = False) -> None:
    """:func:`atomic_write_bytes` of ``obj`` as indented JSON."""
    atomic_write_bytes(path, (json.dumps(obj, indent=1, sort_keys=True) + "\n").encode(), fsync=fsync)


def read_json(path):
    with open(path, "rb") as f:
        return json.loads(f.read())


def replace_dir(tmp, target) -> None:
    """Move folder ``tmp`` to ``target``, replacing an existing ``target`` (old one removed after)."""
    tmp, target = Path(tmp), Path(target)
    old = None
    if target.exists():
        old = target.with_name(f"{target.name}.{uuid.uuid4().hex[:12]}.old{PARTIAL}")
        os.replace(target, old)
    os.replace(tmp, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def sweep_partials(root) -> int:
    """Remove every ``*.partial`` file or folder under ``root``; returns how many."""
    count = 0
    for dirpath, dirnames, filenames in os.walk(root):
        for name in list(dirnames):
            if name.endswith(PARTIAL):
                shutil.rmtree(os.path.join(dirpath, name), ignore_errors=True)
                dirnames.remove(name)
                count += 1
        for name in filenames:
            if name.endswith(PARTIAL):
                try:
                    os.unlink(os.path.join(dirpath, name))
                    count += 1
                except FileNotFoundError:
                    pass
    return count
