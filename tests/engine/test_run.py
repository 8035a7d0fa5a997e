"""pipeline.run: content addressing, caching, recomputation, node attrs, codecs, sources, captures."""

import numpy as np
import pytest

import pipeline
from pipeline.events import read_events

from .conftest import toy, two_stage


def expected_ramp(shape=(16, 16), scale=2e-3, offset=0.0):
    y, x = np.mgrid[:shape[0], :shape[1]]
    return (offset + scale * (y * shape[1] + x)).astype("float32")


def test_run_computes_then_caches(workdir, write_workflow):
    wf = write_workflow(two_stage())
    first = pipeline.run(wf)
    assert first.computed_tiles == {"ramp": 4, "twice": 4}
    np.testing.assert_array_equal(first.nodes["ramp"]["values"], expected_ramp())  # exact: float32 of the same formula
    np.testing.assert_array_equal(first["twice"]["values"], expected_ramp() * np.float32(3))
    second = pipeline.run(wf)
    assert second.computed_tiles == {"ramp": 0, "twice": 0}
    assert [n["state"] for n in second.record["stages"].values()] == ["cached", "cached"]
    assert second["twice"].key == first["twice"].key
    assert not [e for e in read_events(second.events_path) if e["event"] == "tile_done"]


def test_param_change_recomputes_stage_and_downstream_only(workdir, write_workflow):
    wf = write_workflow(two_stage())
    base = pipeline.run(wf)
    down = pipeline.run(wf, overrides=["twice.factor=5"])
    assert down.computed_tiles == {"ramp": 0, "twice": 4}
    assert down["ramp"].key == base["ramp"].key and down["twice"].key != base["twice"].key
    up = pipeline.run(wf, overrides={"ramp.offset": 1.0})
    assert up.computed_tiles == {"ramp": 4, "twice": 4}
    np.testing.assert_array_equal(up["twice"]["values"], expected_ramp(offset=1.0) * np.float32(3))


def test_units_and_defaults_enter_the_key_resolved(workdir, write_workflow):
    a = pipeline.run(write_workflow(two_stage(scale="2 mm"), name="a.yaml"))
    b = pipeline.run(write_workflow(two_stage(scale=0.002, offset=0), name="b.yaml"))
    assert a["ramp"].key == b["ramp"].key  # "2 mm" == 0.002 m, offset 0 == the default 0.0
    prov = a["ramp"].attrs["holoflow"]
    assert prov["params"]["scale"] == pytest.approx(0.002) and prov["params"]["sleep"] == 0.0
    assert prov["stage"] == "toy_ramp" and prov["version"] == "1" and prov["key"] == a["ramp"].key
    assert a["twice"].attrs["holoflow"]["inputs"] == {"src": a["ramp"].key}
    assert a["twice"].attrs["upstream_nx"] == 16  # plan attrs saw the upstream attrs


def test_store_layout(workdir, write_workflow):
    r = pipeline.run(write_workflow(two_stage()))
    key = r["ramp"].key
    node = workdir / "store" / "nodes" / "toy_ramp" / key[:2] / f"{key}.zarr"
    assert r["ramp"].path == node
    assert (node / "_SEALED").is_file()
    assert sorted(p.name for p in (node / "_tiles").iterdir()) == ["0.0", "0.1", "1.0", "1.1"]
    assert (workdir / "store" / "runs" / f"{r.run_id}.json").is_file()
    assert (workdir / "store" / "runs" / f"{r.run_id}.events.jsonl").is_file()
    assert not (node.parent / f"{key}.zarr.lock").exists()  # released


@pytest.mark.parametrize("kind, codecs", [("wavefield", ["bytes", "crc32c"]),
                                          ("image", ["bytes", "zstd", "crc32c"]),
                                          ("depth", ["bytes", "zstd", "crc32c"]),
                                          ("data", ["bytes", "zstd", "crc32c"])])
def test_codecs_by_kind_recorded(workdir, write_workflow, kind, codecs):
    dtype = "complex64" if kind == "wavefield" else "float32"
    r = pipeline.run(write_workflow({"r": {"uses": toy("ramp"), "params": {"kind": kind, "dtype": dtype}}}))
    recorded = r["r"].attrs["holoflow"]["arrays"]["values"]
    assert recorded["kind"] == kind
    assert [c["name"] for c in recorded["codecs"]] == codecs
    values = r["r"]["values"]
    assert values.dtype == np.dtype(dtype)


def test_lazy_arrays_read_only_slices(workdir, write_workflow):
    r = pipeline.run(write_workflow(two_stage()))
    arr = r["ramp"].arrays["values"]
    assert arr.shape == (16, 16) and arr.chunks == (8, 8) and arr.dtype == np.float32
    assert arr.attrs == {"units": "m"}
    np.testing.assert_array_equal(arr[3:5, 9], expected_ramp()[3:5, 9])


def test_sources_hashed_into_key(workdir, write_workflow):
    np.save(workdir / "data.npy", np.arange(16.0))
    wf = write_workflow({"f": {"uses": toy("filesrc"), "params": {"path": "data.npy"}}})
    first = pipeline.run(wf)
    assert list(first["f"].attrs["holoflow"]["sources"]) == ["data.npy"]
    assert pipeline.run(wf)["f"].key == first["f"].key
    np.save(workdir / "data.npy", np.arange(16.0) * 2)
    changed = pipeline.run(wf)
    assert changed["f"].key != first["f"].key
    np.testing.assert_array_equal(changed["f"]["values"], (np.arange(16.0) * 2).reshape(4, 4))


