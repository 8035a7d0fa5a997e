"""Bins -> pixels (Eq. 4.6) conserve energy; zone lenses collimate oblique points; flat light fields come back flat."""

import warnings

import numpy as np
import pytest

from stages.inverse_ops.geometry import pixel_directions, view_centres
from stages.inverse_ops.mapping import (bin_pixels, bin_widths, fold, residual_blur, splat, zone_kernels,
                                        zone_weights, zones_for)
from stages.inverse_ops.stft import edge_coverage, window
from stages.inverse_ops.views import lightfield_views
from tests.inverse._holograms import point_sources

# A wide field of view (tan 0.5 at the border) sampled at 4.5 bins per pixel (non-integer on purpose).
LAM, PITCH, N = 0.5e-6, 0.3e-6, 120
F_PX, Z_F, RES = 16.0, 150e-6, (16, 16)
B = N * PITCH


def _flat_views(disparity, grid, sets=9, edge_correction=True, lens_zones=0, seed=0):
    """LF of one source per pixel of the centre view, unit intensity, at the disparity's depth.

    Each of ``sets`` holograms holds every sets-th source (a 3 x 3 lattice for 9, so a set's
    sources lie 3 px apart and hardly interfere): a speckle-free flat field.
    """
    h, w = RES
    z = 1 / (disparity / (F_PX * B) + 1 / Z_F)
    t, s = np.mgrid[:h, :w]
    pts = np.stack([z * (s - (w - 1) / 2) / F_PX, -z * (t - (h - 1) / 2) / F_PX, np.full((h, w), -z)], -1)
    rng = np.random.default_rng(seed)
    label = (s + 3 * t) % sets
    shape = (N, grid[1] * N)
    field = np.stack([point_sources(shape, pitch=PITCH, wavelength=LAM, points=pts[label == k], unit=True,
                                    phases=rng.random(int((label == k).sum())) * 2 * np.pi) for k in range(sets)])
    return lightfield_views(field, pitch=PITCH, wavelength=LAM, hologram_shape=shape, grid=grid, baseline=B,
                            resolution=RES, focal_length_px=F_PX, focus_distance=Z_F, aperture_samples=N,
                            amplitude="unit", edge_correction=edge_correction, lens_zones=lens_zones)


def test_flat_light_field_comes_back_flat_at_every_pixel_in_every_view():
    # focus plane, three views (the outer ones see the far border 0.6 rad off the aperture normal,
    # 2 bins per pixel before padding): every pixel, borders and corners included, within 3 % of
    # the sources' intensity 1 (measured 2.1 %; the mean within 1 %, measured +0.5 %: zone lenses
    # of neighbouring zones blur a point slightly differently and their bins are mixed)
    lf = _flat_views(0.0, (1, 3))
    assert np.abs(lf - 1).max() < 0.03, np.abs(lf - 1).max()
    assert abs(lf.mean() - 1) < 0.01


def test_defocused_flat_field_keeps_its_border():
    # sources off the focus plane (disparity 2 px: a blur 2 px wide across the aperture) spread
    # light beyond the border that nothing outside the field of view sends back in; mirroring it
    # back keeps the border pixels within 5 % (measured: corners -2.9 %, edges on average -1.1 %)
    # and the interior within 2 %; without it the border loses 5.5 % on average, the corners 10 %.
    lf = _flat_views(2.0, (1, 1))[0, 0]
    border = np.concatenate([lf[0], lf[-1], lf[:, 0], lf[:, -1]])
    assert np.abs(border - 1).max() < 0.05, np.abs(border - 1).max()
    assert abs(border.mean() - 1) < 0.02
    assert np.abs(lf[2:-2, 2:-2] - 1).max() < 0.02
    raw = _flat_views(2.0, (1, 1), edge_correction=False)[0, 0]
    raw_border = np.concatenate([raw[0], raw[-1], raw[:, 0], raw[:, -1]])
    assert raw_border.mean() < 0.96


def test_single_oblique_point_keeps_its_energy_and_pixel():
    # one focus-plane source at the far border of the outer view: all its light inside the
    # image is counted once (total within 1 % of the in-image share) and it peaks on its pixel
    h, w = RES
    shape = (N, 3 * N)
    s0, t0 = 13, 3
    p = (Z_F * (s0 - (w - 1) / 2) / F_PX, -Z_F * (t0 - (h - 1) / 2) / F_PX, -Z_F)
    f = point_sources(shape, pitch=PITCH, wavelength=LAM, points=[p], unit=True)
    lf = lightfield_views(f[None], pitch=PITCH, wavelength=LAM, hologram_shape=shape, grid=(1, 3), baseline=B,
                          resolution=RES, focal_length_px=F_PX, focus_distance=Z_F, aperture_samples=N,
                          amplitude="unit", edge_correction=False)
    for u in range(3):
        assert abs(lf[0, u].sum() - 1) < 0.01, (u, lf[0, u].sum())
        assert np.unravel_index(lf[0, u].argmax(), RES) == (t0, s0)


