"""Inverse mapping M^-1: point sources land where the light-field convention says; radiometry; errors."""

import math

import numpy as np
import pytest

from stages import inverse
from stages.contract import NodeView, run_plan
from stages.inverse_ops.geometry import aperture_for_depth_of_field, pixel_directions
from stages.inverse_ops.views import lightfield_views
from tests.inverse._holograms import point_sources

LAM, PITCH, N = 0.5e-6, 2e-6, 512
F_PX, Z_F, B = 320.0, 20e-3, 200e-6


def _attrs(**kw):
    a = dict(pitch=PITCH, wavelengths=[LAM], shape=[N, N], z=0.0, grid=[5, 5], resolution=[32, 32],
             baseline=B, focal_length_px=F_PX, focus_distance=Z_F, disparity_range=[-1.0, 2.0], channels=1)
    a.update(kw)
    return a


def _centroid(img):
    j = np.unravel_index(np.argmax(img), img.shape)
    sl = tuple(slice(max(c - 3, 0), c + 4) for c in j)
    t, s = np.mgrid[sl]
    wgt = img[sl]
    return (wgt * t).sum() / wgt.sum(), (wgt * s).sum() / wgt.sum()


def test_point_source_lands_at_the_predicted_pixel_in_every_view():
    # brief: s = s_c + d (uc - u), t = t_c + d (vc - v), d = f b (1/Z - 1/Z_f)
    X, Y, Z = 0.1e-3, -0.05e-3, 15e-3
    field = point_sources((N, N), pitch=PITCH, wavelength=LAM, points=[(X, Y, -Z)])
    node = NodeView.from_numpy({"field": field[None, None]}, _attrs())
    lf = run_plan(inverse.STAGE, {"hologram": node}, inverse.Params(amplitude="thesis")).arrays["lightfield"][...]
    assert lf.shape == (5, 5, 32, 32, 1)
    d = F_PX * B * (1 / Z - 1 / Z_F)
    s_c, t_c = 15.5 + F_PX * X / Z, 15.5 - F_PX * Y / Z
    for v in range(5):
        for u in range(5):
            t, s = _centroid(lf[v, u, :, :, 0])
            assert abs(s - (s_c + d * (2 - u))) < 0.1, (v, u, s)   # 0.1 px (centroid of a pixel-sampled, defocused blob)
            assert abs(t - (t_c + d * (2 - v))) < 0.1, (v, u, t)


def test_random_phase_sources_one_per_pixel_give_back_their_intensity():
    # A textured focus plane, one source per pixel ("unit" amplitude: sqrt(I) at the hologram),
    # 16 random-phase draws: the mean view matches I to 5 % on average and correlates with it.
    h = w = 16
    rng = np.random.default_rng(1)
    t, s = np.mgrid[:h, :w]
    pts = np.stack([Z_F * (s - (w - 1) / 2) / F_PX, -Z_F * (t - (h - 1) / 2) / F_PX,
                    np.full((h, w), -Z_F)], -1).reshape(-1, 3)
    intensity = 0.2 + 0.6 * rng.random((h, w))
    acc = np.zeros((h, w))
    for _ in range(16):
        f = point_sources((160, 160), pitch=PITCH, wavelength=LAM, points=pts, unit=True,
                          amplitudes=np.sqrt(intensity.ravel()), phases=rng.random(h * w) * 2 * np.pi)
        acc += lightfield_views(f[None], pitch=PITCH, wavelength=LAM, hologram_shape=(160, 160), grid=(1, 1),
                                baseline=1e-4, resolution=(h, w), focal_length_px=F_PX, focus_distance=Z_F,
                                aperture_samples=80, amplitude="unit")[0, 0] / 16
    inner = (slice(1, -1), slice(1, -1))
    assert abs(acc[inner].mean() / intensity[inner].mean() - 1) < 0.05
    assert np.corrcoef(acc.ravel(), intensity.ravel())[0, 1] > 0.6


def test_single_point_energy_is_its_intensity():
    # one source in focus, "unit" amplitude 1: the view's pixels sum to I = 1 (Parseval), 1e-3
    f = point_sources((160, 160), pitch=PITCH, wavelength=LAM, points=[(3e-5, 0, -Z_F)], unit=True)
    img = lightfield_views(f[None], pitch=PITCH, wavelength=LAM, hologram_shape=(160, 160), grid=(1, 1),
                           baseline=1e-4, resolution=(32, 32), focal_length_px=F_PX, focus_distance=Z_F,
                           aperture_samples=80, amplitude="unit")[0, 0]
    assert abs(img.sum() - 1) < 1e-3


