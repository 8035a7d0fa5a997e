"""The CLI commands other than run's errors: help, status, show, export, gc, unlock, device."""

import json
import sys
import types

import numpy as np

import pipeline

from .conftest import run_subprocess, two_stage


def test_help_has_examples(cli, workdir):
    result = run_subprocess("--help", cwd=workdir)
    assert result.returncode == 0
    assert "examples:" in result.stdout and "holoflow run workflows/demo.yaml" in result.stdout
    code, out, err = cli()
    assert code == 2 and "usage: holoflow" in out


def test_status_states(workdir, write_workflow, cli):
    wf = write_workflow(two_stage())
    code, out, _ = cli("status", wf)
    assert code == 0 and [line.split()[1] for line in out.splitlines()] == ["missing", "missing"]
    run = pipeline.run(wf)
    assert [line.split()[1] for line in cli("status", wf)[1].splitlines()] == ["fresh", "fresh"]
    out = cli("status", wf, "--set", "twice.factor=4")[1].splitlines()
    assert out[0].split()[1] == "fresh" and out[1].split()[1] == "stale"
    assert "(param factor: 3.0 -> 4.0)" in out[1]
    node = run["twice"].path
    (node / "_SEALED").unlink()
    (node / "_tiles" / "1.1").unlink()
    out = cli("status", wf)[1].splitlines()
    assert out[1].split()[1] == "partial" and "(3/4 tiles)" in out[1]


def test_show_node_and_run(workdir, write_workflow, cli):
    run = pipeline.run(write_workflow(two_stage()))
    code, out, _ = cli("show", "twice", "--store", "store")
    info = json.loads(out)
    assert code == 0 and info["key"] == run["twice"].key and info["sealed"] and info["tiles"] == "4/4"
    assert info["arrays"]["values"]["codecs"] == ["bytes", "zstd", "crc32c"]
    assert json.loads(cli("show", run["ramp"].key[:10], "--store", "store")[1])["stage"] == "toy_ramp"
    summary = json.loads(cli("show", run.run_id, "--store", "store")[1])
    assert summary["status"] == "done" and summary["stages"]["twice"]["computed"] == 4
    code, _, err = cli("show", "nonexistent", "--store", "store")
    assert code == 2 and "no node 'nonexistent'" in err


def test_export_command(workdir, write_workflow, cli):
    run = pipeline.run(write_workflow(two_stage()))
    code, out, _ = cli("export", "twice", "values", "v.npy", "--store", "store")
    assert code == 0 and out.strip() == "wrote v.npy"
    np.testing.assert_array_equal(np.load("v.npy"), run["twice"]["values"])
    code, out, _ = cli("export", "twice", "values", "r{0}.npy", "--select", "3", "--store", "store")
    assert code == 0 and len(out.splitlines()) == 16
    np.testing.assert_array_equal(np.load("r5.npy"), run["twice"]["values"][3, 5])
    code, _, err = cli("export", "twice", "nope", "x.png", "--store", "store")
    assert code == 2 and "no array 'nope'" in err
    code, _, err = cli("export", "twice", "values", "x.png", "--select", "a,b", "--store", "store")
    assert code == 2 and "--select" in err


def test_gc_removes_only_nodes_no_current_run_refers_to(workdir, write_workflow, cli):
    wf = write_workflow(two_stage())
    first = pipeline.run(wf)
    second = pipeline.run(wf, overrides=["twice.factor=7"])
    code, out, _ = cli("gc", "--dry-run", "--store", "store")
    assert code == 0 and str(first["twice"].path) in out and "would remove 1 node(s)" in out
    assert first["twice"].path.exists()
    code, out, _ = cli("gc", "--store", "store")
    assert "removed 1 node(s)" in out and not first["twice"].path.exists()
    assert second["twice"].path.exists() and second["ramp"].path.exists()
    assert pipeline.run(wf, overrides=["twice.factor=7"]).computed_tiles == {"ramp": 0, "twice": 0}


def test_unlock_without_lock(workdir, write_workflow, cli):
    pipeline.run(write_workflow(two_stage()))
    code, _, err = cli("unlock", "ramp", "--store", "store")
    assert code == 2 and "is not locked" in err


def test_device_forwards_argv(cli, monkeypatch):
    seen = []
    fake = types.ModuleType("stages.acquire.devices.simulator")
    fake.main = lambda argv: seen.append(argv) or 3
    monkeypatch.setitem(sys.modules, "stages.acquire.devices.simulator", fake)
    code, _, _ = cli("device", "serve", "--port", "5020")
    assert code == 3 and seen == [["serve", "--port", "5020"]]


def test_progress_bars_when_enabled(capsys):
    from pipeline.progress import Progress

    bars = Progress({"scene": (4, 3), "depth": (2, 2)}, enabled=True)
    for _ in range(3):
        bars.update("scene")
    bars.close()
    err = capsys.readouterr().err
    assert "scene: 100%" in err and "4/4" in err and "depth:   0%" in err and "0/2" in err
    assert not Progress({"scene": (1, 1)}, enabled=False)._bars


def test_status_of_a_source_stage_on_a_fresh_store(workdir, write_workflow, cli):
    np.save(workdir / "data.npy", np.arange(16.0))
    wf = write_workflow({"f": {"uses": "tests.engine.toystages.filesrc", "params": {"path": "data.npy"}}})
    code, out, err = cli("status", wf)
    assert code == 0 and out.split()[1] == "missing", err
