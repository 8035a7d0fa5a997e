"""The ``acquire`` stage end to end against the simulator: flash falloff, light-field geometry, faults."""

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from stages.acquire.capture import STAGE, Params, simulated_capture_id
from stages.acquire.devices.modbus import DeviceConnectionError, DeviceError
from stages.acquire.devices.rig import Rig
from stages.acquire.devices.sim_optics import SimulatedOptics
from stages.acquire.devices.simulator import DeviceSimulator
from stages.acquire.flash import depth_compensation, max_compensation_depth
from stages.contract import run_plan
from stages.scene import scenes
from stages.scene.render import render

SMALL = dict(resolution=(48, 64), focal_length_px=56.0)
SCHEMA = Path(__file__).resolve().parents[2] / "data_schema" / "params" / "acquire.schema.json"


def _capture(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # d_cmax warning: the patches scene reaches 6.5 m
        return run_plan(STAGE, {}, Params(**kw))


def test_schema_lists_every_param_with_the_dataclass_default():
    props = json.loads(SCHEMA.read_text())["properties"]
    fields = {f.name: f.default for f in dataclasses.fields(Params)}
    assert set(props) == set(fields)
    for name, default in fields.items():
        want = list(default) if isinstance(default, tuple) else default
        assert props[name]["default"] == want, name


def test_bad_params_name_the_parameter():
    for kw, text in (({"mode": "triple"}, "acquire.mode"), ({"grid": [0, 3]}, "acquire.grid"),
                     ({"exposure": 30.0}, "acquire.exposure"), ({"d_off": 1.0}, "acquire.d_off"),
                     ({"resolution": [4, 4]}, r"acquire.resolution\[0\]"),
                     ({"grid": [9, 9], "baseline": 0.5}, "outermost camera position"),
                     ({"format": "dng", "resolution": [21, 32]}, "even height and width"),
                     ({"scene": "nowhere"}, "acquire.scene")):
        with pytest.raises(ValueError, match=text):
            Params(**kw)


def test_capture_matches_its_plan_and_is_deterministic():
    p = dict(SMALL, grid=(1, 2))
    a, b = _capture(**p), _capture(**p, connections=1)   # parallel and sequential frame reads agree
    plan = STAGE.plan({}, Params(**p))
    for name, spec in plan.arrays.items():
        assert a.arrays[name].shape == spec.shape and a.arrays[name].dtype == spec.dtype
        np.testing.assert_array_equal(a.arrays[name][...], b.arrays[name][...])
    assert a.attrs["grid"] == [1, 2] and a.attrs["resolution"] == [48, 64] and a.attrs["channels"] == 3
    assert simulated_capture_id(Params(**p)) == simulated_capture_id(Params(**p, port=1234, retries=9,
                                                                            connections=8))
    assert simulated_capture_id(Params(**p)) != simulated_capture_id(Params(**p, seed=1))
    c = _capture(**p, seed=1)
    assert not np.array_equal(a.arrays["tof_depth"][...], c.arrays["tof_depth"][...])


def test_adaptive_flash_brightness_follows_the_virtual_source_within_5_percent():
    """Patches at 1-6 m: captured flash light / albedo vs Eq. 7.9 at the true flash distance.

    Prediction per pixel: I_F * min(f_c(r), 255)/255 * cos(theta) / r^2 (r, theta
    from the flash to the true surface point); beyond d_cmax the flash is at
    full power and follows 1/r^2. Tolerance 5 % per patch (median over the
    patch interior), the issue's figure.
    """
    p = Params(**SMALL)
    lf = {fl: _capture(**SMALL, flash=fl).arrays["lightfield"][0, 0] for fl in ("off", "adaptive", "plain")}
    rig, scene = Rig(), scenes.get("patches")
    geo = render(scene, rig.camera("camera", focal_length_px=56.0, resolution=(48, 64)))
    i_f = SimulatedOptics(scene).flash_intensity
    d_cmax = max_compensation_depth(d_off=p.d_off, d_sub=p.d_sub, i_sub=p.I_sub)
    assert 4.0 < d_cmax < 5.0
    flash = np.asarray(rig.flash_position)
    for k, depth in enumerate((1, 2, 3, 4, 5, 6), start=1):
        inner = ndimage.binary_erosion(geo.primitive == k, iterations=1)
        assert inner.sum() >= 4
        pts = geo.position[inner].astype(float)
        r = np.linalg.norm(flash - pts, axis=1)
        cos = np.einsum("ij,ij->i", geo.normal[inner], (flash - pts) / r[:, None])
        albedo = geo.albedo[inner].mean(-1)
        f_c = np.minimum(depth_compensation(r, d_off=p.d_off, d_sub=p.d_sub, i_sub=p.I_sub), 255) / 255
        adaptive = (lf["adaptive"] - lf["off"])[inner].mean(-1) / albedo
        plain = (lf["plain"] - lf["off"])[inner].mean(-1) / albedo
        assert np.median(adaptive / (i_f * f_c * cos / r**2)) == pytest.approx(1.0, abs=0.05), depth
        assert np.median(plain / (i_f * p.I_sub / 255 * cos / r**2)) == pytest.approx(1.0, abs=0.01), depth
        if depth > 1:   # the virtual source brightens the far patches relative to the plain flash
            assert np.median(adaptive / plain) > np.median(f_c) / (p.I_sub / 255) * 0.95


def test_light_field_views_have_the_brief_disparity_convention():
    """A point at centre-view column s_c appears in view u at s_c + d (uc - u), d = f b (1/Z - 1/Z_f).

    f b = 4 px m makes d integral: +2 px at Z = 1 m, 0 at Z_f = 2 m, -1 px at 4 m,
    so a view is the centre view shifted by whole pixels on each patch (the
    flash is fixed and the patches Lambertian, so a surface point has the same
    radiance in every view). Tolerance 2e-3: register quantisation of the
    camera position (0.1 mm) and lens shift (0.01 px) moves samples by < 0.01 px.
    """
    f, b, zf = 56.0, 4.0 / 56.0, 2.0
    node = _capture(**SMALL, grid=(1, 3), baseline=b, focus_distance=zf, flash="plain")
    lf = node.arrays["lightfield"][...]
    geo = render(scenes.get("patches"), Rig().camera("camera", focal_length_px=f, resolution=(48, 64)))
    for k, z in ((1, 1.0), (2, 2.0), (4, 4.0)):
        d = int(round(f * b * (1 / z - 1 / zf)))
        inner = ndimage.binary_erosion(geo.primitive == k, iterations=1 + abs(d))
        t, s = np.nonzero(inner)
        for u in (0, 2):
            np.testing.assert_allclose(lf[0, u][t, s + d * (1 - u)], lf[0, 1][t, s], atol=2e-3,
                                       err_msg=f"patch at {z} m, view u={u}")
            # the patch outline itself moves by d (uc - u) whole pixels
            patch = geo.primitive == k
            region = ndimage.binary_dilation(patch, iterations=abs(d) + 1)
            bright = lf[0, u].mean(-1) > 0.3 * np.median(lf[0, 1].mean(-1)[patch])
            np.testing.assert_array_equal((bright & region), np.roll(patch, d * (1 - u), axis=1) & region)


def test_device_failure_raises_one_clear_error_and_the_next_run_captures_afresh():
    with DeviceSimulator(faults=["drop:5"]) as sim:
        p = dict(SMALL, device="modbus", port=sim.port, retries=2, timeout=2.0, backoff=0.0)
        with pytest.raises(DeviceConnectionError) as info:
            _capture(**p)
        assert "\n" not in str(info.value) and "tof: read frame" in str(info.value)
        node = _capture(**p)          # 2 drops left < 3 attempts: this capture succeeds, whole
        assert sim.fired == ["drop"] * 5
        assert np.isfinite(node.arrays["lightfield"][...]).all()
        assert node.arrays["tof_depth"][...].max() > 1.0


def test_rig_not_running_is_a_device_error():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(DeviceError, match=f"127.0.0.1:{port}.*connection refused"):
        _capture(**SMALL, device="modbus", port=port, retries=1, timeout=0.2, backoff=0.0)


def test_cli_reports_a_rig_that_is_not_running_in_one_line(tmp_path):
    import socket
    import subprocess
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    wf = tmp_path / "wf.yaml"
    wf.write_text(json.dumps({"schema_version": 1, "store": str(tmp_path / "store"), "stages": {"cap": {
        "uses": "acquire.capture", "params": {"device": "modbus", "port": port, "retries": 1, "timeout": 0.2,
                                              "backoff": 0.0, "resolution": [16, 16], "focal_length_px": 14.0}}}}))
    done = subprocess.run([sys.executable, "-m", "pipeline.cli", "run", str(wf), "--no-progress"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "connection refused" in lines[0] and "Traceback" not in done.stderr


def test_engine_stores_no_partial_capture_and_the_next_run_captures_afresh(tmp_path):
    from pipeline.errors import StageError
    from pipeline.runner import run

    store = tmp_path / "store"
    with DeviceSimulator(faults=["drop:3"]) as sim:
        wf = {"schema_version": 1, "store": str(store), "stages": {"cap": {"uses": "acquire.capture", "params": {
            "device": "modbus", "port": sim.port, "retries": 2, "timeout": 2.0, "backoff": 0.0,
            "resolution": [16, 16], "focal_length_px": 14.0}}}}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with pytest.raises(StageError, match="connection dropped"):
                run(wf, progress=False)
            assert not list(store.glob("nodes/acquire/*/*.zarr/_SEALED"))
            assert not list(store.glob("nodes/acquire/*/*.zarr/_tiles/*"))
            second = run(wf, progress=False)
    assert sim.fired == ["drop"] * 3
    assert len(list(store.glob("nodes/acquire/*/*.zarr/_SEALED"))) == 1
    lf = np.asarray(second.nodes["cap"].arrays["lightfield"][...])
    assert lf.shape == (1, 1, 16, 16, 3) and np.isfinite(lf).all() and lf.max() > 0


def test_multi_shot_tone_mapping_keeps_the_near_patch_out_of_saturation():
    """d_off = 0, I_sub = 255: single-shot is a full-power uniform flash that saturates the 1 m patch;
    multi-shot's flash tone mapping (Eq. 7.14-7.19, response from the exposure series) dims it."""
    kw = dict(SMALL, d_off=0.0, I_sub=255.0)
    single = _capture(**kw).arrays["lightfield"][0, 0]
    node = _capture(**kw, mode="multi-shot")
    multi = node.arrays["lightfield"][0, 0]
    geo = render(scenes.get("patches"), Rig().camera("camera", focal_length_px=56.0, resolution=(48, 64)))
    near = ndimage.binary_erosion(geo.primitive == 1, iterations=1)
    assert (single[near] >= 0.999).mean() > 0.9
    assert (node.arrays["pilot_flash"][...][near] >= 0.999).mean() > 0.9      # the pilot saturates too
    assert (multi[near] >= 0.999).mean() == 0.0
    assert np.all(node.arrays["pilot_flash"][...] >= node.arrays["pilot_noflash"][...] - 1e-4)
    # the colour-view depth after joint bilateral upsampling: within 5 % on every patch interior
    depth = node.arrays["color_depth"][...]
    for k, z in enumerate((1, 2, 3, 4, 5, 6), start=1):
        inner = ndimage.binary_erosion(geo.primitive == k, iterations=1)
        assert np.median(depth[inner]) == pytest.approx(z, rel=0.05), z
