"""Depth fields of analytic light fields: planes, occlusion, tiles, bad input."""

import numpy as np
import pytest

from stages.contract import NodeView, run_plan
from stages.depth.reconstruct import estimate
from stages.depth_field import STAGE, Params
from tests.depth.synthetic import plane_lf, two_plane_lf

BORDER = 4  # pixels the 5x5 shears of |d| <= 1 reach past the image edge (edge samples repeated)


@pytest.mark.parametrize("d0", [0.37, -0.62])
@pytest.mark.parametrize("criterion", ["fmc", "variance"])
def test_fronto_parallel_plane_recovered_to_002_px(d0, criterion):
    lf, gt = plane_lf(d0)
    d = estimate(lf, disparity_range=(-1.0, 1.0), steps=32, criterion=criterion)
    err = np.abs(d - gt)[:, :, BORDER:-BORDER, BORDER:-BORDER]
    # Shears are 0.065 px apart: the parabola refinement brings 99 % of rays (all views) within 0.02 px.
    assert np.percentile(err, 99) < 0.02
    assert np.median(err) < 0.005


def test_one_pass_recovers_the_plane():
    lf, gt = plane_lf(0.37)
    d = estimate(lf, disparity_range=(-1.0, 1.0), steps=32, passes=1)
    err = np.abs(d - gt)[:, :, BORDER:-BORDER, BORDER:-BORDER]
    assert np.median(err) < 0.02
    assert np.mean(err > 0.07) < 0.05


def _away_from_edges(gt, width=4):
    from stages.depth.metrics import edge_band
    keep = np.zeros(gt.shape, bool)
    for v in range(gt.shape[0]):
        for u in range(gt.shape[1]):
            keep[v, u] = ~edge_band(gt[v, u], width=width)
    keep[:, :, :BORDER] = keep[:, :, -BORDER:] = False
    keep[:, :, :, :BORDER] = keep[:, :, :, -BORDER:] = False
    return keep


@pytest.mark.parametrize("passes,tolerance", [(1, 0.02), (2, 0.01)])
def test_two_planes_both_depths_right_away_from_the_edge(passes, tolerance):
    # Fraction of rays off by more than 0.07 px: < 1 % two-pass, < 2 % for the greedy Algorithm 1.
    lf, gt = two_plane_lf(1.0, -0.5, size=(48, 48), box=(12, 36, 12, 36))
    d = estimate(lf, disparity_range=(-1.5, 1.5), steps=31, passes=passes)
    # "Away from the edge": farther than the occluded band (1.5 px per view step x 2 steps) + 3 px.
    keep = _away_from_edges(gt, width=6)
    for level in (1.0, -0.5):
        sel = keep & (gt == level)
        assert sel.sum() > 200
        assert np.mean(np.abs(d - gt)[sel] > 0.07) < tolerance, level


def test_occlusion_handling_helps_at_the_edge():
    lf, gt = two_plane_lf(1.0, -0.5)
    band = ~_away_from_edges(gt, width=3)
    band[:, :, :BORDER] = band[:, :, -BORDER:] = False
    band[:, :, :, :BORDER] = band[:, :, :, -BORDER:] = False
    bad = {occ: np.mean(np.abs(estimate(lf, disparity_range=(-1.5, 1.5), steps=31, occlusion=occ) - gt)[band] > 0.07)
           for occ in (True, False)}
    assert bad[True] < 0.5 * bad[False]


def _node(lf, gt):
    nv, nu, h, w, c = lf.shape
    attrs = {"grid": [nv, nu], "resolution": [h, w], "baseline": 0.01, "focal_length_px": 40.0,
             "focus_distance": 1.0, "disparity_range": [float(gt.min()) - 0.2, float(gt.max()) + 0.2],
             "channels": c}
    return NodeView.from_numpy({"lightfield": lf}, attrs)


@pytest.mark.parametrize("passes", [1, 2])
def test_tiled_result_equals_untiled(passes):
    lf, gt = two_plane_lf(0.8, -0.4, size=(32, 40), box=(9, 20, 14, 27))
    node = _node(lf, gt)
    whole = run_plan(STAGE, {"lightfield": node}, Params(steps=16, passes=passes, tile=64))
    tiled = run_plan(STAGE, {"lightfield": node}, Params(steps=16, passes=passes, tile=12))
    assert STAGE.plan({"lightfield": node}, Params(tile=12)).tiles == (3, 4)
    for name in ("disparity", "depth"):
        np.testing.assert_array_equal(tiled.arrays[name][:], whole.arrays[name][:])


def test_stage_outputs_and_depth():
    lf, gt = plane_lf(0.4, size=(24, 24))
    out = run_plan(STAGE, {"lightfield": _node(lf, gt)}, Params(steps=16))
    d, z = out.arrays["disparity"][:], out.arrays["depth"][:]
    assert d.shape == z.shape == (5, 5, 24, 24) and d.dtype == z.dtype == np.float32
    # d = f b (1/Z - 1/Z_f) with f b = 0.4, Z_f = 1.
    np.testing.assert_allclose(z, 1.0 / (d / 0.4 + 1.0), rtol=1e-5)
    assert out.attrs["disparity_range"] == pytest.approx([0.2, 0.6]) and out.attrs["grid"] == [5, 5]


