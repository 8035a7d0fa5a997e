"""The kill test, done for real: SIGKILL a `holoflow run` at several points, rerun, compare.

A 64-tile source feeding a 64-tile stage is killed three times (early in the
source, late in the source, inside the downstream stage). After each kill the
set of marked tiles is recorded; the next run must compute only tiles that were
unmarked when it started (counted from its event log), the final run exactly
those, and the final arrays must be bit-identical to an uninterrupted run.
"""

import os
import signal
import subprocess
import time

import pipeline
from pipeline.events import read_events

from .conftest import env, holoflow_cmd, toy

STAGES = {
    "src": {"uses": toy("ramp"), "params": {"shape": [64, 64], "tile": [8, 8], "sleep": 0.03, "scale": "1 mm"}},
    "out": {"uses": toy("scale"), "inputs": {"src": "src"}, "params": {"factor": 0.5, "sleep": 0.02}},
}
N = 64
FLAGS = ("--no-progress", "--executor", "threads:2")  # the same pace on any number of cores


def markers(store):
    out = set()
    for d in store.glob("nodes/*/*/*.zarr/_tiles"):
        out |= {(d.parent.parent.parent.name, m.name) for m in d.iterdir() if ".partial" not in m.name}
    return out


def events_of_new_run(store, seen):
    new = [p for p in store.glob("runs/*.events.jsonl") if p not in seen]
    assert len(new) == 1
    seen.add(new[0])
    stage_of = {"src": "toy_ramp", "out": "toy_scale"}
    return [(stage_of[e["node"]], e["tile"]) for e in read_events(new[0]) if e["event"] == "tile_done"]


def test_sigkill_resume_is_bit_identical(workdir, write_workflow):
    wf = write_workflow(STAGES)
    store = workdir / "store"
    reference = pipeline.run(wf, store=workdir / "reference")
    seen, kills, stale_notices = set(), 0, 0
    for threshold in (6, 44, N + 24):
        before = markers(store)
        proc = subprocess.Popen(holoflow_cmd("run", wf, *FLAGS), cwd=workdir, env=env(),
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        while proc.poll() is None and len(markers(store)) < threshold and time.monotonic() < deadline:
            time.sleep(0.005)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            kills += 1
        proc.wait(timeout=30)
        stale_notices += "cleared a stale lock" in proc.stderr.read()
        computed = events_of_new_run(store, seen)
        print(f"kill at >= {threshold} markers: {len(before)} marked before, {len(computed)} computed")
        assert len(computed) == len(set(computed)), "a tile was computed twice in one run"
        assert not set(computed) & before, "a tile finished before this run was recomputed"
        # leftovers a kill can leave: the rerun must sweep them
        for node in store.glob("nodes/*/*/*.zarr"):
            if not (node / "_SEALED").exists():
                (node / "values" / "junk.deadbeef.partial").write_bytes(b"half a chunk")
    assert kills >= 2, "the run finished before it could be killed twice; make the tiles slower"
    assert stale_notices >= 1
    before = markers(store)
    final = subprocess.run(holoflow_cmd("run", wf, *FLAGS), cwd=workdir, env=env(),
                           capture_output=True, text=True, timeout=120)
    assert final.returncode == 0, final.stderr
    computed = events_of_new_run(store, seen)
    everything = {(s, f"{i}.{j}") for s in ("toy_ramp", "toy_scale") for i in range(8) for j in range(8)}
    assert set(computed) == everything - before
    assert not list(store.rglob("*.partial"))
    resumed = pipeline.run(wf)
    assert resumed.computed_tiles == {"src": 0, "out": 0}
    for sid in STAGES:
        assert resumed[sid].key == reference[sid].key
        a, b = resumed[sid]["values"], reference[sid]["values"]
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_ctrl_c_stops_cleanly_and_resumes(workdir, write_workflow):
    wf = write_workflow({"src": STAGES["src"]})
    store = workdir / "store"
    proc = subprocess.Popen(holoflow_cmd("run", wf, *FLAGS), cwd=workdir, env=env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while len(markers(store)) < 10 and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "holoflow: interrupted; run the same command again to resume"
    assert not list(store.glob("nodes/*/*/*.lock"))  # released on the way out
    done = markers(store)
    assert 10 <= len(done) < N
    rerun = pipeline.run(wf, progress=False)
    assert rerun.computed_tiles == {"src": N - len(done)}
