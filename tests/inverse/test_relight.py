"""Relighting from a depth buffer (Sect. 5.3.1): normals against analytic surfaces, lighting."""

import numpy as np
import pytest

from stages import relight
from stages.contract import NodeView, run_plan
from stages.inverse_ops.normals import back_project, estimate_normals, shade

F_PX, RES = 100.0, (40, 40)


def _angle_deg(a, b):
    cos = np.clip(np.einsum("...i,...i->...", a, b) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1), -1, 1)
    return np.degrees(np.arccos(cos))


def _tilted_plane_depth(a, b, z0):
    """Depth buffer of the plane z = -z0 + a x + b y seen by the camera at the origin."""
    t, s = np.mgrid[:RES[0], :RES[1]]
    tx, ty = (s - (RES[1] - 1) / 2) / F_PX, -(t - (RES[0] - 1) / 2) / F_PX
    return z0 / (1 + a * tx + b * ty)                  # -Z = -z0 + a Z tx + b Z ty


@pytest.mark.parametrize("method", ["cross", "plane5", "plane9", "plane13"])
def test_tilted_plane_normals_are_exact(method):
    a, b = 0.3, -0.2
    pts = back_project(_tilted_plane_depth(a, b, 1.0), focal_length_px=F_PX)
    n = estimate_normals(pts, method)
    truth = np.array([-a, -b, 1.0])                    # gradient of z - a x - b y, facing +z (the camera)
    assert _angle_deg(n, truth).max() < 1e-4           # degrees


def test_sphere_normals_within_a_degree():
    r, zc, f_px = 0.5, 2.0, 400.0               # the cap in view tilts up to ~12 deg; 0.6 deg per pixel
    t, s = np.mgrid[:RES[0], :RES[1]]
    d = np.stack([(s - 19.5) / f_px, -(t - 19.5) / f_px, -np.ones(RES)], -1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    c = np.array([0, 0, -zc])
    bq = np.einsum("...i,i->...", d, c)
    disc = bq ** 2 - (c @ c - r * r)
    dist = bq - np.sqrt(np.where(disc > 0, disc, np.nan))
    depth = np.where(disc > 0, -dist * d[..., 2], np.inf)
    pts = back_project(depth, focal_length_px=f_px)
    truth = (pts - c) / r
    inner = (slice(2, -2), slice(2, -2))
    for method, tol in (("cross", 1.0), ("plane13", 0.5)):      # one-sided vs centred differences
        n = estimate_normals(pts, method)
        assert np.max(_angle_deg(n, truth)[inner]) < tol, method


def test_plane_fit_beats_cross_product_on_noisy_depth():
    rng = np.random.default_rng(0)
    depth = _tilted_plane_depth(0.2, 0.1, 1.0) * (1 + 2e-4 * rng.standard_normal(RES))
    pts = back_project(depth, focal_length_px=F_PX)
    truth = np.array([-0.2, -0.1, 1.0])
    err = {m: np.nanmean(_angle_deg(estimate_normals(pts, m), truth)[2:-2, 2:-2]) for m in ("cross", "plane13")}
    assert err["plane13"] < 0.6 * err["cross"], err


def test_lambert_point_and_directional_lights():
    pts = back_project(np.full((4, 4), 1.0), focal_length_px=F_PX)
    n = estimate_normals(pts, "plane9")
    albedo = np.full((4, 4, 3), 0.5)
    lit = shade(albedo, pts, n, camera=(0, 0, 0), ambient=(0.1, 0.1, 0.1),
                lights=[{"type": "directional", "direction": (0, 0, -1), "color": (1, 0.5, 0)}])
    np.testing.assert_allclose(lit[0, 0], 0.5 * (0.1 + np.array([1, 0.5, 0])), atol=1e-6)
    behind = shade(albedo, pts, n, camera=(0, 0, 0), lights=[{"type": "directional", "direction": (0, 0, 1)}])
    np.testing.assert_allclose(behind, 0.05, atol=1e-6)          # ambient only
    p = pts[2, 2]
    light = p + np.array([1.0, 0, 1.0])                          # 45 deg off the normal
    side = shade(albedo, pts, n, camera=(0, 0, 0), ambient=(0, 0, 0), lights=[{"type": "point", "position": light}])
    np.testing.assert_allclose(side[2, 2], 0.5 * np.cos(np.pi / 4), atol=1e-6)


def test_stage_on_a_view_node():
    depth = _tilted_plane_depth(0.0, 0.0, 0.02)
    depth[:5] = np.inf
    view = NodeView.from_numpy({"image": np.full(RES + (3,), 0.8, np.float32), "depth": depth.astype(np.float32)},
                               {"focal_length_px": F_PX, "position": [0.0, 0.0], "look_at": [0.0, 0.0],
                                "focus_distance": 0.02})
    params = relight.Params(ambient=(0, 0, 0), lights=[{"type": "directional", "direction": [0, 0, -1]}])
    out = run_plan(relight.STAGE, {"view": view}, params)
    img = out.arrays["image"][...]
    assert np.all(img[:5] == 0) and np.allclose(img[10:], 0.8, atol=1e-5)
    assert np.allclose(out.arrays["normal"][...][10:30, 10:30], [0, 0, 1], atol=1e-5)


def test_bad_light_is_explained():
    with pytest.raises(ValueError, match="type: point, position"):
        relight.Params(lights=[{"type": "spot", "position": [0, 0, 0]}])
