"""Calibration on exactly rendered checkerboards (Sect. 7.3.2): recovered vs known intrinsics.

Renders, with the simulator's known geometry (``default_calibration()``), ten
board poses seen by the colour camera and the ToF camera, and ten colour-split
images (printed blue board, projected red/white board) seen by the colour
camera; calibrates all three devices with OpenCV and prints the focal-length
errors, the reprojection RMS and the extrinsics errors against the truth.
Targets (issue 5): focal length within 0.5 %, reprojection RMS < 0.3 px.

    python tests/benchmarks/bench_calibration.py [--supersample 3]
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from stages.acquire.calibration import (board_points, calibrate_camera, calibrate_projector, calibrate_stereo,
                                        default_calibration)
from stages.acquire.checkerboard import render_checkerboard, render_split_checkerboard

PATTERN, SQUARE = (9, 6), 0.04
#: (rotation vector, distance) of the board in the colour camera's frame.
POSES = [((0.35, 0.0, 0.0), 0.55), ((-0.3, 0.25, 0.1), 0.6), ((0.0, 0.4, -0.1), 0.65),
         ((0.25, -0.35, 0.05), 0.55), ((-0.25, -0.2, 0.2), 0.7), ((0.1, 0.3, -0.2), 0.5),
         ((-0.45, 0.0, -0.15), 0.6), ((0.0, -0.5, 0.1), 0.6), ((0.4, 0.35, 0.0), 0.65), ((-0.2, -0.35, -0.15), 0.6)]
PROJECTED, PROJECTED_PX = (8, 5), 100.0


def board_pose(rvec, distance, offset=(0.0, 0.0)):
    """Board pose (R, t), X_cam = R X_board + t, with the board centre at (offset, distance)."""
    R = cv2.Rodrigues(np.array(rvec, float))[0]
    centre = np.array([(PATTERN[0] - 1) * SQUARE / 2, (PATTERN[1] - 1) * SQUARE / 2, 0.0])
    return R, np.array([offset[0], offset[1], distance]) - R @ centre


def in_device(calib, name, R, t):
    """The board pose expressed in device ``name``'s frame."""
    d = calib[name]
    return d.R @ R, d.R @ t + d.t


def main(supersample=3):
    truth = default_calibration()
    t0 = time.perf_counter()
    poses = [board_pose(r, z, (0.02, -0.05)) for r, z in POSES]
    color_imgs = [render_checkerboard(truth.color.K, R, t, truth.color.resolution, pattern_size=PATTERN,
                                      square_size=SQUARE, supersample=supersample) for R, t in poses]
    tof_imgs = [render_checkerboard(truth.tof.K, *in_device(truth, "tof", R, t), truth.tof.resolution,
                                    pattern_size=PATTERN, square_size=SQUARE, supersample=supersample)
                for R, t in poses]
    proj_rel = truth.flash  # colour camera is the reference: R, t are relative to it
    split_poses = [board_pose(r, z + 0.1, (0.0, -0.05)) for r, z in POSES]
    split_imgs = [render_split_checkerboard(truth.color.K, R, t, truth.color.resolution, proj_rel,
                                            pattern_size=PATTERN, square_size=SQUARE, supersample=supersample,
                                            projector_pattern_size=PROJECTED, projector_square_px=PROJECTED_PX)
                  for R, t in split_poses]
    t_render = time.perf_counter() - t0

    t0 = time.perf_counter()
    color, _, cc = calibrate_camera(color_imgs, pattern_size=PATTERN, square_size=SQUARE)
    tof, _, tc = calibrate_camera(tof_imgs, pattern_size=PATTERN, square_size=SQUARE)
    obj = board_points(PATTERN, SQUARE)
    R_ct, t_ct, rms_stereo = calibrate_stereo([obj] * len(cc), cc, tc, color, tof)
    flash = calibrate_projector(split_imgs, color, pattern_size=PATTERN, square_size=SQUARE,
                                projector_pattern_size=PROJECTED, projector_square_px=PROJECTED_PX)
    t_cal = time.perf_counter() - t0

    print(f"rendered {3 * len(POSES)} images in {t_render:.1f} s (supersample {supersample}); "
          f"calibrated in {t_cal:.2f} s")
    print(f"{'device':7s} {'fx true':>9s} {'fx est':>9s} {'err %':>7s} {'fy err %':>8s} {'cx err px':>9s} "
          f"{'cy err px':>9s} {'RMS px':>7s} {'pose err':>18s}")
    worst_f, worst_rms = 0.0, 0.0
    for name, est, R_est, t_est in (("color", color, np.eye(3), np.zeros(3)), ("tof", tof, R_ct, t_ct),
                                    ("flash", flash, flash.R, flash.t)):
        tr = truth[name]
        ef = 100 * (est.K[0, 0] / tr.K[0, 0] - 1)
        efy = 100 * (est.K[1, 1] / tr.K[1, 1] - 1)
        ang = np.degrees(np.linalg.norm(cv2.Rodrigues(R_est @ tr.R.T)[0]))
        dt = 1000 * np.linalg.norm(t_est - tr.t)
        worst_f = max(worst_f, abs(ef), abs(efy))
        worst_rms = max(worst_rms, est.rms)
        print(f"{name:7s} {tr.K[0, 0]:9.2f} {est.K[0, 0]:9.2f} {ef:7.3f} {efy:8.3f} {est.K[0, 2] - tr.K[0, 2]:9.3f} "
              f"{est.K[1, 2] - tr.K[1, 2]:9.3f} {est.rms:7.3f}   {ang:5.3f} deg {dt:5.2f} mm")
    print(f"ToF-colour stereo RMS {rms_stereo:.3f} px")
    print(f"worst focal length error {worst_f:.3f} % (target 0.5 %), worst reprojection RMS "
          f"{worst_rms:.3f} px (target 0.3 px): {'PASS' if worst_f < 0.5 and worst_rms < 0.3 else 'FAIL'}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--supersample", type=int, default=3)
    main(ap.parse_args().supersample)