def test_splat_is_a_partition_of_unity():
    rng = np.random.default_rng(3)
    t = rng.uniform(0.0, 7.0, (40, 40))            # far enough inside that no share leaves the image
    s = rng.uniform(0.0, 9.0, (40, 40))
    e = rng.random((40, 40))
    for widths in (None, (np.full(t.shape, 0.2), np.full(t.shape, 0.3))):
        img = splat(e, t, s, (8, 10), widths=widths)
        assert img.shape == (8, 10)
        np.testing.assert_allclose(img.sum(), e.sum(), rtol=1e-12)
    # a bin at a pixel centre, narrower than the pixel, stays in it; half beyond the border is half lost
    one = splat(np.ones((1, 1)), np.array([[2.0]]), np.array([[-0.5]]), (4, 4), widths=(np.full((1, 1), 0.1),) * 2)
    assert one[2, 0] == pytest.approx(0.5) and one.sum() == pytest.approx(0.5)


def test_area_splat_gives_a_uniform_density_its_area():
    # bins 1/4.37 px apart (non-integer bins per pixel) of unit energy: every pixel gets 4.37^2
    pos = (np.arange(200) - 30) / 4.37
    t, s = np.meshgrid(pos, pos, indexing="ij")
    img = splat(np.ones(t.shape), t, s, (12, 12), widths=bin_widths(t, s))
    np.testing.assert_allclose(img, 4.37 ** 2, rtol=1e-9)


def test_bin_pixels_inverts_pixel_directions():
    # the direction of every bin, followed to the focus plane, is the pixel whose Eq. 4.6 direction it is
    centre = (0.3 * B, -0.6 * B)
    t, s, dist = bin_pixels(N, pitch=PITCH, wavelength=LAM, centre=centre, resolution=RES, focal_length_px=F_PX,
                            focus_distance=Z_F)
    a = LAM * (np.arange(N) - N / 2) / (N * PITCH)
    xf = Z_F * (s - (RES[1] - 1) / 2) / F_PX
    yf = -Z_F * (t - (RES[0] - 1) / 2) / F_PX
    r = np.sqrt((centre[0] - xf) ** 2 + (centre[1] - yf) ** 2 + Z_F ** 2)
    ok = np.isfinite(t)
    np.testing.assert_allclose(((centre[0] - xf) / r)[ok], np.broadcast_to(a[None, :], t.shape)[ok], atol=1e-12)
    np.testing.assert_allclose(((centre[1] - yf) / r)[ok], np.broadcast_to(a[:, None], t.shape)[ok], atol=1e-12)
    np.testing.assert_allclose(dist[ok], r[ok], rtol=1e-12)
    # and pixel centres map onto their own directions (pixel_directions is Eq. 4.6 forwards)
    alpha, beta, _ = pixel_directions(RES, focal_length_px=F_PX, focus_distance=Z_F, centre=centre)
    assert np.all(np.abs(alpha) < LAM / (2 * PITCH)) and np.all(np.abs(beta) < LAM / (2 * PITCH))


def test_zone_lens_turns_its_focus_point_into_one_plane_wave():
    # kernel x spherical wave from the target = window x plane wave along the target's direction cosines
    centre, target = (0.0, 0.0), (0.8 * Z_F, -0.5 * Z_F)
    ker = zone_kernels(N, pitch=PITCH, wavelength=LAM, centre=centre, targets=[target], focus_distance=Z_F,
                       apodization="none")[0]
    off = (np.arange(N) - N / 2) * PITCH
    y, x = np.meshgrid(off, off, indexing="ij")
    k = 2 * np.pi / LAM
    dx, dy = centre[0] - target[0], centre[1] - target[1]
    r = np.sqrt(dx ** 2 + dy ** 2 + Z_F ** 2)
    wave = np.exp(1j * k * (np.sqrt((x + dx) ** 2 + (y + dy) ** 2 + Z_F ** 2) - r))
    sign = (1.0 - 2.0 * (np.arange(N) % 2))
    plane = np.exp(1j * k * (x * dx + y * dy) / r) * sign[:, None] * sign[None, :]
    np.testing.assert_allclose(ker * wave, plane, atol=2e-5)       # float32 phase, a few radians


