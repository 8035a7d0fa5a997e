"""Calibration (Sect. 7.3.2): the data model, the stage, and recovery of known intrinsics from rendered boards."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from stages.acquire.calibration import (DEVICES, STAGE, Calibration, CalibrationError, DeviceCalibration, Params,
                                        board_points, calibrate_camera, calibrate_projector, default_calibration,
                                        device_at, find_corners, pinhole)
from stages.acquire.checkerboard import checker, render_checkerboard, render_split_checkerboard
from stages.contract import run_plan

SCHEMA = Path(__file__).resolve().parents[2] / "data_schema" / "params" / "calibration.schema.json"
PATTERN, SQUARE = (9, 6), 0.04


def _pose(rvec, distance, offset=(0.0, 0.0)):
    R = cv2.Rodrigues(np.array(rvec, float))[0]
    centre = np.array([(PATTERN[0] - 1) * SQUARE / 2, (PATTERN[1] - 1) * SQUARE / 2, 0.0])
    return R, np.array([offset[0], offset[1], distance]) - R @ centre


#: Board poses (rotation vector, distance in m): strong tilts make the focal length well determined.
POSES = [((0.6, 0.0, 0.0), 0.75), ((-0.5, 0.35, 0.1), 0.8), ((0.0, 0.6, -0.1), 0.8), ((0.4, -0.5, 0.05), 0.75),
         ((-0.4, -0.4, 0.2), 0.8)]


def test_arrays_round_trip_and_relative_poses():
    c = default_calibration()
    back = Calibration.from_arrays(c.to_arrays())
    for n in DEVICES:
        np.testing.assert_array_equal(back[n].K, c[n].K)
        np.testing.assert_array_equal(back[n].t, c[n].t)
        assert back[n].resolution == c[n].resolution
    R, t = c.relative("tof", "flash")
    p_tof = np.array([0.3, -0.2, 2.0])
    p_ref = c.tof.R.T @ (p_tof - c.tof.t)
    np.testing.assert_allclose(R @ p_tof + t, c.flash.R @ p_ref + c.flash.t)


def test_default_geometry_in_world_frame():
    # the simulator's rig: flash 10 cm above the colour camera, ToF 4 cm beside the flash, all looking along -z
    c = default_calibration()
    np.testing.assert_allclose(c.camera("flash")["position"], (0.0, 0.10, 0.0), atol=1e-12)
    np.testing.assert_allclose(c.camera("tof")["position"], (0.04, 0.10, 0.0), atol=1e-12)
    cam = c.camera("tof")
    np.testing.assert_allclose(np.subtract(cam["look_at"], cam["position"]), (0, 0, -1), atol=1e-12)
    np.testing.assert_allclose(cam["up"], (0, 1, 0), atol=1e-12)
    assert c.flash.resolution == (768, 1024) and c.tof.resolution == (144, 176)
    with pytest.raises(KeyError, match="unknown device"):
        c["projector"]


def test_stage_default_node_and_schema_defaults():
    node = run_plan(STAGE, {}, Params())
    calib = Calibration.from_arrays(node.arrays, node.attrs)
    np.testing.assert_array_equal(calib.flash.K, default_calibration().flash.K)
    assert node.attrs["devices"] == list(DEVICES)
    schema = json.loads(SCHEMA.read_text())
    props = schema["properties"]
    defaults = Params().__dict__
    assert set(props) == set(defaults)
    for k, v in defaults.items():
        assert props[k]["default"] == (list(v) if isinstance(v, tuple) else v), k
    assert props["square_size"]["x-unit"] == "m"
    with pytest.raises(ValueError, match="source"):
        Params(source="magic")


def test_checker_pattern_layout():
    # dark at the board's corner squares, light outside the board
    assert checker(-0.01, -0.01, PATTERN, SQUARE) == 1.0
    assert checker(0.01, -0.01, PATTERN, SQUARE) == 0.0
    assert checker(-1.0, -1.0, PATTERN, SQUARE) == 0.0
    assert board_points(PATTERN, SQUARE)[1].tolist() == pytest.approx([SQUARE, 0.0, 0.0])


@pytest.fixture(scope="module")
def board_images():
    K = pinhole(300.0, (240, 320))
    return [render_checkerboard(K, *_pose(r, z), (240, 320), pattern_size=PATTERN, square_size=SQUARE,
                                supersample=2) for r, z in POSES]


def test_camera_intrinsics_recovered_from_rendered_boards(board_images):
    # bench_calibration.py (full size, 10 views, distortion estimated): focal errors <= 0.5 %, RMS ~0.1 px.
    # Here 5 small views (320 x 240): measured 0.2-0.3 % with or without the distortion terms.
    dev, poses, _ = calibrate_camera(board_images, pattern_size=PATTERN, square_size=SQUARE, distortion=False)
    assert dev.K[0, 0] == pytest.approx(300.0, rel=0.005)
    assert dev.K[1, 1] == pytest.approx(300.0, rel=0.005)
    assert dev.rms < 0.3
    np.testing.assert_array_equal(dev.dist, 0.0)
    np.testing.assert_allclose(poses[0][1], _pose(*POSES[0])[1], atol=0.005)
    dev, _, _ = calibrate_camera(board_images, pattern_size=PATTERN, square_size=SQUARE)
    assert dev.K[0, 0] == pytest.approx(300.0, rel=0.005)
    assert dev.rms < 0.3


def test_projector_recovered_from_colour_split_images():
    cam = DeviceCalibration(pinhole(300.0, (240, 320)), np.zeros(5), np.eye(3), np.zeros(3), (240, 320))
    proj = device_at((0.0, 0.08, 0.0), 330.0, (240, 320))  # relative to the camera (reference)
    imgs = [render_split_checkerboard(cam.K, *_pose(r, z + 0.1, (0.0, -0.04)), (240, 320), proj,
                                      pattern_size=PATTERN, square_size=SQUARE, projector_pattern_size=(8, 5),
                                      projector_square_px=24.0, supersample=2) for r, z in POSES]
    est = calibrate_projector(imgs, cam, pattern_size=PATTERN, square_size=SQUARE, projector_pattern_size=(8, 5),
                              projector_square_px=24.0, projector_resolution=(240, 320))
    # measured 0.08 % (bench_calibration.py, full size: 0.13 %); 1 % allows for the small images
    assert est.K[0, 0] == pytest.approx(330.0, rel=0.01)
    assert est.rms < 0.3
    np.testing.assert_allclose(est.t, proj.t, atol=0.01)


def _first_board():
    return [render_checkerboard(pinhole(300.0, (240, 320)), *_pose(*POSES[0]), (240, 320), pattern_size=PATTERN,
                                square_size=SQUARE, supersample=1)]


def test_missing_board_is_a_clear_error():
    with pytest.raises(CalibrationError, match="image 1: no 9x6 checkerboard"):
        calibrate_camera([np.asarray(im) for im in _first_board()] + [np.full((240, 320), 0.5)] * 2,
                         pattern_size=PATTERN, square_size=SQUARE)
    with pytest.raises(CalibrationError, match="at least 3"):
        calibrate_camera([np.zeros((8, 8))], pattern_size=PATTERN)
    with pytest.raises(CalibrationError):
        find_corners(np.zeros((50, 50)), PATTERN)


def test_stage_calibrates_from_image_files(tmp_path, board_images):
    # colour and ToF views of the same board poses + colour-split views, written as 16-bit PNG, through the stage
    from stages.imageio import write_image

    color = DeviceCalibration(pinhole(300.0, (240, 320)), np.zeros(5), np.eye(3), np.zeros(3), (240, 320))
    tof = device_at((0.04, 0.10, 0.0), 190.0, (144, 176))
    proj = device_at((0.0, 0.08, 0.0), 330.0, (240, 320))
    for i, (r, z) in enumerate(POSES):
        R, t = _pose(r, z)
        write_image(tmp_path / f"color_{i}.png", np.repeat(board_images[i][..., None], 3, -1), bits=16)
        amp = render_checkerboard(tof.K, tof.R @ R, tof.R @ t + tof.t, tof.resolution, pattern_size=PATTERN,
                                  square_size=SQUARE, supersample=2)
        write_image(tmp_path / f"tof_{i}.png", np.repeat(amp[..., None], 3, -1), bits=16)
        split = render_split_checkerboard(color.K, *_pose(r, z + 0.1, (0.0, -0.04)), (240, 320), proj,
                                          pattern_size=PATTERN, square_size=SQUARE, projector_pattern_size=(8, 5),
                                          projector_square_px=24.0, supersample=2)
        write_image(tmp_path / f"split_{i}.png", np.clip(split, 0, 1), bits=16)
    params = Params(source="images", color_images=(str(tmp_path / "color_*.png"),),
                    tof_images=(str(tmp_path / "tof_*.png"),), split_images=(str(tmp_path / "split_*.png"),),
                    pattern_size=PATTERN, square_size=SQUARE, projector_pattern_size=(8, 5),
                    projector_square_px=24.0, projector_resolution=(240, 320))
    assert len(STAGE.sources(params)) == 3 * len(POSES)
    calib = Calibration.from_arrays(run_plan(STAGE, {}, params).arrays)
    assert calib.color.K[0, 0] == pytest.approx(300.0, rel=0.005)
    # the ToF sees the board only ~80 px wide in these 5 views: measured 1.3 % (10 larger views: 0.35 %)
    assert calib.tof.K[0, 0] == pytest.approx(190.0, rel=0.02)
    assert calib.flash.K[0, 0] == pytest.approx(330.0, rel=0.01)
    np.testing.assert_allclose(calib.tof.t, tof.t, atol=0.02)  # z follows the 1.3 % focal error: 11 mm
    np.testing.assert_allclose(calib.flash.t, proj.t, atol=0.01)
    assert np.all(calib.to_arrays()["rms"] < 0.3)
    with pytest.raises(ValueError, match="no image matches"):
        STAGE.sources(Params(source="images", color_images=(str(tmp_path / "nothing_*.png"),)))