def test_hardware_capture_ids(workdir, write_workflow):
    wf = write_workflow({"cam": {"uses": toy("capture")}})
    first = pipeline.run(wf)
    cid = first.record["capture_ids"]["cam"]
    assert cid.startswith("cap-") and first["cam"].attrs["capture_id"] == cid
    second = pipeline.run(wf)  # the first finished: a new run is a new capture
    assert second.record["capture_ids"]["cam"] != cid and second["cam"].key != first["cam"].key
    with pytest.raises(RuntimeError, match="device fault"):
        pipeline.run(wf, overrides=["cam.fail=true"])
    failed = [r for r in second.store.list_runs() if r["status"] == "failed"][-1]
    resumed = pipeline.run(wf)
    # resuming after an unfinished run of the same workflow reuses its capture id
    assert resumed.record["capture_ids"]["cam"] == failed["capture_ids"]["cam"]
    fixed = pipeline.run(write_workflow({"cam": {"uses": toy("capture"), "params": {"capture_id": "take-1"}}},
                                        name="fixed.yaml"))
    assert fixed.record["capture_ids"]["cam"] == "take-1"
    assert pipeline.run(workdir / "fixed.yaml")["cam"].key == fixed["cam"].key


def test_reproducible_capture_gets_its_stage_id(workdir, write_workflow):
    # A seeded simulator: "auto" resolves through STAGE.capture_id, so runs agree on the key.
    wf = write_workflow({"cam": {"uses": toy("capture"), "params": {"simulated": True}}})
    first = pipeline.run(wf)
    assert first.record["capture_ids"]["cam"] == "sim-fixed"
    second = pipeline.run(wf)
    assert second["cam"].key == first["cam"].key and second.computed_tiles == {"cam": 0}


def test_sync_executor_gives_the_same_arrays(workdir, write_workflow):
    threaded = pipeline.run(write_workflow(two_stage()), store="s1")
    sync = pipeline.run(workdir / "wf.yaml", store="s2", executor="sync")
    assert sync["twice"].key == threaded["twice"].key
    np.testing.assert_array_equal(sync["twice"]["values"], threaded["twice"]["values"])


def test_misaligned_plan_is_an_error_before_any_work(workdir, write_workflow):
    from pipeline.errors import StageError

    # tile (8, 8) on a (16, 20) array leaves a ragged last chunk: still aligned (3 chunks, 3 tiles)
    ok = pipeline.run(write_workflow({"r": {"uses": toy("ramp"), "params": {"shape": [16, 20]}}}, name="ok.yaml"))
    assert ok["r"]["values"].shape == (16, 20)
    with pytest.raises(StageError, match="not one chunk per tile"):
        pipeline.run(write_workflow({"b": {"uses": toy("badplan")}}, name="bad.yaml"))
    assert not list((workdir / "store" / "nodes").glob("toy_badplan/*/*.zarr"))


def test_node_attrs_follow_node_schema(workdir, write_workflow):
    import json

    import jsonschema

    from pipeline.keys import node_key
    from pipeline.params import DATA_SCHEMA

    schema = json.loads((DATA_SCHEMA / "node.schema.json").read_text())
    run = pipeline.run(write_workflow(two_stage()))
    for sid in ("ramp", "twice"):
        attrs = run[sid].attrs
        jsonschema.Draft202012Validator(schema).validate(attrs)
        prov = attrs["holoflow"]
        # the key in the attrs is recomputable from the provenance beside it
        assert node_key(**{k: prov[k] for k in ("stage", "version", "params", "inputs", "sources")}) == prov["key"]


def test_two_stage_ids_with_the_same_key_share_one_node(workdir, write_workflow):
    stages = two_stage()
    stages["again"] = dict(stages["twice"])
    run = pipeline.run(write_workflow(stages))
    assert run["again"].key == run["twice"].key
    assert run.record["stages"]["again"]["state"] == "same node as twice"
    np.testing.assert_array_equal(run["again"]["values"], run["twice"]["values"])


def test_unsealed_template_with_another_layout_is_rebuilt(workdir, write_workflow):
    from .toystages import ramp

    wf = write_workflow({"r": {"uses": toy("ramp"), "params": {"shape": [16, 16], "tile": [8, 8]}}})
    first = pipeline.run(wf)
    (first["r"].path / "_SEALED").unlink()
    original = ramp.plan

    def coarser(inputs, p):  # the stage "changed its tiling without a version bump"
        plan = original(inputs, p)
        spec = plan.arrays["values"]
        import dataclasses
        return dataclasses.replace(plan, tiles=(1, 1), arrays={"values": dataclasses.replace(spec, chunks=(16, 16))})

    object.__setattr__(ramp.STAGE, "plan", coarser)
    try:
        again = pipeline.run(wf)
    finally:
        object.__setattr__(ramp.STAGE, "plan", original)
    assert again.computed_tiles == {"r": 1} and again["r"].arrays["values"].chunks == (16, 16)
    np.testing.assert_array_equal(again["r"]["values"], first["r"]["values"])
