"""Per-node locks: a live holder stops a second run; a dead one is cleared; unlock clears by hand."""

import json
import os
import socket
import subprocess
import sys
import time

import pipeline
from pipeline.locks import NodeLock, lock_path
from pipeline.resolve import resolve_keys
from pipeline.store import Store
from pipeline.workflow import load

from .conftest import snapshot, two_stage


def node_of(wf, store, sid):
    r = resolve_keys(load(wf), Store(store))[sid]
    return Store(store).node_path(r.spec.stage.name, r.key), f"{r.spec.stage.name}/{r.key[:12]}"


def write_lock(node_path, **holder):
    path = lock_path(node_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(holder))
    return path


def test_live_lock_stops_a_second_run(workdir, write_workflow, cli):
    wf = write_workflow(two_stage())
    node, label = node_of(wf, workdir / "store", "twice")
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        write_lock(node, host=socket.gethostname(), pid=holder.pid, start=time.time())
        code, out, err = cli("run", wf, "--no-progress")
        assert code == 2 and len(err.strip().splitlines()) == 1
        assert f"node {label} is being written by pid {holder.pid}" in err
    finally:
        holder.kill()
        holder.wait()


def test_dead_pid_lock_is_stale_and_cleared_with_a_notice(workdir, write_workflow):
    wf = write_workflow(two_stage())
    node, label = node_of(wf, workdir / "store", "ramp")
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    write_lock(node, host=socket.gethostname(), pid=dead.pid, start=time.time() - 5)
    notices = []
    run = pipeline.run(wf, log=notices.append)
    assert run.computed_tiles["ramp"] == 4
    assert len(notices) == 1 and f"node {label}: cleared a stale lock of pid {dead.pid}" in notices[0]
    assert f"holoflow unlock {label}" in notices[0]
    assert not lock_path(node).exists()


def test_lock_from_another_host_names_the_unlock_command(workdir, write_workflow, cli):
    wf = write_workflow(two_stage())
    assert cli("run", wf, "--no-progress")[0] == 0
    node, label = node_of(write_workflow(two_stage(offset=2.0), name="b.yaml"), workdir / "store", "ramp")
    write_lock(node, host="elsewhere.example", pid=4242, start=time.time())
    before = snapshot(workdir / "store")
    code, out, err = cli("run", workdir / "b.yaml", "--no-progress")
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "locked by pid 4242 on host elsewhere.example" in err and f"`holoflow unlock {label}" in err
    assert snapshot(workdir / "store") == before
    code, out, err = cli("unlock", label, "--store", "store")
    assert code == 0 and not lock_path(node).exists()
    assert cli("run", workdir / "b.yaml", "--no-progress")[0] == 0


def test_lock_is_exclusive_in_one_process(tmp_path):
    a = NodeLock(tmp_path / "n.zarr", "n")
    a.acquire()
    b = NodeLock(tmp_path / "n.zarr", "n")
    try:
        b.acquire()
        raise AssertionError("second lock taken")
    except pipeline.UserError as exc:
        assert f"pid {os.getpid()}" in str(exc)
    a.release()
    b.acquire()
    b.release()
