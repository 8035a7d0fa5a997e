"""Occlusion-aware sub-tiles (hologram ``visibility`` > 1, stages.holo.visibility)."""

import numpy as np
import pytest

from stages import hologram, render
from stages.contract import NodeView, run_plan
from stages.holo.tiles import derive_geometry
from stages.holo.visibility import neighbours, subtile_weights, surface_cover, visible
from stages.scene import default_setup, render as scene_render, render_lightfield, scenes, view_camera


def _geometry(res=(8, 8), grid=(3, 3)):
    attrs = {"grid": list(grid), "resolution": list(res), "baseline": 0.01, "focal_length_px": 10.0,
             "focus_distance": 1.0, "disparity_range": [-1.0, 1.0]}
    return derive_geometry(attrs, oversampling=1.0)


@pytest.mark.parametrize("m", [1, 3, 4])
def test_subtile_weights_of_all_tiles_sum_to_one(m):
    # Tile trapezoid x sub-tile trapezoids is still a partition of unity over the hologram.
    g = _geometry()
    for axis in (0, 1):
        samples = np.arange(g.shape[axis])
        total = sum(g.blend_weights(i, axis, samples) * subtile_weights(g.tile_position(i, axis, samples), m, j,
                                                                         g.overlap)
                    for i in range(g.grid[axis]) for j in range(m))
        np.testing.assert_allclose(total, 1.0, atol=1e-6)


def test_the_camera_subtile_adopts_nothing_and_outer_ones_look_their_way():
    g = _geometry()
    assert neighbours(g, 1, 1, 1, 1, 3) == []
    assert neighbours(g, 1, 1, 1, 0, 3) == [(1, 0)]
    assert set(neighbours(g, 1, 1, 0, 2, 3)) == {(0, 1), (1, 2), (0, 2)}
    assert neighbours(g, 0, 0, 0, 0, 3) == []          # nothing beyond the grid


def _point(g, t, s, d):
    """3-D point that the centre camera (x = y = 0) sees at pixel (t, s) with disparity d."""
    f, b, zf = g.focal_length_px, g.baseline, g.focus_distance
    h, w = g.resolution
    z = 1 / (d / (f * b) + 1 / zf)
    return np.array([z * (s - (w - 1) / 2) / f, -z * (t - (h - 1) / 2) / f, -z])


def test_a_nearer_source_hides_a_farther_one_in_its_pixel_within_the_tolerance():
    g = _geometry()
    pos = np.stack([_point(g, 3, 3, 1.0), _point(g, 3, 3, 0.0), _point(g, 3, 3, 0.8), _point(g, 5, 5, 0.0)])
    # disparities 1.0 (front), 0.0 (hidden), 0.8 (within 0.5 px of the front: kept), other pixel
    np.testing.assert_array_equal(visible(g, pos, (0.0, 0.0)), [True, False, True, True])


def test_adopted_sources_fill_only_what_the_own_surface_leaves_open():
    # Own view: a fronto-parallel surface on every pixel except column 7 (a hole); adopted sources
    # of another view at pixel (2, 7) (the hole) and (2, 2) (already covered) at the same depth.
    g = _geometry()
    h, w = g.resolution
    own = [_point(g, t, s, 0.0) for t in range(h) for s in range(w) if s != 7]
    pixels = [t * w + s for t in range(h) for s in range(w) if s != 7]
    pos = np.array(own + [_point(g, 2, 7, 0.0), _point(g, 2, 2, 0.0), _point(g, 2, 7, 0.0)])
    is_own = np.arange(len(pos)) < len(own)
    keep = visible(g, pos, (0.0, 0.0), own=is_own, pixels=np.array(pixels))
    assert keep[:len(own)].all()
    np.testing.assert_array_equal(keep[len(own):], [True, False, False])   # one per pixel, none on cover


