"""The light-field camera grid and disparity convention of the team brief, and the named scenes."""

import numpy as np
import pytest

from stages.scene import Material, Noise, Plane, Scene, default_setup, render_lightfield, scenes, view_camera
from stages.scene.lightfield import lightfield_depth
from stages.scene.lights import DirectionalLight

GRID, RES = (5, 5), (32, 32)


def _plane_scene(z):
    mat = Material(Noise(scale=0.05, octaves=3, seed=1))
    return Scene([Plane.fronto(z, size=(8, 8), material=mat)], [DirectionalLight((0, 0, -1), 0.8)], ambient=0.2)


@pytest.mark.parametrize("z, zf", [(1.25, 2.5), (3.0, 2.0), (2.0, 2.0)])
def test_fronto_plane_disparity_is_f_b_inverse_depth_difference(z, zf):
    f, b = 40.0, 0.05
    lf = render_lightfield(_plane_scene(z), grid=GRID, baseline=b, focal_length_px=f, resolution=RES,
                           focus_distance=zf)
    expected = f * b * (1 / z - 1 / zf)
    np.testing.assert_allclose(lf.disparity, expected, atol=1e-6)
    np.testing.assert_allclose(lf.depth, z, rtol=1e-7)
    assert lf.attrs["disparity_range"] == pytest.approx([expected, expected], abs=1e-6)
    assert lf.attrs["grid"] == list(GRID) and lf.attrs["resolution"] == list(RES)
    assert lf.attrs["baseline"] == b and lf.attrs["focal_length_px"] == f and lf.attrs["focus_distance"] == zf
    assert lf.lightfield.shape == GRID + RES + (3,) and lf.lightfield.dtype == np.float32


@pytest.mark.parametrize("d, b", [(1.0, 0.05), (2.0, 0.1), (-1.0, 0.1)])
def test_view_equals_centre_view_shifted_by_d_times_view_offset(d, b):
    # Choose Z so that the disparity is an integer d: view (v, u) must equal the centre view
    # shifted by d·(uc − u) columns and d·(vc − v) rows, pixel for pixel.
    f, zf = 40.0, 2.0
    z = 1.0 / (d / (f * b) + 1.0 / zf)
    lf = render_lightfield(_plane_scene(z), grid=GRID, baseline=b, focal_length_px=f, resolution=RES,
                           focus_distance=zf)
    centre = lf.lightfield[2, 2]
    m = 5  # margin larger than the largest shift, 2·|d|
    for v, u in [(0, 0), (0, 4), (3, 1), (4, 4), (2, 0)]:
        ds, dt = int(d * (2 - u)), int(d * (2 - v))
        view = lf.lightfield[v, u]
        # view[t, s] == centre[t - dt, s - ds]
        np.testing.assert_allclose(view[m:-m, m:-m], centre[m - dt:RES[0] - m - dt, m - ds:RES[1] - m - ds],
                                   atol=2e-6)


def test_projection_of_points_follows_the_disparity_convention():
    f, b, zf, grid, res = 37.0, 0.03, 1.7, (4, 6), (30, 44)
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-0.5, 0.5, 20), rng.uniform(-0.5, 0.5, 20), -rng.uniform(0.6, 5.0, 20)])
    kw = dict(grid=grid, baseline=b, focal_length_px=f, resolution=res, focus_distance=zf)
    vc, uc = (grid[0] - 1) / 2, (grid[1] - 1) / 2
    # Centre view: the unshifted camera at the origin (a virtual view for an even grid).
    tc = (res[0] - 1) / 2 - f * pts[:, 1] / -pts[:, 2]
    sc = (res[1] - 1) / 2 + f * pts[:, 0] / -pts[:, 2]
    d = f * b * (1 / -pts[:, 2] - 1 / zf)
    for v, u in np.ndindex(*grid):
        t, s, depth = view_camera(v, u, **kw).project(pts)
        np.testing.assert_allclose(s, sc + d * (uc - u), atol=1e-9)
        np.testing.assert_allclose(t, tc + d * (vc - v), atol=1e-9)
        np.testing.assert_allclose(depth, -pts[:, 2], atol=1e-12)


def test_supersampled_render_keeps_exact_geometry():
    lf1 = render_lightfield(_plane_scene(1.5), grid=(3, 3), baseline=0.05, focal_length_px=40.0,
                            resolution=RES, focus_distance=2.0)
    lf3 = render_lightfield(_plane_scene(1.5), grid=(3, 3), baseline=0.05, focal_length_px=40.0,
                            resolution=RES, focus_distance=2.0, supersample=3)
    np.testing.assert_array_equal(lf1.disparity, lf3.disparity)
    # Box filtering smooths the texture a little but keeps its mean.
    assert abs(lf3.lightfield.mean() - lf1.lightfield.mean()) < 0.01
    assert lf3.lightfield.std() < lf1.lightfield.std()
    assert lf3.attrs["supersample"] == 3


