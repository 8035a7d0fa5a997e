"""Hologram geometry, tile blending, source placement, phases and speckle sets."""

import numpy as np
import pytest

from stages.holo.sources import view_sources
from stages.holo.tiles import derive_geometry
from stages.speckle import assign_sets, compose, speckle_contrast
from tests.hologram.tiny import lf_attrs


def test_derived_pitch_samples_the_shortest_wavelength_at_the_field_of_view():
    g = derive_geometry(lf_attrs())
    assert g.pitch <= min(g.wavelengths) / (2 * g.sin_max) * (1 + 1e-12)
    # extent = camera grid, tiles of exactly b
    assert g.shape[1] * g.pitch == pytest.approx(3 * 0.01)
    # three wavelengths in the 633:532:450 ratio, the longest = b / (2 f_px)
    assert g.wavelengths[0] == pytest.approx(0.01 / 40)
    assert np.allclose(np.array(g.wavelengths) / g.wavelengths[0], np.array([633, 532, 450]) / 633)


def test_undersampling_pitch_is_refused_with_the_limit():
    g = derive_geometry(lf_attrs())
    limit = min(g.wavelengths) / (2 * g.sin_max)
    with pytest.raises(ValueError, match=r"pitch: .* undersamples"):
        derive_geometry(lf_attrs(), pitch=1.5 * limit)
    assert derive_geometry(lf_attrs(), pitch=0.9 * limit).pitch == 0.9 * limit


@pytest.mark.parametrize("overlap", [0.0, 0.25, 1.0])
def test_blend_weights_are_a_partition_of_unity(overlap):
    g = derive_geometry(lf_attrs(grid=(3, 4)), overlap=overlap)
    for axis, n in ((0, 3), (1, 4)):
        s = np.arange(g.shape[axis])
        total = sum(g.blend_weights(i, axis, s) for i in range(n))
        assert np.allclose(total, 1.0, atol=1e-6)
        for i in range(n):  # weights vanish outside the widened tile
            r0, r1 = g.tile_range(i, axis)
            w = g.blend_weights(i, axis, s)
            assert np.all(w[:r0] == 0) and np.all(w[r1:] == 0)


def test_sources_lie_on_their_rays_at_the_given_depth():
    attrs = lf_attrs()
    g = derive_geometry(attrs)
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.8, 1.2, (16, 16))
    src = view_sources(g, 0, 2, np.ones((16, 16, 3)), depth, np.zeros((16, 16)), snap=False)
    # Project back into view (0, 2) with its sensor shift: pixel (t, s) must come out.
    xu, yv = g.camera(0, 2)
    p = src["positions"]
    z = -p[:, 2]
    s = (p[:, 0] - xu) / z * 20 + 7.5 + 20 * xu / 1.0
    t = -(p[:, 1] - yv) / z * 20 + 7.5 - 20 * yv / 1.0
    tt, ss = np.meshgrid(np.arange(16), np.arange(16), indexing="ij")
    assert np.allclose(s, ss.ravel(), atol=1e-9) and np.allclose(t, tt.ravel(), atol=1e-9)
    assert np.allclose(z, depth.ravel())
    # amplitude sqrt(I) times the distance to the tile centre (the camera)
    r0 = np.linalg.norm(p - np.array([xu, yv, 0.0]), axis=1)
    assert np.allclose(src["amplitudes"][:, 0], r0)


