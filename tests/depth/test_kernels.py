"""Shears, grey conversion, hole filling, claims and disparity -> depth."""

import math

import numpy as np
import pytest

from stages.depth.conversion import depth_to_disparity, disparity_to_depth, focal_length_from_fov
from stages.depth.epi import shear_volume
from stages.depth.grey import principal_axis, to_grey
from stages.depth.occlusion import claim_rays, fill_holes, no_claims
from tests.depth.synthetic import plane_lf


def test_shear_at_true_disparity_aligns_views():
    # Integer disparity: the shear is exact, every plane constant away from the border.
    lf, _ = plane_lf(1.0)
    grey = to_grey(lf, principal_axis(lf[2, 2]))
    sheared = shear_volume(grey, 1.0)[:, :, 4:-4, 4:-4]
    assert np.abs(sheared - sheared[2, 2]).max() < 1e-6
    # Sub-pixel disparity: cubic interpolation of the band-limited texture, 1 % of its range.
    lf, _ = plane_lf(0.37)
    grey = to_grey(lf, principal_axis(lf[2, 2]))
    sheared = shear_volume(grey, 0.37)[:, :, 4:-4, 4:-4]
    assert np.abs(sheared - sheared[2, 2]).max() < 0.01 * np.ptp(grey)


def test_sample_plane_matches_reference_shear():
    rng = np.random.default_rng(0)
    grey = rng.random((3, 3, 20, 20)).astype(np.float32)
    ref = shear_volume(grey, -0.8)
    from stages.depth.sweep import _sample, _taps
    x = np.empty(9)
    toff, twts = _taps(-0.8, 1.0, 3)
    soff, swts = _taps(-0.8, 1.0, 3)
    _sample(grey, 10, 9, toff, twts, soff, swts, x)
    np.testing.assert_allclose(x, ref[:, :, 10, 9].ravel(), rtol=1e-5)


def test_principal_axis_finds_the_colour_direction():
    rng = np.random.default_rng(1)
    direction = np.array([0.2, 0.9, 0.4]) / np.linalg.norm([0.2, 0.9, 0.4])
    img = 0.3 + rng.normal(size=(40, 40, 1)) * direction + 0.001 * rng.normal(size=(40, 40, 3))
    axis = principal_axis(img)
    assert abs(axis @ direction) == pytest.approx(1.0, abs=1e-4)
    assert axis.sum() > 0
    np.testing.assert_allclose(principal_axis(np.ones((4, 4, 3))), np.full(3, 1 / math.sqrt(3)))


def test_fill_holes_keeps_visible_and_reproduces_a_constant_plane():
    x = np.full(25, 0.4)
    vis = np.ones(25, bool)
    vis[[0, 6, 7, 12, 24]] = False
    x[~vis] = 9.0
    out = np.empty(25)
    work = (np.empty(25, bool), np.empty(25, bool))
    assert fill_holes(x, vis, 5, 5, out, *work)
    np.testing.assert_allclose(out, 0.4)
    # A linear ramp filled at one interior hole: the symmetric Gauss gives the exact value.
    ramp = np.add.outer(np.arange(5.0), 2 * np.arange(5.0)).ravel()
    vis = np.ones(25, bool)
    vis[12] = False
    fill_holes(ramp, vis, 5, 5, out, *work)
    assert out[12] == pytest.approx(ramp[12])
    assert not fill_holes(ramp, np.zeros(25, bool), 5, 5, out, *work)


def _fill_pass_by_pass(x, visible, nv, nu):
    """Reference: the 3x3 Gauss fill of Sect. 6.3.1, one pass over all holes at a time."""
    known = visible.reshape(nv, nu).copy()
    out = np.where(known, x.reshape(nv, nu), 0.0)
    while not known.all():
        prev = known.copy()
        for v in range(nv):
            for u in range(nu):
                if prev[v, u]:
                    continue
                acc = wsum = 0.0
                for dv in (-1, 0, 1):
                    for du in (-1, 0, 1):
                        vv, uu = v + dv, u + du
                        if 0 <= vv < nv and 0 <= uu < nu and prev[vv, uu]:
                            w = (2.0 - abs(dv)) * (2.0 - abs(du))
                            acc += w * out[vv, uu]
                            wsum += w
                if wsum > 0:
                    out[v, u] = acc / wsum
                    known[v, u] = True
    return out.ravel()


