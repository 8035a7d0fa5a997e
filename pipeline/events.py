"""The run's event log: one JSON object a line in ``<store>/runs/<run-id>.events.jsonl``.

Every record has ``t`` (Unix time, s), ``event`` and event-specific fields.
Tile tasks append their own ``tile_done`` line wherever they run (a thread,
a local process or a dask worker seeing the same store), with a single
``write`` on a file opened ``O_APPEND`` so concurrent lines never interleave.

Events: ``run_start``, ``node`` (plan of one stage: status, tiles total and
missing), ``lock_cleared``, ``tile_done``, ``node_sealed``, ``export``,
``corrupt_chunk``, ``error``, ``run_end``.
"""

from __future__ import annotations

import json
import os
import time


class EventLog:
    """Appends events to a JSON-lines file (picklable: it holds only the path)."""

    def __init__(self, path):
        self.path = str(path)

    def emit(self, event: str, **fields) -> None:
        record = {"t": round(time.time(), 6), "event": event, **fields}
        line = (json.dumps(record, sort_keys=True, default=str) + "\n").encode()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line)
        finally:
            os.close(fd)


def read_events(path) -> list[dict]:
    """All complete event records of a log (a torn last line after a kill is skipped)."""
    records = []
    with open(path, "rb") as f:
        for line in f:
            try:
                records.append(json.loads(line))
            except ValueError:
                continue
    return records
