"""Every bad input of issue 2: one clear line on stderr, exit code 2, existing nodes intact."""

import pytest
import yaml

from .conftest import run_subprocess, snapshot, toy, two_stage


@pytest.fixture
def populated(workdir, write_workflow, cli):
    """A store with two sealed nodes from a good run."""
    good = write_workflow(two_stage(), name="good.yaml")
    code, out, err = cli("run", good, "--no-progress")
    assert code == 0, err
    return workdir / "store", snapshot(workdir / "store")


def assert_user_error(result, store_and_before, *needles):
    code, out, err = result
    store, before = store_and_before
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("holoflow: error: ")
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert snapshot(store) == before, "existing nodes were modified"
    return lines[0]


def test_malformed_yaml(populated, workdir, cli):
    bad = workdir / "bad.yaml"
    bad.write_text("schema_version: 1\nstages:\n  ramp: {uses: x\n    params: [1, 2\n")
    assert_user_error(cli("run", bad), populated, "bad.yaml", "malformed YAML at line")


def test_unknown_stage(populated, write_workflow, cli):
    wf = write_workflow({"a": {"uses": "no_such_stage"}})
    assert_user_error(cli("run", wf), populated, "stages.a.uses", "unknown stage 'no_such_stage'", "available:")


def test_unknown_param(populated, write_workflow, cli):
    stages = two_stage()
    stages["twice"]["params"]["factr"] = 2
    msg = assert_user_error(cli("run", write_workflow(stages)), populated, "stages.twice.params.factr",
                            "unknown parameter")
    assert "factor" in msg  # names the known ones


def test_wrong_type(populated, write_workflow, cli):
    stages = two_stage()
    stages["twice"]["params"]["factor"] = "lots"
    assert_user_error(cli("run", write_workflow(stages)), populated, "stages.twice.params.factor: lots",
                      "wrong type; expected number")


def test_negative_length(populated, write_workflow, cli):
    assert_user_error(cli("run", write_workflow(two_stage(scale="-3 mm"))), populated,
                      "stages.ramp.params.scale: -3 mm must be > 0")


def test_length_with_angle_unit(populated, write_workflow, cli):
    assert_user_error(cli("run", write_workflow(two_stage(scale="3 deg"))), populated,
                      "stages.ramp.params.scale: '3 deg' is not a length")


def test_missing_input_file(populated, write_workflow, cli):
    wf = write_workflow({"f": {"uses": toy("filesrc"), "params": {"path": "nowhere/data.npy"}}})
    assert_user_error(cli("run", wf), populated, "stages.f.params", "'nowhere/data.npy' does not exist")


def test_cycle_in_inputs(populated, write_workflow, cli):
    wf = write_workflow({
        "a": {"uses": toy("scale"), "inputs": {"src": "b"}},
        "b": {"uses": toy("scale"), "inputs": {"src": "a"}}})
    assert_user_error(cli("run", wf), populated, "cycle a -> b -> a")


def test_input_naming_unknown_stage(populated, write_workflow, cli):
    wf = write_workflow({"a": {"uses": toy("scale"), "inputs": {"src": "ghost"}}})
    assert_user_error(cli("run", wf), populated, "stages.a.inputs.src: no stage 'ghost'")


def test_unwired_and_unknown_input_slots(populated, write_workflow, cli):
    wf = write_workflow({"a": {"uses": toy("scale")}})
    assert_user_error(cli("run", wf), populated, "stages.a.inputs", "'src' of stage 'toy_scale' is not wired")
    stages = two_stage()
    stages["twice"]["inputs"]["other"] = "ramp"
    assert_user_error(cli("run", write_workflow(stages)), populated, "stages.twice.inputs.other", "no input")


def test_store_not_writable(populated, workdir, write_workflow, cli):
    (workdir / "a_file").write_text("not a folder")
    wf = write_workflow(two_stage())
    assert_user_error(cli("run", wf, "--store", workdir / "a_file" / "store"), populated, "is not writable",
                      "--store")


def test_unknown_workflow_key_and_bad_schema_version(populated, workdir, cli):
    bad = workdir / "bad.yaml"
    bad.write_text(yaml.safe_dump({"schema_version": 2, "stages": two_stage()}))
    assert_user_error(cli("run", bad), populated, "workflow.schema_version: 2 must be 1")
    bad.write_text(yaml.safe_dump({"schema_version": 1, "stagez": {}, "stages": two_stage()}))
    assert_user_error(cli("run", bad), populated, "workflow.stagez: unknown key")


def test_bad_overrides(populated, write_workflow, cli):
    wf = write_workflow(two_stage())
    assert_user_error(cli("run", wf, "--set", "nostage.x=1"), populated, "no stage 'nostage'")
    assert_user_error(cli("run", wf, "--set", "twice"), populated, "STAGE.PARAM=VALUE")
    assert_user_error(cli("run", wf, "--set", "ramp.scale=-1 mm"), populated, "stages.ramp.params.scale")


def test_stage_rejects_params_in_post_init(populated, write_workflow, cli):
    assert_user_error(cli("run", write_workflow(two_stage(offset=13))), populated,
                      "stages.ramp.params: offset: 13 is unlucky")


def test_missing_workflow_file(populated, cli):
    assert_user_error(cli("run", "nope.yaml"), populated, "nope.yaml: no such workflow file")


def test_console_script_gives_one_line_and_exit_2(populated, workdir):
    """The same through a real process: no traceback reaches the user."""
    (workdir / "bad.yaml").write_text("stages: [")
    result = run_subprocess("run", "bad.yaml", cwd=workdir)
    assert_user_error((result.returncode, result.stdout, result.stderr), populated, "malformed YAML")


def test_a_bug_in_a_stage_keeps_its_traceback(workdir, write_workflow):
    stages = two_stage()
    stages["twice"]["params"]["factor"] = -1  # the toy stage raises RuntimeError: a bug, not a user error
    write_workflow(stages)
    result = run_subprocess("run", "wf.yaml", "--no-progress", cwd=workdir)
    assert result.returncode == 1
    assert "Traceback" in result.stderr and "a bug on purpose" in result.stderr
