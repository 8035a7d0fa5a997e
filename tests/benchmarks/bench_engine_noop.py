"""Benchmark: a second run of an unchanged workflow computes nothing and returns in < 2 s.

Usage::

    python tests/benchmarks/bench_engine_noop.py                      # toy 2-stage, 128-tile workflow
    python tests/benchmarks/bench_engine_noop.py workflows/demo.yaml  # any workflow (own temporary store)

Prints the first (computing) run as the baseline, then the second run both
in-process (``pipeline.run``: engine work only) and as a ``holoflow run``
subprocess (what a user waits for, interpreter start and imports included).
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

TOY = {"schema_version": 1, "store": "./store", "stages": {
    "src": {"uses": "tests.engine.toystages.ramp", "params": {"shape": [64, 64], "tile": [8, 8]}},
    "out": {"uses": "tests.engine.toystages.scale", "inputs": {"src": "src"}}}}


def main():
    import pipeline

    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp) / "store"
        if len(sys.argv) > 1:
            workflow, cwd = Path(sys.argv[1]).resolve(), Path.cwd()
        else:
            cwd = Path(tmp)
            workflow = cwd / "wf.yaml"
            workflow.write_text(yaml.safe_dump(TOY))
        os.chdir(cwd)
        t = time.perf_counter()
        first = pipeline.run(workflow, store=store, progress=False)
        t_first = time.perf_counter() - t
        print(f"baseline: first run computes {sum(first.computed_tiles.values())} tiles in {t_first:.3f} s")
        t = time.perf_counter()
        second = pipeline.run(workflow, store=store, progress=False)
        t_api = time.perf_counter() - t
        computed = sum(second.computed_tiles.values())
        print(f"second run, in-process pipeline.run: {t_api:.3f} s, {computed} tiles computed")
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        t = time.perf_counter()
        result = subprocess.run([sys.executable, "-m", "pipeline.cli", "run", str(workflow), "--no-progress",
                                 "--store", str(store)], cwd=cwd, env=env, capture_output=True, text=True)
        t_cli = time.perf_counter() - t
        if result.returncode:
            sys.exit(result.stderr)
        cached = all("cached" in line for line in result.stdout.splitlines()[:len(second.nodes)])
        print(f"second run, `holoflow run` subprocess: {t_cli:.3f} s, all stages cached: {cached} (target < 2 s)")
        print("PASS" if t_cli < 2.0 and computed == 0 and cached else "FAIL")


if __name__ == "__main__":
    main()
