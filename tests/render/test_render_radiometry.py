"""Radiometry of the wave camera on holograms of the forward mapping (light field -> hologram -> view).

A scene point given to every view at its corresponding pixel must render with its ray intensity
summed over the image, wherever it lies in the field of view and wherever the camera sits (on a
tile centre, with the sensor shift, or between tiles); a flat light field must render flat.
These pin the pixel integration of :func:`stages.holo.wavecam.pixel_samples`: the earlier box of
the on-axis pixel width read single points 0.84-1.57 and flat fields 0.78-1.5 off axis.
"""

import numpy as np
import pytest

from stages import hologram, render
from stages.contract import NodeView, run_plan
from stages.scene import default_setup, render_lightfield, scenes

RES, GRID = (24, 24), (3, 3)


@pytest.fixture(scope="module")
def plane_lf():
    scene = scenes.get("plane")
    b, f, zf = default_setup(scene, RES)
    lfr = render_lightfield(scene, grid=GRID, baseline=b, focal_length_px=f, resolution=RES, focus_distance=zf)
    return lfr, b


def _node(lfr, lf):
    return NodeView.from_numpy({"lightfield": lf, "depth": lfr.depth, "disparity": lfr.disparity}, lfr.attrs)


@pytest.mark.parametrize("t,s", [(12, 12), (12, 2), (3, 20), (21, 21)])
def test_a_scene_point_renders_with_its_intensity_summed_over_the_image(plane_lf, t, s):
    lfr, b = plane_lf
    d = float(lfr.disparity[0, 0, 0, 0])            # the plane's disparity, px per view step
    lf = np.zeros_like(lfr.lightfield)
    for v in range(GRID[0]):
        for u in range(GRID[1]):
            lf[v, u, int(np.floor(t - d * (v - 1) + 0.5)), int(np.floor(s - d * (u - 1) + 0.5))] = 1.0
    holo = run_plan(hologram.STAGE, {"lightfield": _node(lfr, lf)}, hologram.Params(oversampling=3, evaluator="layered"))
    for view in [(1, 1), (0, 0), (0.5, 0.5)]:
        img = run_plan(render.STAGE, {"hologram": holo}, render.Params(view=view, aperture=b)).arrays["image"][:]
        # measured 0.997-1.000 (a point at the edge loses the part of its spot beyond the image)
        assert img.sum(axis=(0, 1)) == pytest.approx(np.ones(3), abs=0.02), view


def test_a_flat_light_field_renders_flat(plane_lf):
    lfr, b = plane_lf
    lf = np.full_like(lfr.lightfield, 0.5)
    holo = run_plan(hologram.STAGE, {"lightfield": _node(lfr, lf)},
                    hologram.Params(oversampling=2, sets=4, iterations=2, evaluator="layered"))
    t, s = np.indices(RES)
    r = np.hypot(t - (RES[0] - 1) / 2, s - (RES[1] - 1) / 2)
    inner, outer = r < 5, (r > 8) & (r < 11)
    for view in [(1, 1), (0, 0), (0.5, 0.5)]:
        img = run_plan(render.STAGE, {"hologram": holo}, render.Params(view=view, aperture=0.75 * b)).arrays["image"][:]
        g = img.mean(axis=-1) / 0.5
        # ring means of 60-100 px over 8 speckle realisations; measured 0.999-1.006
        assert g[inner].mean() == pytest.approx(1.0, abs=0.02), view
        assert g[outer].mean() == pytest.approx(1.0, abs=0.02), view
