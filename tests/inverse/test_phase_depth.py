"""Depth from phase (Sect. 4.4.3): point sources and textured planes within 1 % of the depth range."""

import math

import numpy as np
import pytest

from stages import phase_depth as pd
from stages.contract import NodeView, run_plan
from stages.inverse_ops.phase import (distance_from_phase, epsilon_for_range, keep_at_max_modulus,
                                      unambiguous_range)
from tests.inverse._holograms import point_sources

L1, F, D_MAX = 0.5e-6, 20e-3, 2e-3
L2 = epsilon_for_range(L1, D_MAX) * L1          # Eq. 4.14: resolves F +- 2 mm
RANGE = 2 * D_MAX                               # the chosen depth range, 4 mm
PITCH, F_PX = 2e-6, 320.0


def _render(fields, n, res, **kw):
    node = NodeView.from_numpy({"field": fields}, dict(pitch=PITCH, wavelengths=[L1, L2], shape=[n, n], z=0.0,
                                                        amplitude="unit"))
    params = pd.Params(focus_distance=F, focal_length_px=F_PX, resolution=res, **kw)
    return run_plan(pd.STAGE, {"hologram": node}, params)


def _plane_sources(res, depth_of, rng, k):
    h, w = res
    t, s = np.mgrid[:h, :w]
    tx, ty = (s - (w - 1) / 2) / F_PX, -(t - (h - 1) / 2) / F_PX
    z = depth_of(tx)
    pts = np.stack([z * tx, z * ty, -z], -1).reshape(-1, 3)
    amp = np.sqrt(0.3 + 0.7 * rng.random(h * w))            # texture
    fields = []
    for _ in range(k):                                       # random-phase iterations
        ph = rng.random(h * w) * 2 * np.pi
        fields.append([point_sources((128, 128), pitch=PITCH, wavelength=lam, points=pts, amplitudes=amp,
                                     phases=ph, unit=True) for lam in (L1, L2)])
    return np.array(fields), z


def test_epsilon_and_unambiguous_range_agree():
    lo, hi = unambiguous_range((L1, L2), F)
    assert math.isclose(hi - F, D_MAX, rel_tol=1e-9) and math.isclose(F - lo, D_MAX, rel_tol=1e-9)
    eps = epsilon_for_range(L1, 0.05, lens=False)           # Eq. 4.11 without lens: r_max = 5 cm
    assert math.isclose(unambiguous_range((L1, eps * L1))[1], 0.05, rel_tol=1e-9)


def test_point_sources_recovered_within_one_percent_of_range():
    zs = np.array([18.5, 19.5, 20.5, 21.5]) * 1e-3
    s, t = np.array([10, 20, 30, 40]), np.array([12, 36, 20, 30])
    pts = np.stack([zs * (s - 23.5) / F_PX, -zs * (t - 23.5) / F_PX, -zs], 1)
    ph = np.random.default_rng(0).random(4) * 2 * np.pi
    fields = np.stack([point_sources((256, 256), pitch=PITCH, wavelength=lam, points=pts, phases=ph, unit=True)
                       for lam in (L1, L2)])[None]
    out = _render(fields, 256, (48, 48), depth_range=(18e-3, 22e-3))
    depth = out.arrays["depth"][...]
    for z, si, ti in zip(zs, s, t):
        assert abs(depth[ti, si] - z) < 0.01 * RANGE, (z, depth[ti, si])
    assert np.isinf(depth[0, 0]) and np.isinf(depth[47, 47])      # no source there: masked by opacity


def test_textured_fronto_parallel_plane():
    rng = np.random.default_rng(1)
    fields, z = _plane_sources((16, 16), lambda tx: np.full_like(tx, 20.8e-3), rng, 1)
    depth = _render(fields, 128, (16, 16), opacity_threshold=0.0).arrays["depth"][...]
    err = np.abs(depth - z)[2:-2, 2:-2]
    assert err.max() < 0.01 * RANGE


def test_tilted_textured_plane_iterations_keep_the_max_modulus_estimate():
    rng = np.random.default_rng(2)
    fields, z = _plane_sources((16, 16), lambda tx: 20e-3 / (1 - 0.5 * tx), rng, 5)   # Z = Z0 + X / 2
    errs = {}
    for k in (1, 5):
        depth = _render(fields[:k], 128, (16, 16), opacity_threshold=0.0).arrays["depth"][...]
        errs[k] = np.abs(depth - z)[2:-2, 2:-2]
    assert errs[5].max() < 0.01 * RANGE
    assert errs[5].mean() < errs[1].mean()


def test_estimate_at_max_modulus_lies_between_two_interfering_sources():
    # Eq. 4.15 with random phases: at max |U_1| the distance lies in [r1, r2] (thesis's argument)
    rng = np.random.default_rng(3)
    r1, r2, a1, a2 = 19.2e-3, 20.9e-3, 1.0, 0.6
    k1, k2 = 2 * np.pi / L1, 2 * np.pi / L2
    phi1, phi2 = rng.random((2, 200, 50)) * 2 * np.pi        # 200 iterations x 50 pixels
    u1 = a1 * np.exp(1j * (k1 * (r1 - F) + phi1)) + a2 * np.exp(1j * (k1 * (r2 - F) + phi2))
    u2 = a1 * np.exp(1j * (k2 * (r1 - F) + phi1)) + a2 * np.exp(1j * (k2 * (r2 - F) + phi2))
    r = distance_from_phase(u1, u2, wavelengths=(L1, L2), focal_length=F)
    best, _ = keep_at_max_modulus(r, np.abs(u1))
    assert np.all((best > r1 - 1e-6) & (best < r2 + 1e-6))
    assert np.mean((r < r1 - 1e-4) | (r > r2 + 1e-4)) > 0.05    # single draws do fall outside


def test_unresolvable_depth_range_says_which_epsilon_works():
    fields = np.zeros((1, 2, 64, 64), np.complex64)
    with pytest.raises(ValueError, match=r"cannot be resolved.*epsilon = 0\.99") as err:
        _render(fields, 64, (16, 16), depth_range=(15e-3, 25e-3))
    assert "[18, 22] mm" in str(err.value)


def test_equal_wavelengths_are_refused():
    node = NodeView.from_numpy({"field": np.zeros((1, 2, 64, 64), np.complex64)},
                               dict(pitch=PITCH, wavelengths=[L1, L1], shape=[64, 64], z=0.0))
    with pytest.raises(ValueError, match="two different wavelengths"):
        pd.plan({"hologram": node}, pd.Params(focus_distance=F, focal_length_px=F_PX, resolution=(16, 16),
                                              depth_range=(19e-3, 21e-3)))
