"""Fixtures for the engine tests: a workflow writer, a CLI runner, store snapshots."""

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pipeline.cli import main

ROOT = Path(__file__).resolve().parents[2]
TOY = "tests.engine.toystages"


def toy(name):
    return f"{TOY}.{name}"


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A fresh working directory (exports and the default store are relative to it)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def write_workflow(workdir):
    def write(stages, name="wf.yaml", **top):
        doc = {"schema_version": 1, "store": "./store", **top, "stages": stages}
        path = workdir / name
        path.write_text(yaml.safe_dump(doc, sort_keys=False))
        return path
    return write


def two_stage(**ramp):
    params = {"shape": [16, 16], "tile": [8, 8], "scale": "2 mm", **ramp}
    return {"ramp": {"uses": toy("ramp"), "params": params},
            "twice": {"uses": toy("scale"), "inputs": {"src": "ramp"}, "params": {"factor": 3}}}


@pytest.fixture
def cli(capsys):
    """Run ``holoflow`` in-process: returns (exit code, stdout, stderr)."""
    def run(*argv):
        code = main([str(a) for a in argv])
        out = capsys.readouterr()
        return code, out.out, out.err
    return run


def env():
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return e


def holoflow_cmd(*args):
    return [sys.executable, "-m", "pipeline.cli", *map(str, args)]


def run_subprocess(*args, cwd, timeout=60):
    return subprocess.run(holoflow_cmd(*args), cwd=cwd, env=env(), capture_output=True, text=True,
                          timeout=timeout)


def snapshot(store: Path) -> dict:
    """sha256 of every file under the store's nodes (to prove nodes were left intact)."""
    out = {}
    nodes = Path(store) / "nodes"
    for p in sorted(nodes.rglob("*")) if nodes.exists() else []:
        if p.is_file():
            out[str(p.relative_to(nodes))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out