def test_corresponding_rays_share_phase_and_set_neighbours_do_not():
    # A plane at disparity 1 px: ray (t, s) of view (v, u) sees centre pixel (t + (v - 1), s + (u - 1)).
    attrs = lf_attrs()
    g = derive_geometry(attrs)
    d = np.ones((16, 16))
    z = np.full((16, 16), 1 / (1 / (20 * 0.01) + 1.0))
    views = {(v, u): view_sources(g, v, u, np.ones((16, 16)), z, d, seed=3) for v in range(3) for u in range(3)}
    ph = {k: s["phases"].reshape(16, 16) for k, s in views.items()}
    sets = {k: assign_sets(s["cells"], 2).reshape(16, 16) for k, s in views.items()}
    centre_phase = ph[(1, 1)]
    for (v, u), p in ph.items():
        dv, du = v - 1, u - 1
        inner = (slice(max(0, -dv), 16 - max(0, dv)), slice(max(0, -du), 16 - max(0, du)))
        shifted = (slice(max(0, dv), 16 - max(0, -dv)), slice(max(0, du), 16 - max(0, -du)))
        assert np.array_equal(p[inner], centre_phase[shifted])
        assert np.array_equal(sets[(v, u)][inner], sets[(1, 1)][shifted])
    # neighbouring rays: independent phases and different sets
    assert np.mean(np.abs(np.diff(centre_phase, axis=1)) > 1e-6) == 1.0
    assert np.all(np.diff(sets[(1, 1)], axis=1) != 0) and np.all(np.diff(sets[(1, 1)], axis=0) != 0)
    # another seed draws other phases
    other = view_sources(g, 1, 1, np.ones((16, 16)), z, d, seed=4)["phases"].reshape(16, 16)
    assert not np.allclose(other, centre_phase)


@pytest.mark.parametrize("n", [2, 4, 8, 9])
def test_sets_separate_horizontal_and_vertical_neighbours(n):
    t, s = np.meshgrid(np.arange(12), np.arange(12), indexing="ij")
    k = assign_sets(np.stack([t, s, np.zeros_like(t)], -1), n)
    assert np.all(np.diff(k, axis=0) != 0) and np.all(np.diff(k, axis=1) != 0)
    assert sorted(np.unique(k)) == list(range(n))
    if n >= 4:  # diagonal neighbours too
        assert np.all(k[1:, 1:] != k[:-1, :-1]) and np.all(k[1:, :-1] != k[:-1, 1:])


def test_compose_sums_sets_and_takes_mean_or_max_over_iterations():
    imgs = np.arange(12, dtype=float).reshape(6, 2)  # 3 iterations x 2 sets, 2 pixels
    per_iter = np.array([[2, 4], [10, 12], [18, 20]], float)
    assert np.allclose(compose(imgs, sets=2, iterations=3), per_iter.mean(0))
    assert np.allclose(compose(imgs, sets=2, iterations=3, composition="max"), per_iter.max(0))
    with pytest.raises(ValueError, match="composition"):
        compose(imgs, sets=2, iterations=3, composition="median")
    assert speckle_contrast(np.array([1.0, 3.0])) == pytest.approx(0.5)


def test_snapped_corresponding_sources_coincide():
    # With snap (the default) the sources of corresponding rays are one point, on the centre-view
    # ray of their cell at the cell's disparity; rays of one view stay one per cell.
    attrs = lf_attrs()
    g = derive_geometry(attrs)
    d = np.full((16, 16), 0.4)
    z = np.full((16, 16), 1 / (0.4 / (20 * 0.01) + 1.0))
    views = {(v, u): view_sources(g, v, u, np.ones((16, 16)), z, d) for v in range(3) for u in range(3)}
    points = {}
    for key, src in views.items():
        cells = [tuple(c) for c in src["cells"]]
        assert len(set(cells)) == len(cells)
        for c, p in zip(cells, src["positions"]):
            points.setdefault(c, []).append(p)
    shared = [np.array(ps) for ps in points.values() if len(ps) > 1]
    assert len(shared) > 100
    assert max(np.ptp(ps, axis=0).max() for ps in shared) < 1e-12
    # seen from its own view, a snapped source lies within half a pixel plus the parallax of the
    # disparity quantisation (|d - d_q| <= 1/8 px per view step) of its ray's pixel
    p = views[(0, 0)]["positions"]
    xu, yv = g.camera(0, 0)
    s = (p[:, 0] - xu) / -p[:, 2] * 20 + 7.5 + 20 * xu
    t = -(p[:, 1] - yv) / -p[:, 2] * 20 + 7.5 - 20 * yv
    tt, ss = np.meshgrid(np.arange(16), np.arange(16), indexing="ij")
    assert np.abs(s - ss.ravel()).max() <= 0.5 + 0.125 + 1e-9
    assert np.abs(t - tt.ravel()).max() <= 0.5 + 0.125 + 1e-9
