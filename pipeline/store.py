"""The zarr v3 store: node folders, templates, tile markers, seals, runs.

Layout (ARCHITECTURE.md)::

    <store>/nodes/<stage>/<key[:2]>/<key>.zarr     one zarr group per node; attrs hold provenance
    <store>/nodes/.../<key>.zarr/_tiles/<i>.<j>    tile markers, written after the tile's chunks
    <store>/nodes/.../<key>.zarr/_SEALED           written last, after verification
    <store>/nodes/.../<key>.zarr.lock              held while a run writes the node
    <store>/runs/<run-id>.json                     the run: workflow, resolved params, node keys, status
    <store>/runs/<run-id>.events.jsonl             events, one JSON object a line
    <store>/sources.json                           raw-file hashes by (path, size, mtime_ns)

Codecs are chosen by :attr:`ArraySpec.kind`: wavefields are stored without
compression (they compress ~1.1x at a third of the write speed), images,
depth maps and data with zstd; every array ends with a crc32c checksum so a
corrupt or truncated chunk fails loudly on read. The codecs are recorded in
the node attrs under ``holoflow.arrays.<name>.codecs``.
"""

from __future__ import annotations

import os
import shutil
import time
import uuid
from pathlib import Path

import zarr
import zarr.codecs as zc

from .errors import StoreError
from .fsutil import PARTIAL, atomic_write_bytes, atomic_write_json, read_json
from .keys import file_sha256

SEALED = "_SEALED"
TILES = "_tiles"


def compressors_for(kind: str) -> list:
    """The bytes-to-bytes codecs of an array kind (always ending in crc32c)."""
    if kind == "wavefield":
        return [zc.Crc32cCodec()]
    return [zc.ZstdCodec(level=3), zc.Crc32cCodec()]


def tile_name(index) -> str:
    """Marker name of a tile: ``"2.3"`` for index (2, 3); ``"0"`` for the single tile of ``()``."""
    return ".".join(str(int(i)) for i in index) if len(index) else "0"


class Store:
    """A store folder (local path). Workers of a cluster must see the same path."""

    def __init__(self, root):
        self.root = Path(root).expanduser().absolute()

    @property
    def nodes(self) -> Path:
        return self.root / "nodes"

    @property
    def runs(self) -> Path:
        return self.root / "runs"

    def ensure_writable(self) -> None:
        """Create the store folders and prove a file can be written, else :class:`StoreError`."""
        try:
            self.nodes.mkdir(parents=True, exist_ok=True)
            self.runs.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(self.root / ".write-test", b"ok")
            os.unlink(self.root / ".write-test")
        except OSError as exc:
            raise StoreError(f"store {str(self.root)!r} is not writable ({exc.strerror or exc}); "
                             f"pass --store PATH (or set store: in the workflow) to a writable folder") from None

    def node_path(self, stage_name: str, key: str) -> Path:
        return self.nodes / stage_name / key[:2] / f"{key}.zarr"

    def all_nodes(self) -> list[Path]:
        return sorted(self.nodes.glob("*/*/*.zarr")) if self.nodes.is_dir() else []

    # -- runs ---------------------------------------------------------------
    def new_run_id(self) -> str:
        return time.strftime("%Y%m%dT%H%M%S", time.gmtime()) + "-" + uuid.uuid4().hex[:6]

    def run_path(self, run_id: str) -> Path:
        return self.runs / f"{run_id}.json"

    def events_path(self, run_id: str) -> Path:
        return self.runs / f"{run_id}.events.jsonl"

    def write_run(self, record: dict) -> None:
        atomic_write_json(self.run_path(record["run_id"]), record)

    def list_runs(self) -> list[dict]:
        """Every run record, oldest first (by start time)."""
        runs = []
        for p in sorted(self.runs.glob("*.json")) if self.runs.is_dir() else []:
            try:
                runs.append(read_json(p))
            except (OSError, ValueError):
                continue
        return sorted(runs, key=lambda r: (r.get("started", 0.0), r.get("run_id", "")))

    # -- lookup -------------------------------------------------------------
    def find_node(self, ref: str) -> Path:
        """A node from a path, a key (or unique prefix of >= 6 hex digits) or a stage id of the latest run."""
        path = Path(ref)
        if path.suffix == ".zarr" and (path / "zarr.json").is_file():
            return path.absolute()
        for run in reversed(self.list_runs()):
            node = run.get("stages", {}).get(ref)
            if node and Path(node["path"]).exists():
                return Path(node["path"])
        prefix = ref.split("/")[-1]
        if len(prefix) >= 6 and all(c in "0123456789abcdef" for c in prefix):
            hits = [p for p in self.nodes.glob(f"*/{prefix[:2]}/{prefix}*.zarr")
                    if "/" not in ref or p.parent.parent.name == ref.split("/")[0]]
            if len(hits) == 1:
                return hits[0]
            if len(hits) > 1:
                raise StoreError(f"node {ref!r} is ambiguous ({len(hits)} nodes match); give more of the key")
        raise StoreError(f"no node {ref!r} in store {str(self.root)!r}; give a stage id of a run, a key "
                         f"(see `holoflow status WORKFLOW`) or a node path")

    # -- raw sources ----------------------------------------------------------
    def source_hashes(self, paths, *, where: str) -> dict:
        """sha256 of each raw input file, remembered by (path, size, mtime_ns) in ``sources.json``."""
        cache_path = self.root / "sources.json"
        try:
            cache = read_json(cache_path)
        except (OSError, ValueError):
            cache = {}
        out, changed = {}, False
        for p in paths:
            p = str(p)
            try:
                st = os.stat(p)
            except FileNotFoundError:
                raise StoreError(f"{where}: input file {p!r} does not exist; fix the path "
                                 f"(relative paths are taken from {os.getcwd()})") from None
            ident = f"{os.path.abspath(p)}|{st.st_size}|{st.st_mtime_ns}"
            if ident not in cache:
                cache[ident] = file_sha256(p)
                changed = True
            out[p] = cache[ident]
        if changed:
            try:
                atomic_write_json(cache_path, cache)
            except OSError:
                pass  # the cache only saves re-hashing; a read-only or absent store still works
        return out