def test_fill_holes_equals_pass_by_pass_filling():
    # The kernel reproduces a plain pass-by-pass reference fill exactly, large holes included.
    rng = np.random.default_rng(7)
    nv, nu = 6, 7
    work = (np.empty(nv * nu, bool), np.empty(nv * nu, bool))
    out = np.empty(nv * nu)
    for trial in range(30):
        x = rng.random(nv * nu)
        vis = rng.random(nv * nu) < rng.uniform(0.05, 0.9)
        if trial % 3 == 0:
            vis = np.zeros((nv, nu), bool)
            vis[:, :rng.integers(1, nu)] = True  # a block of views lost to one side
            vis = vis.ravel()
        if not vis.any():
            continue
        assert fill_holes(x, vis, nv, nu, out, *work)
        np.testing.assert_array_equal(out, _fill_pass_by_pass(x, vis, nv, nu))


def test_claims_cover_the_rays_of_a_point():
    claims = no_claims((3, 3, 10, 10))
    disp = np.full((10, 10), np.nan)
    disp[5, 5] = 1.0
    claim_rays(claims, 0, 0, disp, 0, 0, 1.0, 1.0, 10, 10)
    # Seen in view (v, u) at (5 + (1 - v), 5 + (1 - u)).
    for v in range(3):
        for u in range(3):
            assert claims[v, u, 6 - v, 6 - u] == 1.0
    assert np.isfinite(claims).sum() == 9


def test_disparity_to_depth_is_eq_6_3_without_focus_shift():
    # Eq. 6.3: z_R = du / ((d/N) tan(theta/2) 2) for unshifted sensors.
    n, fov, du = 512, math.radians(40), 0.01
    d = np.array([0.5, 1.0, 3.0])
    z = disparity_to_depth(d, baseline=du, focal_length_px=focal_length_from_fov(n, fov))
    np.testing.assert_allclose(z, du / ((d / n) * math.tan(fov / 2) * 2), rtol=1e-6)


def test_disparity_depth_round_trip_with_focus_shift():
    kw = dict(baseline=0.03, focal_length_px=142.0, focus_distance=2.2)
    z = np.array([1.2, 2.2, 4.0, 50.0], np.float32)
    d = depth_to_disparity(z, **kw)
    assert d[1] == pytest.approx(0.0, abs=1e-6) and d[0] > 0 > d[2]
    np.testing.assert_allclose(disparity_to_depth(d, **kw), z, rtol=1e-5)
    assert disparity_to_depth(np.array([-10.0]), **kw)[0] == np.inf


@pytest.mark.parametrize("kw,name", [(dict(baseline=0.0, focal_length_px=1.0), "baseline"),
                                     (dict(baseline=1.0, focal_length_px=-1.0), "focal_length_px"),
                                     (dict(baseline=1.0, focal_length_px=1.0, focus_distance=0.0), "focus_distance")])
def test_disparity_to_depth_bad_parameters(kw, name):
    with pytest.raises(ValueError, match=name):
        disparity_to_depth(np.zeros(2), **kw)


@pytest.mark.parametrize("fmc,apod,gain", [(True, "none", 1.0), (True, "hann", 2.5), (False, "none", 0.0)])
def test_row_sweep_equals_plane_sweep(fmc, apod, gain):
    # The separable row kernel and the per-plane kernel evaluate the same criterion.
    from stages.depth.criteria import apodization_window, lowest_ring
    from stages.depth.sweep import sweep, sweep_unmasked
    rng = np.random.default_rng(2)
    grey = rng.random((3, 4, 30, 30)).astype(np.float32)
    ds = np.array([1.3, 0.2, -0.7])
    crit = (1.0, 1.5, apodization_window(3, apod), apodization_window(4, apod), gain, 1 / lowest_ring((3, 4)), fmc)
    a, va = np.empty((3, 10, 12), np.float32), np.empty((3, 10, 12), np.float32)
    b, vb = np.empty_like(a), np.empty_like(a)
    sweep_unmasked(grey, 0, 0, 10, 9, ds, *crit, a, va)
    claims = no_claims((3, 4, 30, 30))
    sweep(grey, 0, 0, 10, 9, ds, *crit, claims, 0, 0, 30, 30, 0.1, 1.0, False, 0.1,
          np.empty((1, 1, 1), np.float32), False, np.ones((3, 10, 12), bool), b, vb,
          np.empty((1, 1, 1, 1), np.float32), False)
    np.testing.assert_allclose(a, b, rtol=2e-4, atol=1e-9)
    np.testing.assert_allclose(va, vb, rtol=2e-4, atol=1e-9)