def test_zones_shrink_the_residual_aberration():
    centres = [(x, 0.0) for x in view_centres((1, 3), B)[1]]
    blur = [residual_blur(z, aperture=B, resolution=RES, focal_length_px=F_PX, focus_distance=Z_F,
                          centres=centres) for z in (1, 2, 4)]
    assert blur[0] > 0.1 and blur[0] > blur[1] > blur[2]
    assert zones_for(aperture=B, resolution=RES, focal_length_px=F_PX, focus_distance=Z_F, centres=centres) > 1
    # a narrow field of view (5 deg) needs one lens
    assert zones_for(aperture=B, resolution=RES, focal_length_px=180.0, focus_distance=Z_F, centres=[(0, 0)]) == 1


def test_zone_weights_add_up_to_one():
    t, s = np.meshgrid(np.linspace(-2, 17, 23), np.linspace(-2, 17, 29), indexing="ij")
    total = sum(wk for _, wk in zone_weights(t, s, RES, 3))
    np.testing.assert_allclose(total, 1.0, atol=1e-12)


def test_fold_mirrors_about_the_outer_pixel_edges():
    p = np.array([-1.7, -1.2, -0.7, -0.5, 3.0, 7.6, 8.9])
    np.testing.assert_allclose(fold(p, 8, 1.0), [-1.7, 0.2, -0.3, -0.5, 3.0, 7.4, 8.9])


@pytest.mark.parametrize("resolution", [(1, 1), (2, 2), (1, 5)])
@pytest.mark.parametrize("focal_length_px", [F_PX, 300.0])          # 4.5 bins per pixel and 0.24
def test_tiny_views_raise_no_warnings(resolution, focal_length_px):
    f = point_sources((N, N), pitch=PITCH, wavelength=LAM, points=[(0.0, 0.0, -Z_F)], unit=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        img = lightfield_views(f[None], pitch=PITCH, wavelength=LAM, hologram_shape=(N, N), grid=(1, 1),
                               baseline=B, resolution=resolution, focal_length_px=focal_length_px,
                               focus_distance=Z_F, aperture_samples=N, amplitude="unit")
        for q in (0.3, 4.5, 60.0):
            cov = edge_coverage(N, q, resolution[1])
            assert np.all(np.isfinite(cov)) and np.all(cov > 0)
    assert np.all(np.isfinite(img)) and img.sum() > 0
    assert window(4).shape == (4,)


@pytest.mark.parametrize("disparity", [0.0, 1.0, -0.5])
def test_flat_light_field_round_trip_through_the_hologram_stage(disparity):
    # LF -> hologram (snap=False, 9 sets, oversampling 4) -> M^-1 on a flat plane, 3 x 3 views of 16^2
    # (field of view tan 0.45): every pixel of every view and colour, borders included, within 4 %
    # (measured 1.8 % / 2.1 % / 3.6 %), the mean within 1 % (measured -0.04 / -0.2 / -0.8 %; off the
    # focus plane neighbouring views' sources in a tile overlap are different points, whose linearly
    # blended amplitudes presumably carry less than their full energy -- not verified).
    from stages import hologram, inverse
    from stages.contract import NodeView, run_plan

    h = w = 16
    f, b, zf = 17.6, 0.1, 2.0
    z = 1 / (disparity / (f * b) + 1 / zf)
    attrs = {"grid": [3, 3], "resolution": [h, w], "baseline": b, "focal_length_px": f, "focus_distance": zf,
             "disparity_range": [min(disparity, 0.0), max(disparity, 0.0)], "channels": 1}
    lf = NodeView.from_numpy({"lightfield": np.full((3, 3, h, w, 1), 0.5, np.float32),
                              "depth": np.full((3, 3, h, w), z, np.float32),
                              "disparity": np.full((3, 3, h, w), disparity, np.float32)}, attrs)
    holo = run_plan(hologram.STAGE, {"lightfield": lf}, hologram.Params(sets=9, oversampling=4, snap=False))
    out = run_plan(inverse.STAGE, {"hologram": holo}, inverse.Params()).arrays["lightfield"][...] / 0.5
    assert np.abs(out - 1).max() < 0.04, np.abs(out - 1).max()
    assert abs(out.mean() - 1) < 0.01