def test_a_slanted_surface_seen_from_aside_has_no_cracks():
    # Disparity growing 0.3 px per column: seen from one baseline aside the projections spread
    # to 1.3 px apart; the continuous 2 x 2 blocks must still cover every pixel in between.
    g = _geometry(res=(6, 12))
    h, w = g.resolution
    pts = np.array([_point(g, t, s, 0.3 * s - 1.5) for t in range(h) for s in range(w)])
    keys, _ = surface_cover(g, pts, np.arange(h * w), (-g.baseline, 0.0))
    cols = sorted({int(k % 65536) - 32768 for k in keys})
    assert cols == list(range(cols[0], cols[-1] + 1))


@pytest.fixture(scope="module")
def two_planes_hologram():
    scene = scenes.get("two_planes")
    res = (24, 24)
    b, f, zf = default_setup(scene, res)
    setup = dict(grid=(3, 3), baseline=3 * b, focal_length_px=f, resolution=res, focus_distance=zf)
    lfr = render_lightfield(scene, supersample=2, **setup)
    node = NodeView.from_numpy({"lightfield": lfr.lightfield, "depth": lfr.depth, "disparity": lfr.disparity},
                               lfr.attrs)
    holos = {m: run_plan(hologram.STAGE, {"lightfield": node},
                         hologram.Params(oversampling=4, sets=2, evaluator="layered", visibility=m))
             for m in (1, 3)}
    return scene, setup, holos


def _psnr(a, b, m=3):
    return 10 * np.log10(1 / np.mean((np.asarray(a, np.float64) - b)[m:-m, m:-m] ** 2))


def test_visibility_fills_the_disocclusions_of_a_novel_view_and_keeps_the_input_view(two_planes_hologram):
    # Two planes at 3x the HCI-like baseline (disparity steps of several pixels): a camera half-way
    # between two input cameras sees background that one of them could not. With whole-tile
    # emission (visibility 1) that band is dark or double-exposed; sub-tiles that emit what their
    # centre sees must gain clearly (measured at (1, 0.5): 11.77 -> 13.53 dB, and 10.86 -> 12.32 dB at
    # (0.5, 0.5)) and leave the input view as it was (the centre sub-tile is the camera's own view:
    # measured 16.973 vs 16.975 dB; low in absolute terms at this oversampling and aperture).
    scene, setup, holos = two_planes_hologram
    b = setup["baseline"]
    out = {}
    for vu in ((1.0, 1.0), (1.0, 0.5)):
        truth = scene_render(scene, view_camera(*vu, **setup), supersample=2).rgb
        for m, holo in holos.items():
            img = run_plan(render.STAGE, {"hologram": holo}, render.Params(view=vu, aperture=0.3 * b)).arrays["image"][:]
            out[vu, m] = _psnr(img, truth)
    assert abs(out[(1.0, 1.0), 3] - out[(1.0, 1.0), 1]) < 0.1
    assert out[(1.0, 0.5), 3] > out[(1.0, 0.5), 1] + 1.0


def test_subtile_chunks_are_independent_of_the_chunk_size(two_planes_hologram):
    # A chunk evaluates the sub-tiles whose footprints meet it from the same visible sets, so the
    # chunking must not change the field (float32 kernel accuracy, as for whole tiles).
    scene, setup, holos = two_planes_hologram
    lfr = render_lightfield(scene, supersample=2, **setup)
    node = NodeView.from_numpy({"lightfield": lfr.lightfield, "depth": lfr.depth, "disparity": lfr.disparity},
                               lfr.attrs)
    p = hologram.Params(oversampling=1, visibility=3)
    a = run_plan(hologram.STAGE, {"lightfield": node}, p).arrays["field"][:]
    b = run_plan(hologram.STAGE, {"lightfield": node}, hologram.Params(oversampling=1, visibility=3, chunk=40)
                 ).arrays["field"][:]
    assert np.abs(a).max() > 0
    assert np.sqrt(np.mean(np.abs(a - b) ** 2) / np.mean(np.abs(a) ** 2)) < 1e-4


def test_visibility_below_one_is_refused():
    with pytest.raises(ValueError, match="visibility"):
        hologram.Params(visibility=0)
