"""A corrupt or truncated chunk is detected (crc32c), reported, and its tile recomputed."""

import numpy as np
import pytest

import pipeline

from .conftest import snapshot, two_stage


def chunk(store, stage, coords):
    (node,) = (store / "nodes" / stage).glob("*/*.zarr")
    return node, node / "values" / "c" / coords[0] / coords[1]


@pytest.mark.parametrize("damage", ["flip", "truncate"])
def test_corrupt_upstream_chunk_detected_and_recomputed(workdir, write_workflow, cli, damage):
    wf = write_workflow(two_stage())
    good = pipeline.run(wf)
    store = workdir / "store"
    node, path = chunk(store, "toy_ramp", ("1", "0"))
    data = path.read_bytes()
    path.write_bytes(data[:7] + bytes([data[7] ^ 0xFF]) + data[8:] if damage == "flip" else data[:len(data) // 2])
    # a downstream change makes the run read the damaged upstream chunk
    twice_rel = str(good["twice"].path.relative_to(store / "nodes"))
    before_twice = {k: v for k, v in snapshot(store).items() if k.startswith(twice_rel)}
    code, out, err = cli("run", wf, "--set", "twice.factor=5", "--no-progress")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert "failed its crc32c checksum" in lines[0] and "values/c/1/0" in lines[0] and "run the same command again" in lines[0]
    assert not (node / "_SEALED").exists() and not (node / "_tiles" / "1.0").exists()
    assert (node / "_tiles" / "0.0").exists()  # other tiles kept
    after_twice = {k: v for k, v in snapshot(store).items() if k.startswith(twice_rel)}
    assert after_twice == before_twice  # the sealed downstream node of factor 3 is untouched
    rerun = pipeline.run(wf, overrides=["twice.factor=5"])
    assert rerun.computed_tiles["ramp"] == 1
    np.testing.assert_array_equal(rerun["twice"]["values"], good["ramp"]["values"] * np.float32(5))
    np.testing.assert_array_equal(rerun["ramp"]["values"], good["ramp"]["values"])


def test_corrupt_chunk_of_exported_node_detected(workdir, write_workflow, cli):
    stages = two_stage()
    stages["twice"]["exports"] = [{"array": "values", "to": "out/v.npy"}]
    wf = write_workflow(stages)
    pipeline.run(wf)
    node, path = chunk(workdir / "store", "toy_scale", ("0", "1"))
    path.write_bytes(path.read_bytes()[:-3])
    code, out, err = cli("run", wf, "--no-progress")
    assert code == 2 and "failed its crc32c checksum" in err
    assert pipeline.run(wf).computed_tiles == {"ramp": 0, "twice": 1}
    np.testing.assert_array_equal(np.load(workdir / "out" / "v.npy"), pipeline.run(wf)["twice"]["values"])
