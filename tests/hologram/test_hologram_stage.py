"""The hologram stage: plan, chunk independence, evaluators, resume through the engine."""

import warnings

import numpy as np
import pytest
import yaml

from stages import hologram
from stages.contract import run_plan
from stages.holo.layered import layered_sum
from stages.holo.pointsum import point_sum
from tests.hologram.tiny import lf_attrs, plane_lightfield


@pytest.fixture(scope="module")
def plane():
    return plane_lightfield(lf_attrs(), disparity=0.4)


def test_plan_describes_the_hologram_node(plane):
    p = hologram.Params(oversampling=1.0, sets=2, iterations=3, chunk=32)
    plan = hologram.plan({"lightfield": plane}, p)
    spec = plan.arrays["field"]
    ny, nx = plan.attrs["shape"]
    assert spec.shape == (6, 3, ny, nx) and spec.dtype == "complex64" and spec.kind == "wavefield"
    assert spec.chunks == (6, 3, 32, 32) and spec.tile_axes == (2, 3)
    assert plan.tiles == (-(-ny // 32), -(-nx // 32)) and not plan.alignment_errors()
    for key in ("pitch", "wavelengths", "z", "sets", "iterations", "grid", "baseline", "focal_length_px",
                "focus_distance", "source_solid_angle"):
        assert key in plan.attrs
    assert plan.attrs["z"] == 0.0 and len(plan.attrs["wavelengths"]) == 3
    assert plan.attrs["amplitude"] == "unit"  # the inverse mapping reads it


def test_chunks_are_independent_of_the_chunk_size(plane):
    # Each chunk is computed from exactly the sources whose footprints overlap it, so any
    # chunking gives the same field up to the float32 kernel's accuracy (1e-4 relative RMS against
    # float64; chunk origins change the float32 coordinates).
    small = run_plan(hologram.STAGE, {"lightfield": plane}, hologram.Params(oversampling=1.0, chunk=24))
    whole = run_plan(hologram.STAGE, {"lightfield": plane}, hologram.Params(oversampling=1.0, chunk=4096))
    a, b = small.arrays["field"][:], whole.arrays["field"][:]
    assert np.abs(b).max() > 0
    assert np.sqrt(np.mean(np.abs(a - b) ** 2) / np.mean(np.abs(b) ** 2)) < 1e-4


def test_each_chunk_only_reads_the_views_whose_tiles_overlap_it(plane):
    p = hologram.Params(oversampling=1.0, overlap=0.0)
    g = hologram._geometry(plane, p)
    r0, r1 = g.tile_range(0, 0)
    c0, c1 = g.tile_range(2, 1)
    views = hologram.chunk_sources(g, {"lightfield": plane}, slice(r0 + 1, r1 - 1), slice(c0 + 1, c1 - 1), p)
    assert [src["view"] for src, _, _ in views] == [(0, 2)]


def test_layered_evaluator_meets_its_tolerance(plane):
    exact = run_plan(hologram.STAGE, {"lightfield": plane}, hologram.Params(oversampling=1.0))
    fast = run_plan(hologram.STAGE, {"lightfield": plane}, hologram.Params(oversampling=1.0, evaluator="layered"))
    a, b = fast.arrays["field"][:], exact.arrays["field"][:]
    assert np.sqrt(np.mean(np.abs(a - b) ** 2) / np.mean(np.abs(b) ** 2)) < 0.01


def test_layered_evaluator_falls_back_to_exact_when_the_check_fails():
    rng = np.random.default_rng(0)
    pos = np.c_[rng.uniform(-1e-4, 1e-4, 30), rng.uniform(-1e-4, 1e-4, 30), -rng.uniform(2e-3, 3e-3, 30)]
    kw = dict(origin=(-32e-6, -32e-6), pitch=1e-6, positions=pos, amplitudes=np.ones(30),
              phases=rng.uniform(0, 6, 30), wavelengths=[0.5e-6])
    with pytest.warns(RuntimeWarning, match="recomputed with the exact sum"):
        got = layered_sum((64, 64), tolerance=1e-6, **kw)
    assert np.allclose(got, point_sum((64, 64), **kw))


def test_bad_parameters_name_themselves(plane):
    with pytest.raises(ValueError, match="evaluator"):
        hologram.Params(evaluator="fast")
    with pytest.raises(ValueError, match="sets"):
        hologram.Params(sets=0)
    with pytest.raises(ValueError, match="pitch: .* undersamples"):
        hologram.plan({"lightfield": plane}, hologram.Params(pitch=0.01))
    with pytest.raises(ValueError, match="overlap"):
        hologram.plan({"lightfield": plane}, hologram.Params(overlap=1.5))


def test_resume_recomputes_only_the_missing_chunks(tmp_path):
    import pipeline
    from pipeline.events import read_events
    wf = tmp_path / "wf.yaml"
    wf.write_text(yaml.safe_dump({"schema_version": 1, "store": str(tmp_path / "store"), "stages": {
        "scene": {"uses": "acquire.synthetic",
                  "params": {"scene": "lambertian", "grid": [3, 3], "resolution": [16, 16], "supersample": 1}},
        "holo": {"uses": "hologram", "inputs": {"lightfield": "scene"}, "params": {"oversampling": 1.0, "chunk": 32}},
    }}))
    first = pipeline.run(wf, progress=False)
    node = first.nodes["holo"].path
    reference = np.array(first.nodes["holo"]["field"][:])
    # The state a kill leaves: two chunks (and their tile markers) never written, node not sealed.
    for i, j in ((0, 1), (2, 1)):
        (node / "_tiles" / f"{i}.{j}").unlink()
        (node / "field" / "c" / "0" / "0" / str(i) / str(j)).unlink()
    (node / "_SEALED").unlink()
    runs_before = set((tmp_path / "store" / "runs").glob("*.events.jsonl"))
    second = pipeline.run(wf, progress=False)
    new_log, = set((tmp_path / "store" / "runs").glob("*.events.jsonl")) - runs_before
    done = sorted(tuple(e["tile"]) if isinstance(e["tile"], list) else e["tile"]
                  for e in read_events(new_log) if e["event"] == "tile_done" and e["node"] == "holo")
    assert len(done) == 2, done
    assert np.array_equal(np.array(second.nodes["holo"]["field"][:]), reference)
