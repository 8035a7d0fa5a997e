"""Benchmark: engine overhead per tile on a workflow of 1,000 tiny tiles (target < 5 ms).

Usage::

    python tests/benchmarks/bench_engine_overhead.py

A toy source of 1,000 tiles of 8x8 float32 runs through the engine with the
sync executor (one tile at a time, so times add up) and the default threaded
executor. Baseline, same run: the same kernel called for every tile into a
plain numpy array (no store, no scheduler). Figures:

* per-tile compute = the kernel alone (mean of the baseline loop);
* engine overhead per tile = (run wall time - baseline loop time) / 1,000:
  planning, template, dask task, chunk write (zstd + crc32c), marker, event.
"""

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

SHAPE, TILE = (320, 200), (8, 8)  # 40 x 25 = 1,000 tiles


def main():
    import pipeline
    from tests.engine.toystages import ramp

    params = ramp.Params(shape=SHAPE, tile=TILE)
    plan = ramp.plan({}, params)
    n = len(plan.tile_indices())
    out = np.zeros(SHAPE, np.float32)
    t = time.perf_counter()
    for index in plan.tile_indices():
        tile = plan.tile(index)
        out[tile.regions["values"]] = ramp.kernel(tile, {}, params)["values"]
    t_base = time.perf_counter() - t
    print(f"tiles: {n}; baseline (kernel into numpy, no engine): {t_base:.3f} s = "
          f"{t_base / n * 1e3:.3f} ms per tile of compute")
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        Path("wf.yaml").write_text(yaml.safe_dump({"schema_version": 1, "stages": {
            "src": {"uses": "tests.engine.toystages.ramp", "params": {"shape": list(SHAPE), "tile": list(TILE)}}}}))
        for executor in ("sync", "threads"):
            t = time.perf_counter()
            run = pipeline.run("wf.yaml", store=f"store-{executor}", executor=executor, progress=False)
            wall = time.perf_counter() - t
            assert run.computed_tiles["src"] == n
            np.testing.assert_array_equal(run["src"]["values"], out)
            overhead = (wall - t_base) / n * 1e3
            print(f"engine, {executor:<7}: {wall:.3f} s wall = {wall / n * 1e3:.3f} ms per tile; "
                  f"overhead {overhead:.3f} ms per tile (target < 5 ms) {'PASS' if overhead < 5 else 'FAIL'}")


if __name__ == "__main__":
    main()
