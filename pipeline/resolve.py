"""From a loaded workflow to node keys: capture ids, source hashes, keys, stale reasons.

Shared by ``holoflow run`` (which then plans and computes) and
``holoflow status`` (which only looks).
"""

from __future__ import annotations

import time
import uuid
from dataclasses import dataclass

from .errors import StageError, UserError
from .keys import KEY_FORMAT, node_key


@dataclass
class Resolved:
    """One workflow stage with its cache key."""

    spec: object        # workflow.StageSpec
    params: dict        # resolved params, capture id filled in
    params_obj: object
    sources: dict       # path -> sha256
    inputs: dict        # slot -> upstream key
    key: str

    @property
    def provenance(self) -> dict:
        """What the key was computed from, plus the key (node attrs ``holoflow``; schema in
        ``data_schema/node.schema.json``). Nothing workflow-specific: a node is shared by
        every workflow that computes the same key."""
        st = self.spec.stage
        return {"stage": st.name, "version": st.version, "params": self.params, "inputs": self.inputs,
                "sources": self.sources, "key": self.key, "key_format": KEY_FORMAT}


def previous_capture_ids(store, workflow_id: str) -> dict:
    """Capture ids of the latest unfinished run of this workflow (empty if its last run finished)."""
    for run in reversed(store.list_runs()):
        if run.get("workflow_id") == workflow_id:
            return dict(run.get("capture_ids", {})) if run.get("status") != "done" else {}
    return {}


def new_capture_id() -> str:
    return "cap-" + time.strftime("%Y%m%dT%H%M%S", time.gmtime()) + "-" + uuid.uuid4().hex[:6]


def resolve_keys(wf, store, *, capture_ids: dict | None = None, fresh_captures: bool = True) -> dict:
    """Key every stage of ``wf`` (in order); returns ``{stage id: Resolved}``.

    ``capture_ids`` maps hardware stage ids to ids to reuse; a hardware stage
    whose ``capture_id`` is ``"auto"`` and has none gets a fresh id (or, with
    ``fresh_captures=False``, the placeholder ``"auto"`` — for status).
    """
    capture_ids = capture_ids or {}
    out = {}
    for sid, spec in wf.stages.items():
        params, obj = spec.params, spec.params_obj
        if spec.stage.hardware:
            if "capture_id" not in params:
                raise UserError(f"stages.{sid}: hardware stage {spec.stage.name!r} has no capture_id "
                                f"parameter (a bug in the stage)")
            if params["capture_id"] == "auto":
                cid = spec.stage.capture_id(obj) if spec.stage.capture_id is not None else None
                cid = cid or capture_ids.get(sid) or (new_capture_id() if fresh_captures else "auto")
                params = dict(params, capture_id=cid)
                try:
                    obj = spec.stage.params(**params)
                except (ValueError, TypeError) as exc:
                    raise StageError(f"stages.{sid}.params.capture_id: {exc}") from None
        sources = {}
        if spec.stage.sources is not None:
            try:
                paths = list(spec.stage.sources(obj) or [])
            except (ValueError, OSError) as exc:
                raise StageError(f"stages.{sid}.params: {exc}") from None
            sources = store.source_hashes(paths, where=f"stages.{sid}.params")
        inputs = {slot: out[up].key for slot, up in spec.inputs.items()}
        key = node_key(stage=spec.stage.name, version=spec.stage.version, params=params,
                       inputs=inputs, sources=sources)
        out[sid] = Resolved(spec, params, obj, sources, inputs, key)
    return out


def stale_reason(current: Resolved, previous: dict, keys_before: dict) -> str:
    """Why the node recorded by an earlier run (``previous``) is not the current one."""
    st = current.spec.stage
    if previous.get("version") != st.version:
        return f"stage version {previous.get('version')} -> {st.version}"
    old = previous.get("params", {})
    changed = [k for k in sorted(set(old) | set(current.params)) if old.get(k) != current.params.get(k)]
    if changed:
        k = changed[0]
        more = f" (+{len(changed) - 1} more)" if len(changed) > 1 else ""
        return f"param {k}: {old.get(k)!r} -> {current.params.get(k)!r}{more}"
    for slot, key in current.inputs.items():
        if previous.get("inputs", {}).get(slot) != key:
            up = current.spec.inputs[slot]
            return f"input {slot} ({up}) changed"
    if previous.get("sources") != current.sources:
        return "input files changed"
    return "key format changed"
