"""A tqdm bar per stage (tiles done / total), shown when stderr is a terminal."""

from __future__ import annotations

import shutil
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
        size = shutil.get_terminal_size((100, 24))
        # a fresh pty may report 0 x 0, and tqdm hides bars below the last row
        ncols, nrows = (size.columns if size.columns >= 40 else 100), max(size.lines, len(stages) + 2, 24)
        for pos, (sid, (total, missing)) in enumerate(stages.items()):
            self._bars[sid] = tqdm(total=total, initial=total - missing, desc=sid.ljust(width),
                                   unit="tile", position=pos, leave=True, file=sys.stderr, ncols=ncols,
                                   nrows=nrows)

    def update(self, stage_id: str) -> None:
        bar = self._bars.get(stage_id)
        if bar is not None:
            with self._lock:
                bar.update(1)

    def close(self) -> None:
        for bar in self._bars.values():
            bar.close()