def test_speckle_sets_add_in_intensity():
    pts = [(0, 0, -Z_F), (Z_F / F_PX, 0, -Z_F)]   # two neighbouring pixels
    f0 = point_sources((N, N), pitch=PITCH, wavelength=LAM, points=pts[:1], unit=True)
    f1 = point_sources((N, N), pitch=PITCH, wavelength=LAM, points=pts[1:], unit=True)
    attrs = _attrs(amplitude="unit")
    both = run_plan(inverse.STAGE, {"hologram": NodeView.from_numpy({"field": np.stack([f0, f1])[:, None]}, attrs)})
    one = [run_plan(inverse.STAGE, {"hologram": NodeView.from_numpy({"field": f[None, None]}, attrs)})
           for f in (f0, f1)]
    total = one[0].arrays["lightfield"][...] + one[1].arrays["lightfield"][...]
    np.testing.assert_allclose(both.arrays["lightfield"][...], total, rtol=1e-4, atol=1e-6)
    assert both.attrs["speckle_sets"] == 2


def test_depth_of_field_fit_holds_the_blur_to_one_step():
    lam, dalpha, zf = 0.5e-6, 1 / 320, 20e-3
    a, sharp = aperture_for_depth_of_field(lam, angular_resolution=dalpha, focus_distance=zf,
                                           depth_range=(19.5e-3, 20.6e-3))
    delta = max(abs(1 / 19.5e-3 - 1 / zf), abs(1 / 20.6e-3 - 1 / zf))
    assert sharp and math.isclose(a * delta + lam / a, dalpha, rel_tol=1e-9)
    wider, _ = aperture_for_depth_of_field(lam, angular_resolution=dalpha, focus_distance=zf,
                                           depth_range=(18e-3, 23e-3))
    assert wider < a                           # a deeper scene needs a smaller aperture
    a_blur, sharp = aperture_for_depth_of_field(lam, angular_resolution=dalpha, focus_distance=zf,
                                                depth_range=(5e-3, 80e-3))
    assert not sharp and math.isclose(a_blur, math.sqrt(lam / (1 / 5e-3 - 1 / zf)))


def test_auto_aperture_follows_resolution_and_depth():
    holo = NodeView.from_numpy({"field": np.zeros((1, 1, N, N), np.complex64)}, _attrs(disparity_range=[0.0, 0.0]))
    flat = inverse.plan({"hologram": holo}, inverse.Params())     # no "overlap" attr: the DoF rule
    a_res = LAM / math.sin(math.atan(1 / F_PX))
    assert math.isclose(flat.attrs["aperture"], 2 * a_res, rel_tol=0.02)   # growth cap on a flat scene
    deep = inverse.plan({"hologram": holo}, inverse.Params(depth_range=(10e-3, 40e-3)))
    assert deep.attrs["aperture"] < a_res                                    # DoF-limited
    fixed = inverse.plan({"hologram": holo}, inverse.Params(aperture=100e-6))
    assert fixed.attrs["aperture_samples"] == 50
    tile = inverse.plan({"hologram": holo}, inverse.Params(aperture_rule="tile"))
    assert tile.attrs["aperture_samples"] == round(B / PITCH)
    forward = NodeView.from_numpy({"field": np.zeros((1, 1, N, N), np.complex64)}, _attrs(overlap=0.25))
    assert inverse.plan({"hologram": forward}, inverse.Params()).attrs["aperture_samples"] == round(B / PITCH)


def test_pixel_directions_centre_view_is_a_pinhole():
    a, b, r = pixel_directions((4, 4), focal_length_px=100.0, focus_distance=1.0)
    # pixel s = 3 looks at x = 1.5/100 m: light travels towards -x
    assert math.isclose(a[0, 3], -0.015 / math.sqrt(1 + 0.015 ** 2 * 2), rel_tol=1e-12)
    assert b[0, 3] < 0 and b[3, 0] > 0      # row 0 looks at +y, so its light runs towards -y


@pytest.mark.parametrize("params, match", [
    (inverse.Params(aperture=2e-3), "larger than the hologram"),
    (inverse.Params(angular_resolution=1e-5), "finer than this hologram allows"),
    (inverse.Params(focal_length_px=100.0), "direction cosines up to"),
    (inverse.Params(baseline=400e-6), "the views span"),
])
def test_bad_input_says_what_is_possible(params, match):
    holo = NodeView.from_numpy({"field": np.zeros((1, 1, N, N), np.complex64)}, _attrs())
    with pytest.raises(ValueError, match=match) as err:
        inverse.plan({"hologram": holo}, params)
    assert "mm" in str(err.value) or "rad" in str(err.value) or "deg" in str(err.value)


def test_missing_geometry_names_the_parameter():
    attrs = _attrs()
    del attrs["grid"]
    holo = NodeView.from_numpy({"field": np.zeros((1, 1, N, N), np.complex64)}, attrs)
    with pytest.raises(ValueError, match="params.grid"):
        inverse.plan({"hologram": holo}, inverse.Params())
