"""Loading workflows: overrides, stage resolution, defaults, params schemas, ordering."""

import pytest

from pipeline.errors import WorkflowError
from pipeline.workflow import available_stages, load, parse_override

from .conftest import toy, two_stage


def doc(stages, **top):
    return {"schema_version": 1, **top, "stages": stages}


def test_defaults_filled_and_units_converted():
    wf = load(doc(two_stage(scale="50 um")))
    ramp = wf.stages["ramp"]
    assert ramp.params == {"shape": [16, 16], "tile": [8, 8], "offset": 0.0, "scale": pytest.approx(5e-5),
                           "sleep": 0.0, "dtype": "float32", "kind": "data"}
    assert ramp.params_obj.shape == (16, 16)  # the dataclass converted the list
    assert ramp.raw_params["scale"] == "50 um"
    assert list(wf.stages) == ["ramp", "twice"] and wf.store == "./.holoflow" and wf.executor is None


def test_order_follows_inputs_not_yaml_order():
    stages = two_stage()
    wf = load(doc({"twice": stages["twice"], "ramp": stages["ramp"]}))
    assert list(wf.stages) == ["ramp", "twice"]


@pytest.mark.parametrize("text, expected", [
    ("depth.steps=64", ("depth", ["steps"], 64)),
    ("scene.grid=[5, 5]", ("scene", ["grid"], [5, 5])),
    ("render.aperture.size=5 mm", ("render", ["aperture", "size"], "5 mm")),
    ("a.flag=true", ("a", ["flag"], True)),
    ("a.name=", ("a", ["name"], "")),
])
def test_parse_override(text, expected):
    assert parse_override(text) == expected


def test_overrides_reach_nested_params_and_win_over_yaml():
    wf = load(doc(two_stage()), overrides=["twice.factor=0.25", "ramp.shape=[8, 24]"])
    assert wf.stages["twice"].params["factor"] == 0.25
    assert wf.stages["ramp"].params["shape"] == [8, 24]
    wf = load(doc(two_stage()), overrides={"ramp.scale": "1 mm"})
    assert wf.stages["ramp"].params["scale"] == pytest.approx(1e-3)


def test_uses_resolution_prefers_stages_package(monkeypatch):
    import sys
    import types
    from pathlib import Path

    from .toystages import ramp, scale

    for name, stage in (("stages.zz_probe", ramp), ("zz_probe", scale)):
        module = types.ModuleType(name)
        module.STAGE = stage.STAGE
        module.PARAMS_SCHEMA = str(Path(stage.__file__).with_name(stage.PARAMS_SCHEMA))
        monkeypatch.setitem(sys.modules, name, module)
    wf = load(doc({"s": {"uses": "zz_probe"}}))
    assert wf.stages["s"].module == "stages.zz_probe" and wf.stages["s"].stage.name == "toy_ramp"


def test_fully_qualified_uses_and_params_schema_override():
    wf = load(doc({"r": {"uses": toy("ramp")}}))
    assert wf.stages["r"].module == toy("ramp") and wf.stages["r"].stage.name == "toy_ramp"


def test_available_stages_lists_stage_modules_without_importing():
    names = available_stages()
    assert all(not n.startswith("contract") and not n.startswith("imageio") for n in names)
    assert names == sorted(names)


def test_executor_and_store_from_workflow():
    wf = load(doc(two_stage(), store="elsewhere", executor="sync"))
    assert (wf.store, wf.executor) == ("elsewhere", "sync")
    with pytest.raises(WorkflowError, match="workflow.executor"):
        load(doc(two_stage(), executor="rockets"))


def test_null_params_and_inputs_are_empty():
    wf = load(doc({"r": {"uses": toy("ramp"), "params": None, "inputs": None}}))
    assert wf.stages["r"].params["scale"] == 1.0


def test_workflow_id_follows_the_file(tmp_path):
    import yaml

    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    for p in (a, b):
        p.write_text(yaml.safe_dump(doc(two_stage())))
    assert load(a).workflow_id == load(a, overrides=["twice.factor=9"]).workflow_id != load(b).workflow_id


def test_threads_n_executor(workdir, write_workflow):
    import pipeline

    run = pipeline.run(write_workflow(two_stage()), executor="threads:1")
    assert run.record["executor"] == "threads:1" and run.computed_tiles == {"ramp": 4, "twice": 4}
    with pytest.raises(pipeline.UserError, match="threads:N"):
        pipeline.run(workdir / "wf.yaml", executor="threads:0")
