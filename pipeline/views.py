"""Read-only views of stored nodes, as kernels and the API see them.

:class:`StoredNode` has the :class:`stages.contract.NodeView` interface:
``attrs`` and ``arrays`` of :class:`StoredArray` (``shape``, ``dtype``,
``chunks``, ``attrs``, ``__getitem__`` returning numpy). A chunk that fails
its crc32c checksum (corrupt or truncated) raises
:class:`~pipeline.errors.CorruptChunkError` after the bad chunk has been
removed together with its tile marker and the node's seal, so the next run
recomputes exactly that tile.
"""

from __future__ import annotations

import itertools
import os
import math
import warnings
from pathlib import Path

import numpy as np
import zarr

from .errors import CorruptChunkError
from .store import TILES, Node, tile_name

_OPEN = {}


def identity(path: str) -> tuple:
    """Which template instance is at ``path`` (inode and mtime of its zarr.json).

    A node folder rebuilt at the same path (discarded template) gets a new
    identity, so per-process caches never write through stale metadata.
    """
    st = os.stat(os.path.join(path, "zarr.json"))
    return (path, st.st_ino, st.st_mtime_ns)


def open_group(path: str):
    """The zarr group at ``path``, cached per process and template instance (workers reuse it)."""
    ident = identity(path)
    group = _OPEN.get(ident)
    if group is None:
        group = _OPEN[ident] = zarr.open_group(path, mode="r+")
    return group


def forget(path: str) -> None:
    for ident in [i for i in _OPEN if i[0] == str(path)]:
        del _OPEN[ident]


class StoredArray:
    """One array of a stored node, read lazily; indexing returns a numpy array."""

    def __init__(self, node_path: str, name: str, array):
        self._node_path = node_path
        self._name = name
        self._array = array
        self.shape = tuple(array.shape)
        self.dtype = np.dtype(array.dtype)
        self.chunks = tuple(array.chunks)
        self.attrs = dict(array.attrs)
        self.ndim = len(self.shape)

    def __len__(self):
        return self.shape[0]

    def __getitem__(self, key):
        try:
            return np.asarray(self._array[key])
        except (ValueError, RuntimeError) as exc:
            text = str(exc).lower()
            if "checksum" not in text and "decompress" not in text and "zstd" not in text:
                raise
            bad = corrupt_chunks(self._array, key)
            if not bad:
                raise
            raise drop_chunks(self._node_path, self._name, bad) from exc

    def __array__(self, dtype=None, copy=None):
        out = self[...]
        return out if dtype is None else out.astype(dtype)


class StoredNode:
    """A node of the store as a NodeView: ``attrs`` plus lazily read ``arrays``."""

    def __init__(self, path):
        self.path = Path(path)
        group = open_group(str(self.path))
        self.attrs = dict(group.attrs)
        names = self.attrs.get("holoflow", {}).get("arrays") or array_names(group)
        self.arrays = {name: StoredArray(str(self.path), name, group[name]) for name in names}

    @property
    def key(self) -> str:
        return self.attrs.get("holoflow", {}).get("key", self.path.stem)


def array_names(group) -> list[str]:
    """Array names of a group, without zarr's warning about the engine's ``_tiles``/``_SEALED``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [name for name, _ in group.arrays()]


def _chunk_ranges(shape, chunks, key):
    """Per axis, the chunk indices a basic index ``key`` touches (all of them if it is not basic)."""
    full = [range(math.ceil(s / c)) for s, c in zip(shape, chunks)]
    key = key if isinstance(key, tuple) else (key,)
    if any(k is Ellipsis for k in key):
        i = key.index(Ellipsis)
        key = key[:i] + (slice(None),) * (len(shape) - len(key) + 1) + key[i + 1:]
    if len(key) > len(shape) or not all(isinstance(k, (slice, int, np.integer)) for k in key):
        return full
    out = []
    for axis, (n, c) in enumerate(zip(shape, chunks)):
        k = key[axis] if axis < len(key) else slice(None)
        if isinstance(k, slice):
            start, stop, _ = k.indices(n)
            out.append(range(start // c, (max(stop, start + 1) - 1) // c + 1) if stop > start else range(0))
        else:
            i = int(k) % n
            out.append(range(i // c, i // c + 1))
    return out


def corrupt_chunks(array, key=Ellipsis) -> list[tuple[int, ...]]:
    """Chunk coordinates of ``array`` touched by ``key`` whose stored bytes fail to decode."""
    bad = []
    for coords in itertools.product(*_chunk_ranges(array.shape, array.chunks, key)):
        region = tuple(slice(i * c, min((i + 1) * c, s)) for i, c, s in zip(coords, array.chunks, array.shape))
        try:
            array[region]
        except (ValueError, RuntimeError):
            bad.append(coords)
    return bad


def drop_chunks(node_path: str, name: str, bad) -> CorruptChunkError:
    """Remove corrupt chunks, their tile markers and the seal; return the error to raise."""
    node = Node(node_path)
    info = node.attrs.get("holoflow", {})
    tile_axes = info.get("arrays", {}).get(name, {}).get("tile_axes", [])
    for coords in bad:
        (node.path / name / "c" / Path(*map(str, coords))).unlink(missing_ok=True)
        (node.path / TILES / tile_name([coords[a] for a in tile_axes])).unlink(missing_ok=True)
    node.unseal()
    forget(node_path)
    label = f"{info.get('stage', node.path.parent.parent.name)}/{node.path.stem[:12]}"
    chunks = ", ".join(f"{name}/c/{'/'.join(map(str, c))}" for c in bad[:3]) + (" ..." if len(bad) > 3 else "")
    return CorruptChunkError(
        f"node {label}: chunk {chunks} failed its crc32c checksum (corrupt or truncated); "
        f"dropped it and its tile, run the same command again to recompute {len(bad)} tile(s)",
        node_path=node_path, array=name)