def test_bad_lightfield_parameters_are_refused():
    sc = _plane_scene(1.5)
    kw = dict(grid=(3, 3), baseline=0.05, focal_length_px=40.0, resolution=(8, 8), focus_distance=2.0)
    for name, bad in [("baseline", 0.0), ("focal_length_px", -1.0), ("focus_distance", 0.0), ("grid", (0, 3)),
                      ("resolution", (8,))]:
        with pytest.raises(ValueError, match=name):
            render_lightfield(sc, **{**kw, name: bad})
    with pytest.raises(ValueError, match="supersample"):
        render_lightfield(sc, **kw, supersample=0)


@pytest.mark.parametrize("name", scenes.names())
def test_named_scene_depths_and_disparities_are_hci_like(name):
    sc = scenes.get(name)
    res = (128, 128)
    b, f, zf = default_setup(sc, res)
    depth = lightfield_depth(sc, grid=(9, 9), baseline=b, focal_length_px=f, resolution=res, focus_distance=zf)
    near, far = sc.hints["depth_range"]
    assert np.all(np.isfinite(depth)), "every pixel of every view sees geometry"
    assert depth.min() >= near - 1e-6 and depth.max() <= far + 1e-6
    d = f * b * (1 / depth - 1 / zf)
    assert np.abs(d).max() <= 2.0 + 1e-6
    if name != "plane":
        assert d.max() - d.min() > 1.0  # a usable spread of disparities


def test_named_scene_contents():
    res = (64, 64)
    # patches: each patch covers a measurable area at its own depth.
    sc = scenes.get("patches")
    b, f, zf = default_setup(sc, res)
    depth = lightfield_depth(sc, grid=(1, 1), baseline=b, focal_length_px=f, resolution=res, focus_distance=zf)[0, 0]
    for z in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0):
        assert np.sum(np.isclose(depth, z)) >= 100, z
    # two_planes: the left half is near, the right half far.
    sc = scenes.get("two_planes", near=1.2, far=2.5)
    depth = lightfield_depth(sc, grid=(1, 1), baseline=0.01, focal_length_px=f, resolution=res,
                             focus_distance=2.0)[0, 0]
    assert np.all(np.isclose(depth[:, :31], 1.2)) and np.all(np.isclose(depth[:, 33:], 2.5))
    # plane: one depth.
    sc = scenes.get("plane", depth=2.7)
    depth = lightfield_depth(sc, grid=(3, 3), baseline=0.05, focal_length_px=f, resolution=res, focus_distance=2.0)
    np.testing.assert_allclose(depth, 2.7, rtol=1e-7)
    # specular: highlights exist and move between views; lambertian has none.
    sc = scenes.get("specular")
    b, f, zf = default_setup(sc, res)
    lf = render_lightfield(sc, grid=(3, 3), baseline=b, focal_length_px=f, resolution=res, focus_distance=zf)
    assert lf.specular.max() > 0.3 and (lf.specular > 0.05).mean() > 0.02
    assert not np.allclose(lf.specular[1, 0], lf.specular[1, 2], atol=0.05)
    assert scenes.get("lambertian").objects[1].material.is_specular is False
    with pytest.raises(ValueError, match="choose one of"):
        scenes.get("nope")
    with pytest.raises(ValueError, match="bad options"):
        scenes.get("plane", colour="red")


def test_patches_radiance_follows_the_flash_falloff():
    from stages.scene import PinholeCamera, render

    cam = PinholeCamera((0, 0, 0), (0, 0, -1), (0, 1, 0), 71.0, (64, 64))
    r = render(scenes.get("patches", albedo=0.4, flash=2.0), cam)
    slots = [(-0.28, 0.15), (0.0, 0.15), (0.28, 0.15), (-0.28, -0.15), (0.0, -0.15), (0.28, -0.15)]
    for z, (ax, ay) in zip(range(1, 7), slots):
        t, s, _ = cam.project(np.array([[ax * z, ay * z, -z]]))
        pix = int(round(t[0])), int(round(s[0]))
        assert r.depth[pix] == pytest.approx(z)
        p = r.position[pix].astype(np.float64)
        dist = np.linalg.norm(p)
        expected = 0.4 * 2.0 * (z / dist) / dist**2
        # Albedo within ±2 % of its nominal value.
        assert r.rgb[pix][0] == pytest.approx(expected, rel=0.021)


def test_default_setup_of_a_scene_without_hints():
    sc = _plane_scene(2.0)
    with pytest.raises(ValueError, match="pass focus_distance"):
        default_setup(sc, (32, 48))
    with pytest.raises(ValueError, match="pass baseline"):
        default_setup(sc, (32, 48), focus_distance=2.5)
    b, f, zf = default_setup(sc, (32, 48), focus_distance=2.5, baseline=0.01)
    # f_px = (w/2)/tan(fov/2) with tan(fov/2) = 0.45.
    assert (b, zf) == (0.01, 2.5) and f == pytest.approx(24 / 0.45)
    # With hints, the baseline puts the largest |disparity| of the depth range at max_disparity.
    sc = scenes.get("lambertian")
    b, f, zf = default_setup(sc, (64, 64))
    near, far = sc.hints["depth_range"]
    assert max(abs(f * b * (1 / near - 1 / zf)), abs(f * b * (1 / far - 1 / zf))) == pytest.approx(1.8)
