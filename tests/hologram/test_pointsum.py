"""Exact point-source kernel: numba float32 with the accurate phase split vs numpy float64."""

import numpy as np
import pytest

from stages.holo.pointsum import point_sum, point_sum_reference


def _sources(n, rng, z=(0.05, 0.1)):
    pos = np.c_[rng.uniform(-2e-4, 2e-4, n), rng.uniform(-2e-4, 2e-4, n), -rng.uniform(*z, n)]
    return pos, rng.uniform(0.5, 1, (n, 3)), rng.uniform(0, 2 * np.pi, n)


def rel_rms(a, b):
    return float(np.sqrt(np.mean(np.abs(a - b) ** 2) / np.mean(np.abs(b) ** 2)))


def test_numba_kernel_matches_float64_reference_at_visible_wavelengths():
    # Sources 5-10 cm away at 633/532/450 nm: k r ~ 1e6 rad. Tolerance 1e-4 relative RMS
    # (DEPENDENCIES.md: the accurate split keeps ~6e-5; naive float32 k*r is ~5 % off).
    rng = np.random.default_rng(0)
    pos, amp, ph = _sources(60, rng)
    kw = dict(origin=(-32 * 4e-6, -32 * 4e-6), pitch=4e-6, positions=pos, amplitudes=amp, phases=ph,
              wavelengths=(633e-9, 532e-9, 450e-9))
    got = point_sum((64, 64), **kw)
    ref = point_sum_reference((64, 64), **kw)
    assert got.dtype == np.complex64 and got.shape == (3, 64, 64)
    assert rel_rms(got, ref) < 1e-4


def test_naive_float32_phase_would_fail_the_same_tolerance():
    # The reason for the split: float32 k*r at 10 cm loses ~0.1 rad.
    k = 2 * np.pi / 532e-9
    r = np.linspace(0.1, 0.1 + 1e-4, 1000)
    naive = np.exp(1j * (np.float32(k) * r.astype(np.float32)).astype(np.float64))
    exact = np.exp(1j * k * r)
    assert rel_rms(naive, exact) > 1e-2


def test_single_source_is_a_spherical_wave():
    # Analytic truth: A e^{i(kr+phi)} / r with r to the source.
    pitch, lam = 5e-6, 500e-9
    src = np.array([[3e-5, -2e-5, -0.02]])
    got = point_sum((32, 48), origin=(-16 * pitch, -24 * pitch), pitch=pitch, positions=src,
                    amplitudes=[[2.0]], phases=[0.3], wavelengths=[lam])[0]
    y = (np.arange(32) - 16)[:, None] * pitch
    x = (np.arange(48) - 24)[None, :] * pitch
    r = np.sqrt((x - src[0, 0]) ** 2 + (y - src[0, 1]) ** 2 + src[0, 2] ** 2)
    want = 2.0 * np.exp(1j * (2 * np.pi / lam * r + 0.3)) / r
    assert rel_rms(got, want) < 1e-4


def test_footprints_and_blend_weights_restrict_each_source():
    rng = np.random.default_rng(1)
    pos, amp, ph = _sources(2, rng)
    wy = np.stack([np.linspace(0, 1, 16), np.ones(16)]).astype(np.float32)
    wx = np.stack([np.ones(16), np.linspace(1, 0, 16)]).astype(np.float32)
    kw = dict(origin=(0.0, 0.0), pitch=4e-6, positions=pos, amplitudes=amp[:, :1], phases=ph,
              wavelengths=[600e-9], footprints=[[0, 8, 0, 16], [4, 16, 2, 10]], tiles=[0, 1], weights=(wy, wx))
    got = point_sum((16, 16), **kw)[0]
    ref = point_sum_reference((16, 16), **kw)[0]
    assert rel_rms(got, ref) < 1e-4
    assert np.all(got[8:, :2] == 0) and np.all(got[8:, 10:] == 0)


def test_sources_behind_the_plane_are_refused():
    with pytest.raises(ValueError, match="positions"):
        point_sum((4, 4), origin=(0, 0), pitch=1e-6, positions=[[0, 0, 0.01]], amplitudes=[1.0], phases=[0.0],
                  wavelengths=[500e-9])
