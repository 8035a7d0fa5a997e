"""Exports: selection, placeholders, complex parts, normalisation, formats, atomic files."""

import numpy as np
import pytest

import pipeline
from pipeline.errors import UserError
from pipeline.export import export_array, normalized, to_real
from stages.contract import LazyArray
from stages.imageio import read_image, read_pfm

from .conftest import toy, two_stage


def test_to_real_parts():
    z = np.array([3 + 4j, -1j], dtype=np.complex64)
    np.testing.assert_allclose(to_real(z, "intensity"), [25, 1], rtol=1e-7)
    np.testing.assert_allclose(to_real(z, "amplitude"), [5, 1], rtol=1e-7)
    np.testing.assert_allclose(to_real(z, "phase"), [np.arctan2(4, 3), -np.pi / 2], rtol=1e-7)
    np.testing.assert_array_equal(to_real(z, "real"), [3, 0])
    np.testing.assert_array_equal(to_real(z, "imag"), [4, -1])
    with pytest.raises(UserError, match="part 'abs'"):
        to_real(z, "abs")


def test_normalized():
    np.testing.assert_allclose(normalized(np.array([0.0, 2.0, 4.0])), [0, 0.5, 1])  # x / max
    np.testing.assert_allclose(normalized(np.array([-1.0, 0.0, 3.0])), [0, 0.25, 1])  # (x-min)/(max-min)


def test_placeholders_iterate_leading_axes(workdir):
    lf = np.random.default_rng(0).random((2, 3, 4, 5, 3)).astype(np.float32)
    files = export_array(LazyArray(lf), {}, {"array": "lf", "to": "views/v_{0}_{1}.exr"})
    assert len(files) == 6
    np.testing.assert_array_equal(read_image(workdir / "views" / "v_1_2.exr"), lf[1, 2])  # EXR float32 exact
    (one,) = export_array(LazyArray(lf), {}, {"array": "lf", "to": "c.pfm", "select": [1, -1]})
    np.testing.assert_array_equal(read_pfm(one), lf[1, 2])
    rows = export_array(LazyArray(lf), {}, {"array": "lf", "to": "row{0}.npy", "select": [0, 1, 2]})
    assert [r.name for r in rows] == [f"row{i}.npy" for i in range(5)]
    np.testing.assert_array_equal(np.load(rows[3]), lf[0, 1, 2, 3])


def test_png_bits_and_colormap(workdir):
    img = np.linspace(0, 1, 64, dtype=np.float32).reshape(8, 8)
    (p16,) = export_array(LazyArray(img), {}, {"array": "a", "to": "a.png"})
    np.testing.assert_allclose(read_image(p16)[..., 0], img, atol=0.5 / 65535 + 1e-7)  # 16-bit quantisation
    (p8,) = export_array(LazyArray(img), {}, {"array": "a", "to": "b.png", "colormap": True})
    rgb = read_image(p8, dtype="native")
    assert rgb.dtype == np.uint8 and rgb.shape == (8, 8, 3)


def test_bad_exports_fail_before_any_work(workdir, write_workflow, cli):
    stages = two_stage()
    for exp, needle in [({"array": "nope", "to": "x.png"}, "exports[0].array: 'nope' is not an array"),
                        ({"array": "values", "to": "x.gif"}, "no known suffix"),
                        ({"array": "values", "to": "x.png", "select": [99]}, "index 99 outside axis 0"),
                        ({"array": "values", "to": "x.png", "select": [1]}, "not an image")]:
        stages["twice"]["exports"] = [exp]
        code, out, err = cli("run", write_workflow(stages), "--no-progress")
        assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert not list((workdir / "store" / "nodes").glob("toy_scale/*/*.zarr"))


def test_workflow_exports_written_every_run(workdir, write_workflow):
    stages = {"w": {"uses": toy("ramp"), "params": {"dtype": "complex64", "kind": "wavefield", "shape": [8, 8],
                                                   "tile": [4, 4]},
                    "exports": [{"array": "values", "to": "out/phase.npy", "part": "phase"},
                                {"array": "values", "to": "out/i.png", "normalize": True, "bits": 8}]}}
    run = pipeline.run(write_workflow(stages))
    z = run["w"]["values"]
    np.testing.assert_array_equal(np.load("out/phase.npy"), np.angle(z).astype(np.float32))
    assert read_image("out/i.png", dtype="native").dtype == np.uint8
    (workdir / "out" / "phase.npy").unlink()
    again = pipeline.run(workdir / "wf.yaml")
    assert again.computed_tiles == {"w": 0} and (workdir / "out" / "phase.npy").is_file()
    assert again.record["exports"] == ["out/phase.npy", "out/i.png"]


def test_hci_format_uses_write_hci(workdir, monkeypatch):
    import sys
    import types

    calls = []
    fake = types.ModuleType("stages.acquire.lightfield")
    fake.write_hci = lambda path, lf, attrs: (path.mkdir(), (path / "lf.npy").write_bytes(b"x"),
                                              calls.append((lf.shape, attrs)))
    monkeypatch.setitem(sys.modules, "stages.acquire.lightfield", fake)
    lf = np.zeros((2, 2, 4, 4, 3), np.float32)
    (folder,) = export_array(LazyArray(lf), {"grid": [2, 2]}, {"array": "lf", "to": "out/hci", "format": "hci"})
    assert (folder / "lf.npy").is_file() and calls == [((2, 2, 4, 4, 3), {"grid": [2, 2]})]
    export_array(LazyArray(lf), {"grid": [2, 2]}, {"array": "lf", "to": "out/hci", "format": "hci"})  # replaces
    assert [p.name for p in (workdir / "out").iterdir()] == ["hci"]


def test_finished_stages_export_even_when_a_later_stage_fails(workdir, write_workflow):
    stages = {"r": {"uses": toy("ramp"), "params": {"shape": [8, 8], "tile": [8, 8]},
                    "exports": [{"array": "values", "to": "out/r.npy"}]},
              "bad": {"uses": toy("scale"), "inputs": {"src": "r"}, "params": {"factor": -1},
                      "exports": [{"array": "values", "to": "out/bad.npy"}]}}
    with pytest.raises(RuntimeError, match="a bug on purpose"):
        pipeline.run(write_workflow(stages))
    assert (workdir / "out" / "r.npy").is_file() and not (workdir / "out" / "bad.npy").exists()