def test_stage_schema_matches_params():
    import dataclasses
    import json
    from pathlib import Path
    schema = json.loads((Path(__file__).parents[2] / "data_schema/params/depth_field.schema.json").read_text())
    fields = {f.name: f.default for f in dataclasses.fields(Params)}
    assert set(schema["properties"]) == set(fields)
    for name, default in fields.items():
        want = list(default) if isinstance(default, tuple) else default
        assert schema["properties"][name]["default"] == want, name


@pytest.mark.parametrize("kw,match", [
    (dict(disparity_range=(1.0, 1.0)), "disparity_range"),
    (dict(disparity_range=(2.0, -1.0)), "disparity_range"),
    (dict(steps=1), "steps"),
    (dict(criterion="sad"), "criterion"),
    (dict(passes=0), "passes"),
])
def test_bad_estimate_arguments(kw, match):
    lf, _ = plane_lf(0.1, size=(8, 8))
    args = dict(disparity_range=(-1.0, 1.0), steps=8) | kw
    with pytest.raises(ValueError, match=match):
        estimate(lf, **args)


def test_bad_light_field_rank():
    with pytest.raises(ValueError, match="rank 5"):
        estimate(np.zeros((5, 5, 8)), disparity_range=(-1, 1), steps=4)
    node = NodeView.from_numpy({"lightfield": np.zeros((5, 8, 8, 3), np.float32)}, {"disparity_range": [-1, 1]})
    with pytest.raises(ValueError, match="rank 5"):
        STAGE.plan({"lightfield": node}, Params())


@pytest.mark.parametrize("kw,match", [(dict(disparity_range=(0.5, -0.5)), "disparity_range"),
                                      (dict(steps=1), "steps"), (dict(apodization="kaiser"), "apodization")])
def test_bad_stage_params(kw, match):
    with pytest.raises(ValueError, match=match):
        Params(**kw)


def test_stage_needs_a_disparity_range():
    lf, gt = plane_lf(0.1, size=(8, 8))
    node = NodeView.from_numpy({"lightfield": lf}, {"baseline": 0.01, "focal_length_px": 40.0})
    with pytest.raises(ValueError, match="disparity_range"):
        STAGE.plan({"lightfield": node}, Params())


@pytest.mark.parametrize("criterion", ["fmc", "variance"])
@pytest.mark.parametrize("width", [2, 3])
def test_thin_bar_and_the_wall_behind_it_both_right(criterion, width):
    # A bar `width` px wide (d = 1) over a wall (d = -0.5), 4x4 rays per pixel so the bar's edge pixels
    # are mixed colours. Every ray of every view (border excluded), the wall's occluded band included,
    # within 0.07 px: > 99 %. Settling by the minimum/mean ratio alone (claim_rays at confidence 0.3)
    # measured 16-27 % of the wall rays wrong here: wall points whose plane at a too-near shear avoided
    # the bar settled and claimed the wall's rays.
    lf, gt = two_plane_lf(1.0, -0.5, size=(32, 32), box=(-10, 42, 15, 15 + width), seed=3, supersample=4)
    d = estimate(lf, disparity_range=(-1.0, 1.5), steps=26, criterion=criterion)
    err = np.abs(d - gt)[:, :, BORDER:-BORDER, BORDER:-BORDER]
    bar = gt[:, :, BORDER:-BORDER, BORDER:-BORDER] == 1.0
    assert bar.sum() > 500
    assert np.mean(err[bar] > 0.07) < 0.01
    assert np.mean(err[~bar] > 0.07) < 0.01


def test_bad_one_pass_confidence():
    lf, _ = plane_lf(0.1, size=(8, 8))
    with pytest.raises(ValueError, match="one_pass_confidence"):
        estimate(lf, disparity_range=(-1.0, 1.0), steps=8, one_pass_confidence=0.0)


def test_a_light_field_recording_a_single_disparity_is_searched_around_it():
    # A fronto-parallel plane's light field records disparity_range [d, d]; the stage searches
    # d -+ 1 px per view step instead of refusing, and finds the plane (an explicit empty range
    # given by the user is still refused, see the bad-input tests).
    from stages.scene import default_setup, render_lightfield, scenes
    scene = scenes.get("plane")
    b, f, zf = default_setup(scene, (32, 32))
    lfr = render_lightfield(scene, grid=(5, 5), baseline=b, focal_length_px=f, resolution=(32, 32),
                            focus_distance=zf, supersample=2)
    d = float(lfr.disparity[2, 2, 0, 0])
    assert lfr.attrs["disparity_range"][0] == lfr.attrs["disparity_range"][1]
    out = run_plan(STAGE, {"lightfield": NodeView.from_numpy({"lightfield": lfr.lightfield}, lfr.attrs)},
                   Params(steps=33))
    assert out.attrs["disparity_range"] == [d - 1.0, d + 1.0]
    centre = out.arrays["disparity"][2, 2][4:-4, 4:-4]
    # the scene renderer's pixel-scale noise texture at 32^2: measured median error 0.047 px
    assert np.median(np.abs(centre - d)) < 0.1