def test_claim_within_reach_removes_a_sample():
    # A claimed ray one pixel beside an integer sample position is inside the cubic footprint's reach
    # (reach = 1 px) and removes the sample; with reach 0 only the ray the sample sits on counts.
    from stages.depth.criteria import apodization_window, lowest_ring
    from stages.depth.sweep import sweep
    rng = np.random.default_rng(5)
    grey = rng.random((3, 3, 20, 20)).astype(np.float32)
    ds = np.array([0.0])
    crit = (1.0, 1.0, apodization_window(3, "none"), apodization_window(3, "none"), 0.0, 1 / lowest_ring((3, 3)), False)
    outs = {}
    for reach in (0.0, 1.0):
        claims = no_claims((3, 3, 20, 20))
        claims[0, 0, 10, 11] = 5.0  # view (0, 0), one column right of centre pixel (10, 10)
        out, var = np.empty((1, 1, 1), np.float32), np.empty((1, 1, 1), np.float32)
        sweep(grey, 0, 0, 10, 10, ds, *crit, claims, 0, 0, 20, 20, 0.1, reach, True, 0.1,
              np.empty((1, 1, 1), np.float32), False, np.ones((1, 1, 1), bool), out, var,
              np.empty((1, 1, 1, 1), np.float32), False)
        outs[reach] = float(out[0, 0, 0])
    plane = grey[:, :, 10, 10].astype(np.float64)
    np.testing.assert_allclose(outs[0.0], plane.var(), rtol=1e-5)  # nothing removed
    np.testing.assert_allclose(outs[1.0], np.delete(plane.ravel(), 0).var(), rtol=1e-5)  # view (0, 0) left out


def test_nearest_first_claims_skip_a_candidate_a_nearer_point_occludes():
    from stages.depth.occlusion import claim_nearest_first
    # 3x3 views, 12x12 pixels. Near point p at (5, 5), d = 1; q at (5, 7), d = -1: in view (1, 0) q is
    # seen at column 7 - 1 = 6 and p at 5 + 1 = 6, the same ray, so p occludes q there. r at (2, 2),
    # d = -1, shares no ray with p. Nearest first: p claims, q is refused, r claims; the array order
    # of the candidates does not matter.
    disp = np.full((12, 12), np.nan)
    disp[5, 5], disp[5, 7], disp[2, 2] = 1.0, -1.0, -1.0
    for flip in (False, True):
        claims = no_claims((3, 3, 12, 12))
        d = disp[::-1, ::-1].copy() if flip else disp
        acc = claim_nearest_first(claims, 0, 0, d, 0, 0, 1.0, 1.0, 12, 12, 0.1, 0.0)
        acc = acc[::-1, ::-1] if flip else acc
        assert acc[5, 5] and acc[2, 2] and not acc[5, 7]
        assert acc.sum() == 3 - 1
    # A point that only touches its own level (claim within the tolerance) is not refused.
    claims = no_claims((3, 3, 12, 12))
    disp2 = np.full((12, 12), np.nan)
    disp2[5, 5], disp2[5, 7] = 1.0, 1.05
    acc = claim_nearest_first(claims, 0, 0, disp2, 0, 0, 1.0, 1.0, 12, 12, 0.1, 1.0)
    assert acc[5, 5] and acc[5, 7]
    # The refused point claimed nothing: its rays stay with their owners (or unclaimed).
    claims = no_claims((3, 3, 12, 12))
    claim_nearest_first(claims, 0, 0, disp, 0, 0, 1.0, 1.0, 12, 12, 0.1, 0.0)
    assert claims[1, 1, 5, 7] == -np.inf and claims[1, 0, 5, 6] == 1.0
