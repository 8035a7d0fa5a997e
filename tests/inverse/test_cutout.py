"""Cut-out (Sect. 6.4): transmission profile, stage plumbing, ringing of hard edges."""

import numpy as np
import pytest

from stages import cutout
from stages.contract import NodeView, run_plan
from stages.inverse_ops.views import lightfield_views
from tests.inverse._holograms import point_sources


def test_edge_profile_is_zero_inside_and_a_raised_cosine_outside():
    x = np.array([0.0, 1.0, 2.0, 2.5, 3.0, 3.5])
    np.testing.assert_allclose(cutout.edge_profile(x, 0.0, 2.0, 1.0), [1, 1, 1, 0.5, 0, 0], atol=1e-12)
    np.testing.assert_array_equal(cutout.edge_profile(x, 0.0, 2.0, 0.0), [1, 1, 0, 0, 0, 0])


def test_stage_multiplies_every_set_and_channel_and_reports_kept_fraction():
    rng = np.random.default_rng(0)
    field = (rng.standard_normal((2, 3, 64, 64)) + 1j * rng.standard_normal((2, 3, 64, 64))).astype(np.complex64)
    node = NodeView.from_numpy({"field": field}, {"pitch": 1e-6, "wavelengths": [1e-6] * 3, "shape": [64, 64]})
    params = cutout.Params(regions=[[-16e-6, 16e-6, -16e-6, 16e-6]], rows_per_tile=16)
    out = run_plan(cutout.STAGE, {"hologram": node}, params)
    got = out.arrays["field"][...]
    assert np.all(got[:, :, 16:48, 16:48] == 0)       # samples at -16..15 um are cut
    np.testing.assert_array_equal(got[:, :, :16], field[:, :, :16])
    assert abs(out.attrs["kept_fraction"] - 0.75) < 1e-6


def test_region_outside_the_hologram_is_refused():
    node = NodeView.from_numpy({"field": np.zeros((1, 1, 8, 8), np.complex64)}, {"pitch": 1e-6})
    with pytest.raises(ValueError, match="outside the hologram"):
        cutout.plan({"hologram": node}, cutout.Params(regions=[[1e-3, 2e-3, 0, 1e-6]]))


def test_hard_cut_rings_more_than_an_apodized_one():
    # a point source seen through an aperture half covered by a cut: energy far from the peak
    lam, p, n, f_px, zf = 0.5e-6, 2e-6, 256, 640.0, 20e-3
    field = point_sources((n, n), pitch=p, wavelength=lam, points=[(0.5 * zf / f_px, -0.5 * zf / f_px, -zf)], unit=True)[None, None]
    attrs = {"pitch": p, "wavelengths": [lam], "shape": [n, n]}
    region = [[-1e-3, 0.0, -1e-3, 1e-3]]                 # the left half of the aperture
    tails = {}
    for width in (0.0, 64e-6):
        out = run_plan(cutout.STAGE, {"hologram": NodeView.from_numpy({"field": field}, attrs)},
                       cutout.Params(regions=region, apodization_width=width))
        img = lightfield_views(out.arrays["field"][...][:, 0], pitch=p, wavelength=lam, hologram_shape=(n, n),
                               grid=(1, 1), baseline=1e-4, resolution=(64, 64), focal_length_px=f_px,
                               focus_distance=zf, aperture_samples=256, apodization="cosine", amplitude="unit")[0, 0]
        tails[width] = 1 - img[26:39, 26:39].sum() / img.sum()   # peak at pixel (32, 32): energy > 6 px away
    assert tails[0.0] > 3 * tails[64e-6], tails
