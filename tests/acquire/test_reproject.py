"""Mesh reprojection (Sect. 7.4.2): round trips and planes rendered into another view exactly."""

import numpy as np
import pytest

from stages.acquire.calibration import Calibration, DeviceCalibration, default_calibration, pinhole
from stages.acquire.reproject import (backproject, pixel_rays, project, rasterize_depth, ray_lengths,
                                      reproject_depth, scaled_intrinsics, transform)


def test_backproject_project_round_trip_with_distortion():
    K = pinhole(100.0, (30, 40))
    dist = np.array([-0.12, 0.03, 0.001, -0.002, 0.0])
    depth = np.random.default_rng(0).uniform(1, 3, (30, 40)).astype(np.float32)
    u, v, z = project(backproject(depth, K, dist), K, dist)
    t, s = np.mgrid[0:30, 0:40]
    np.testing.assert_allclose(u, s, atol=2e-3)
    np.testing.assert_allclose(v, t, atol=2e-3)
    np.testing.assert_allclose(z, depth, rtol=1e-6)


def test_ray_lengths():
    K = pinhole(50.0, (5, 7))
    xy = pixel_rays(K, None, (5, 7))
    np.testing.assert_allclose(ray_lengths(K, None, (5, 7)), np.sqrt(1 + (xy**2).sum(-1)), rtol=1e-6)


def _tilted_plane_depth(K, shape, n, c):
    """Depth along the axis of the plane n . X = c seen by a camera at the origin."""
    xy = pixel_rays(K, None, shape)
    return c / (n[0] * xy[..., 0] + n[1] * xy[..., 1] + n[2])


def test_tilted_plane_reprojected_exactly():
    # perspective-correct interpolation is exact on a plane: compare with the analytic plane depth
    calib = default_calibration()
    tof, flash = calib["tof"], calib["flash"]
    n = np.array([0.2, -0.1, 1.0])
    n /= np.linalg.norm(n)
    c = 2.0
    depth = _tilted_plane_depth(tof.K, tof.resolution, n, c)
    out = reproject_depth(depth, calib, source="tof", target="flash", out_shape=(192, 256))
    # plane in the flash frame: X_f = X_t + dt (R = I): n . X_f = c + n . dt
    R, t = calib.relative("tof", "flash")
    np.testing.assert_allclose(R, np.eye(3), atol=1e-12)
    K, shape = scaled_intrinsics(flash, (192, 256))
    expect = _tilted_plane_depth(K, shape, n, c + n @ t)
    cover = np.isfinite(out)
    assert cover.mean() > 0.85
    np.testing.assert_allclose(out[cover], expect[cover], rtol=1e-5)


def test_zbuffer_keeps_the_nearest_surface():
    K = pinhole(60.0, (40, 40))
    dev = DeviceCalibration(K, np.zeros(5), np.eye(3), np.zeros(3), (40, 40))
    side = DeviceCalibration(K, np.zeros(5), np.eye(3), np.array([-0.3, 0.0, 0.0]), (40, 40))
    calib = Calibration(color=dev, tof=dev, flash=side)
    depth = np.full((40, 40), 4.0, np.float32)
    depth[15:25, 15:25] = 1.0
    out = reproject_depth(depth, calib, source="tof", target="flash")
    # the near square shifts by f * 0.3 / 1 = 18 px, the far wall by 4.5 px; inside the square's
    # footprint the near depth wins over the far wall that also projects there
    sq = out[17:23, 17 - 18 + 2:23 - 18 - 2]
    assert np.all(sq <= 1.0 + 1e-5)
    assert out[5, 30] == pytest.approx(4.0, rel=1e-6)
    assert np.nanmin(out) >= 1.0 - 1e-6


def test_rasterize_empty_and_invalid_vertices():
    u = np.array([[0.0, 10.0], [0.0, 10.0]], np.float32)
    v = np.array([[0.0, 0.0], [10.0, 10.0]], np.float32)
    z = np.array([[2.0, 2.0], [2.0, np.nan]], np.float32)
    out = rasterize_depth(u, v, z, (12, 12))
    assert out[2, 2] == pytest.approx(2.0) and np.isinf(out[9, 9])
    with pytest.raises(ValueError, match="equal 2-D"):
        rasterize_depth(u, v, z[:1], (12, 12))


def test_scaled_intrinsics_keep_field_of_view():
    dev = default_calibration()["flash"]
    K, shape = scaled_intrinsics(dev, (384, 512))
    assert shape == (384, 512)
    # the edge pixel's ray angle is unchanged: (w - 1 - cx + 0.5) / f, i.e. the image border maps to itself
    assert (511.5 - K[0, 2]) / K[0, 0] == pytest.approx((1023.5 - dev.K[0, 2]) / dev.K[0, 0])
    with pytest.raises(ValueError, match="out_shape"):
        scaled_intrinsics(dev, (0, 10))


def test_transform():
    p = np.array([[1.0, 2.0, 3.0]], np.float32)
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], float)
    np.testing.assert_allclose(transform(p, R, [1, 0, 0]), [[-1.0, 1.0, 3.0]])