class Node:
    """One node folder: a zarr group plus markers, seal and lock beside it."""

    def __init__(self, path):
        self.path = Path(path)

    @property
    def exists(self) -> bool:
        return (self.path / "zarr.json").is_file()

    @property
    def sealed(self) -> bool:
        return (self.path / SEALED).is_file()

    @property
    def attrs(self) -> dict:
        return dict(zarr.open_group(str(self.path), mode="r").attrs)

    def markers(self) -> set[str]:
        d = self.path / TILES
        return {n for n in os.listdir(d) if PARTIAL not in n} if d.is_dir() else set()

    def create_template(self, plan, attrs: dict) -> dict:
        """Create the group and every (empty) array in a temporary folder, then move it in place.

        Returns the per-array storage description recorded in the attrs.
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(f"{self.path.name}.{uuid.uuid4().hex[:12]}{PARTIAL}")
        group = zarr.open_group(str(tmp), mode="w")
        arrays = {}
        for name, spec in plan.arrays.items():
            arr = group.create_array(
                name, shape=spec.shape, chunks=spec.chunks, dtype=spec.dtype,
                compressors=compressors_for(spec.kind), fill_value=spec.fill_value,
                attributes=dict(spec.attrs))
            arrays[name] = {"kind": spec.kind, "tile_axes": list(spec.tile_axes),
                            "codecs": [c for c in arr.metadata.to_dict()["codecs"]]}
        attrs = dict(attrs)
        attrs["holoflow"] = dict(attrs["holoflow"], arrays=arrays)
        group.attrs.update(attrs)
        (tmp / TILES).mkdir()
        os.replace(tmp, self.path)
        return arrays

    def matches(self, plan) -> bool:
        """Whether the stored arrays have the plan's names, shapes, dtypes and chunks."""
        group = zarr.open_group(str(self.path), mode="r")
        stored = group.attrs.get("holoflow", {}).get("arrays", {})
        if set(stored) != set(plan.arrays):
            return False
        for name, spec in plan.arrays.items():
            arr = group[name]
            if (tuple(arr.shape), tuple(arr.chunks), str(arr.dtype)) != (spec.shape, spec.chunks, spec.dtype):
                return False
        return True

    def discard(self) -> None:
        """Remove an unsealed node (moved aside first, so no reader sees half a folder)."""
        if self.sealed:
            raise RuntimeError(f"refusing to discard sealed node {self.path}")
        aside = self.path.with_name(f"{self.path.name}.{uuid.uuid4().hex[:12]}.discarded{PARTIAL}")
        os.replace(self.path, aside)
        shutil.rmtree(aside, ignore_errors=True)

    def mark(self, index, seconds: float) -> None:
        atomic_write_bytes(self.path / TILES / tile_name(index), f'{{"s": {seconds:.6f}}}'.encode())

    def seal(self, n_tiles: int, key: str) -> None:
        """Verify every tile marker and chunk file exists, then write ``_SEALED``."""
        missing = n_tiles - len(self.markers())
        if missing:
            raise RuntimeError(f"node {self.path}: cannot seal, {missing} of {n_tiles} tiles unmarked")
        group = zarr.open_group(str(self.path), mode="r")
        for name in group.attrs["holoflow"]["arrays"]:
            arr = group[name]
            expected = arr.nchunks
            chunk_dir = self.path / name / "c"
            found = 1 if chunk_dir.is_file() else sum(
                len([f for f in files if PARTIAL not in f]) for _, _, files in os.walk(chunk_dir))
            if found != expected:
                raise RuntimeError(f"node {self.path}: array {name} has {found} of {expected} chunks")
        atomic_write_json(self.path / SEALED, {"key": key, "sealed_at": time.time(), "tiles": n_tiles})

    def unseal(self) -> None:
        (self.path / SEALED).unlink(missing_ok=True)
