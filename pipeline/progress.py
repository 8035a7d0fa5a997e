"""A tqdm bar per stage (tiles done / total), shown when stderr is a terminal."""

from __future__ import annotations

import sys
import threading


class Progress:
    """Bars for ``{stage id: (total tiles, missing tiles)}``; :meth:`update` is thread-safe."""

    def __init__(self, stages: dict, *, enabled=None):
        self.enabled = sys.stderr.isatty() if enabled is None else bool(enabled)
        self._lock = threading.Lock()
        self._bars = {}
        if not self.enabled:
            return
        from tqdm import tqdm

        width = max((len(s) for s in stages), default=0)
        for pos, (sid, (total, missing)) in enumerate(stages.items()):
            self._bars[sid] = tqdm(total=total, initial=total - missing, desc=sid.ljust(width),
                                   unit="tile", position=pos, leave=True, file=sys.stderr,
                                   dynamic_ncols=True)

    def update(self, stage_id: str) -> None:
        bar = self._bars.get(stage_id)
        if bar is not None:
            with self._lock:
                bar.update(1)

    def close(self) -> None:
        for bar in self._bars.values():
            bar.close()
