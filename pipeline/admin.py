"""Looking at and tidying the store: ``status``, ``show``, ``gc``, ``unlock``."""

from __future__ import annotations

import shutil
from pathlib import Path

from . import workflow as wfmod
from .errors import StoreError
from .fsutil import PARTIAL, read_json
from .locks import lock_path
from .resolve import previous_capture_ids, resolve_keys, stale_reason
from .store import SEALED, Node, Store


def status(workflow, *, store=None, overrides=None) -> list[dict]:
    """Per stage: ``{"stage", "key", "state", "detail"}`` with state fresh / partial / missing / stale."""
    wf = wfmod.load(workflow, overrides=overrides)
    st = Store(store or wf.store)
    reused = previous_capture_ids(st, wf.workflow_id)
    resolved = resolve_keys(wf, st, capture_ids=reused, fresh_captures=False)
    earlier = {}
    for run in st.list_runs():
        if run.get("workflow_id") == wf.workflow_id:
            earlier.update(run.get("stages", {}))
    rows = []
    for sid, r in resolved.items():
        node = Node(st.node_path(r.spec.stage.name, r.key))
        if r.params.get("capture_id") == "auto" and r.spec.stage.hardware:
            state, detail = "missing", "a new capture (capture_id: auto)"
        elif node.sealed:
            state, detail = "fresh", ""
        elif node.exists:
            info = node.attrs.get("holoflow", {})
            n = 1
            for t in info.get("tiles", []):
                n *= t
            state, detail = "partial", f"{len(node.markers())}/{n} tiles"
        elif sid in earlier and earlier[sid].get("key") != r.key:
            state, detail = "stale", stale_reason(r, earlier[sid], {})
        else:
            state, detail = "missing", ""
        rows.append({"stage": sid, "key": r.key, "state": state, "detail": detail})
    return rows


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def show(ref: str, *, store=None) -> dict:
    """What the store knows about a node (path, key, stage id) or a run (run id)."""
    st = Store(store or wfmod.DEFAULT_STORE)
    run_file = st.run_path(ref)
    if run_file.is_file():
        run = read_json(run_file)
        return {"run": run["run_id"], "status": run.get("status"), "workflow": run.get("workflow"),
                "executor": run.get("executor"), "error": run.get("error"), "exports": run.get("exports", []),
                "stages": {sid: {"key": n["key"], "state": n.get("state"), "computed": n.get("computed", 0),
                                 "tiles": n.get("tiles")} for sid, n in run.get("stages", {}).items()}}
    node = Node(st.find_node(ref))
    attrs = node.attrs
    info = attrs.get("holoflow", {})
    n = 1
    for t in info.get("tiles", []):
        n *= t
    return {"node": str(node.path), "stage": info.get("stage"), "version": info.get("version"),
            "key": info.get("key"), "sealed": node.sealed, "tiles": f"{len(node.markers())}/{n}",
            "params": info.get("params"), "inputs": info.get("inputs"), "sources": info.get("sources"),
            "arrays": {name: {"kind": a.get("kind"), "codecs": [c["name"] for c in a.get("codecs", [])],
                              **_array_meta(node.path / name)} for name, a in info.get("arrays", {}).items()},
            "attrs": {k: v for k, v in attrs.items() if k != "holoflow"},
            "bytes": _size(node.path)}


def _array_meta(path: Path) -> dict:
    meta = read_json(path / "zarr.json")
    return {"shape": meta["shape"], "dtype": meta["data_type"],
            "chunks": meta["chunk_grid"]["configuration"]["chunk_shape"]}


def gc(*, store=None, dry_run=False) -> list[dict]:
    """Remove nodes no current run refers to; returns what was (or would be) removed.

    The current runs are the latest run of each workflow and any run still
    marked running; older run records (and their events) are removed too, so
    nodes only they referred to (stale params, old versions) go.
    Leftover temporary folders are swept. Locked nodes are never touched.
    """
    st = Store(store or wfmod.DEFAULT_STORE)
    runs = st.list_runs()
    latest = {}
    for run in runs:
        latest[run.get("workflow_id")] = run["run_id"]
    current = [r for r in runs if r["run_id"] in latest.values() or r.get("status") == "running"]
    keep = set()
    for run in current:
        keep.update(n["key"] for n in run.get("stages", {}).values())
    if not dry_run:
        for run in runs:
            if run not in current:
                st.run_path(run["run_id"]).unlink(missing_ok=True)
                st.events_path(run["run_id"]).unlink(missing_ok=True)
    removed = []
    for path in st.all_nodes():
        if path.stem in keep or lock_path(path).exists():
            continue
        removed.append({"node": str(path), "bytes": _size(path), "sealed": (path / SEALED).exists()})
        if not dry_run:
            shutil.rmtree(path)
    if st.nodes.is_dir():
        for path in st.nodes.glob(f"*/*/*{PARTIAL}"):
            removed.append({"node": str(path), "bytes": _size(path) if path.is_dir() else path.stat().st_size,
                            "sealed": False})
            if not dry_run:
                shutil.rmtree(path, ignore_errors=True) if path.is_dir() else path.unlink(missing_ok=True)
    return removed


def unlock(ref: str, *, store=None) -> Path:
    """Remove the lock of a node (for a run known to be gone); returns the lock file removed."""
    st = Store(store or wfmod.DEFAULT_STORE)
    lock = lock_path(_node_path(st, ref))
    if not lock.exists():
        raise StoreError(f"node {ref!r} is not locked")
    lock.unlink()
    return lock


def _node_path(st: Store, ref: str) -> Path:
    try:
        return st.find_node(ref)
    except StoreError:
        # a locked node's template may not exist yet: match the lock file itself
        prefix = ref.split("/")[-1]
        hits = list(st.nodes.glob(f"*/{prefix[:2]}/{prefix}*.zarr.lock")) if len(prefix) >= 6 else []
        if len(hits) == 1:
            return hits[0].with_suffix("")
        raise
