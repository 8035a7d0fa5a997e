"""Content-addressed cache keys of nodes (ARCHITECTURE.md, "Content addressing").

``key = sha256(canonical_json({key_format, stage, version, params, inputs, sources}))``
with params resolved (defaults filled, lengths in metres), ``inputs`` mapping
each input slot to the upstream node's key and ``sources`` mapping each raw
input file to the sha256 of its bytes. Downstream keys hang on upstream keys,
never on upstream bytes; dask tokens, pickle and ``id()`` never enter a key.
The golden test in ``tests/engine/test_keys.py`` pins the format: changing
anything here changes every key, so bump :data:`KEY_FORMAT` when you must.
"""

from __future__ import annotations

import hashlib
import json
import math

#: Version of the key recipe; part of every key.
KEY_FORMAT = 1


def canonical_json(obj) -> bytes:
    """The canonical JSON bytes of ``obj``: sorted keys, no whitespace, UTF-8.

    Tuples are written as lists, floats by Python's shortest round-trip
    ``repr`` (``0.1`` → ``0.1``, ``1e-9`` → ``1e-09``), integers as integers.
    NaN and infinity are refused (they have no JSON spelling).
    """
    return json.dumps(_plain(obj), sort_keys=True, separators=(",", ":"),
                      ensure_ascii=False, allow_nan=False).encode("utf-8")


def _plain(obj):
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ValueError(f"cache key: non-finite number {obj!r} cannot be hashed")
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalar
        return _plain(obj.item())
    return obj


def node_key(*, stage: str, version: str, params: dict, inputs: dict, sources: dict) -> str:
    """The sha256 hex key of a node.

    Parameters
    ----------
    stage, version : str
        ``STAGE.name`` and ``STAGE.version``.
    params : dict
        Resolved parameters (defaults filled, SI units, capture id resolved).
    inputs : dict
        Input slot → upstream node key.
    sources : dict
        Raw input file path (as the stage names it) → sha256 of its contents.
    """
    record = {"key_format": KEY_FORMAT, "stage": stage, "version": version,
              "params": params, "inputs": inputs, "sources": sources}
    return hashlib.sha256(canonical_json(record)).hexdigest()


def file_sha256(path, *, block=1 << 20) -> str:
    """sha256 hex digest of a file's bytes, read in blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(block), b""):
            h.update(chunk)
    return h.hexdigest()
