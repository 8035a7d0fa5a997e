"""Shading against the cosine law, the 1/r² falloff, Phong's mirror direction, shadows and textures."""

import math

import numpy as np
import pytest

from stages.scene import (Checker, Constant, DirectionalLight, Material, Noise, PinholeCamera, Plane, PointLight,
                          Scene, Sphere, Stripes, render)
from stages.scene import scenes
from stages.scene.lights import shade

F = 50.0
RES = (33, 33)
CAM = PinholeCamera((0, 0, 0), (0, 0, -1), (0, 1, 0), F, RES)


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 60.0, 85.0, 120.0])
def test_lambertian_radiance_follows_the_cosine_law(angle_deg):
    # Light arriving at `angle` from the normal of a fronto-parallel plane (albedo 0.6, I = 0.9).
    a = math.radians(angle_deg)
    light = DirectionalLight((math.sin(a), 0.0, -math.cos(a)), 0.9)
    r = render(Scene([Plane.fronto(2.0, size=(5, 5), material=Material(0.6))], [light], ambient=0.05), CAM)
    expected = 0.6 * (0.05 + 0.9 * max(math.cos(a), 0.0))
    np.testing.assert_allclose(r.rgb, expected, rtol=1e-6)


def test_point_light_irradiance_falls_off_as_cos_over_r_squared():
    light = PointLight((0.0, 0.0, 0.0), 2.0)
    r = render(Scene([Plane.fronto(1.5, size=(5, 5), material=Material(0.5))], [light]), CAM)
    p = r.position.astype(np.float64)
    dist = np.linalg.norm(p, axis=-1)
    expected = 0.5 * 2.0 * (1.5 / dist) / dist**2
    np.testing.assert_allclose(r.rgb[..., 1], expected, rtol=1e-5)


def test_phong_lobe_peaks_in_the_mirror_direction():
    n = np.array([[0.0, 0.0, 1.0]])
    to_light = np.array([math.sin(0.4), 0.0, math.cos(0.4)])
    mat = Material(0.0, specular=0.7, shininess=50.0)
    light = DirectionalLight(-to_light, 1.5)
    angles = np.linspace(-1.2, 1.2, 241)
    views = np.stack([np.sin(angles), np.zeros_like(angles), np.cos(angles)], axis=-1)
    _, spec = shade(np.zeros((len(angles), 3)), np.repeat(n, len(angles), 0), views,
                    np.zeros((len(angles), 3)), mat, [light], 0.0)
    # Mirror of the light direction about +z is at angle -0.4; there k_s·E·1.
    assert angles[np.argmax(spec[:, 0])] == pytest.approx(-0.4, abs=1e-9)
    assert spec[:, 0].max() == pytest.approx(0.7 * 1.5)
    # Off the mirror direction the lobe is cos(delta)^n.
    k = np.argmin(np.abs(angles - (-0.4 + 0.2)))
    assert spec[k, 0] == pytest.approx(1.05 * math.cos(angles[k] + 0.4) ** 50, rel=1e-9)


def test_rendered_highlight_on_a_plane_sits_at_the_mirror_point():
    # Camera at the origin, point light at L: the highlight on the plane z = -Z is where the ray to
    # L mirrored in the plane, L' = (Lx, Ly, -2Z - Lz), crosses the plane.
    z, light_pos = 2.0, np.array([0.5, -0.3, 0.2])
    mat = Material(0.1, specular=1.0, shininess=400.0)
    scene = Scene([Plane.fronto(z, size=(6, 6), material=mat)], [PointLight(light_pos, 1.0)])
    cam = PinholeCamera((0, 0, 0), (0, 0, -1), (0, 1, 0), 100.0, (81, 81))
    r = render(scene, cam)
    mirrored = np.array([light_pos[0], light_pos[1], -2 * z - light_pos[2]])
    p_star = mirrored * z / (2 * z + light_pos[2])
    t_star, s_star, _ = cam.project(p_star[None])
    spec = r.specular[..., 0]
    t_max, s_max = np.unravel_index(np.argmax(spec), spec.shape)
    assert abs(t_max - t_star[0]) <= 1.0 and abs(s_max - s_star[0]) <= 1.0


def test_shadowed_point_gets_ambient_only():
    blocker = Plane.fronto(1.0, size=(0.2, 0.2), material=Material(0.0))
    floor = Plane.fronto(2.0, size=(5, 5), material=Material(0.8))
    light = DirectionalLight((0, 0, -1), 1.0)
    r = render(Scene([blocker, floor], [light], ambient=0.1, shadows=True), CAM)
    # The pixel column beside the blocker: the floor there is lit, straight behind it in shadow.
    # Seen from the camera the blocker covers |x/Z| <= 0.1; its shadow on the floor covers |x| <= 0.1 m,
    # i.e. |x/Z| <= 0.05, hidden behind it. So every visible floor pixel is lit ...
    floor_px = r.primitive == 1
    np.testing.assert_allclose(r.rgb[floor_px][:, 0], 0.8 * 1.1, rtol=1e-6)
    # ... and tilting the light throws the shadow into view: light travelling along (0.3, 0, -1)
    # reaches floor point (x, -2) past (x - 0.3, -1), which the blocker covers for 0.2 <= x <= 0.4.
    oblique = DirectionalLight((0.3, 0.0, -1.0), 1.0)
    r = render(Scene([blocker, floor], [oblique], ambient=0.1, shadows=True), CAM)
    cos = 1.0 / math.sqrt(1.09)
    for s_px in (22, 23, 24, 25, 27, 28, 29, 30):  # right of the blocker's image, off the shadow's edges
        x = (s_px - 16) / F * 2.0
        expected = 0.8 * 0.1 if 0.2 <= x <= 0.4 else 0.8 * (0.1 + cos)
        assert r.rgb[16, s_px, 0] == pytest.approx(expected, rel=1e-5), (s_px, x)


def test_textures_checker_stripes_noise():
    uv = np.array([[0.05, 0.05], [0.15, 0.05], [0.15, 0.15], [-0.05, 0.05]])
    c = Checker(0.1, ((0, 0, 0), (1, 1, 1)))(uv)
    np.testing.assert_array_equal(c[:, 0], [0, 1, 0, 1])
    st = Stripes(0.2, 0.0, ((0, 0, 0), (1, 1, 1)))(np.array([[0.0, 0.3], [0.1, 0.0], [0.05, 0.0]]))
    np.testing.assert_allclose(st[:, 0], [1.0, 0.0, 0.5], atol=1e-12)
    np.testing.assert_array_equal(Constant((0.1, 0.2, 0.3))(uv)[2], [0.1, 0.2, 0.3])
    pts = np.random.default_rng(0).uniform(-3, 3, (5000, 2))
    a, b = Noise(scale=0.1, seed=3)(pts), Noise(scale=0.1, seed=3)(pts)
    np.testing.assert_array_equal(a, b)
    assert a.min() >= 0.05 - 1e-12 and a.max() <= 0.95 + 1e-12 and a.std() > 0.15
    assert not np.allclose(Noise(scale=0.1, seed=4)(pts), a)
    # Continuous: two points 1e-6 m apart differ by less than 1e-3.
    assert np.abs(Noise(scale=0.1, seed=3)(pts + 1e-6) - a).max() < 1e-3


def test_sphere_texture_and_shading_are_finite_everywhere():
    mat = Material(Noise(scale=0.05), specular=0.5, shininess=10.0)
    r = render(Scene([Sphere((0, 0, -2.0), 0.6, mat)], [PointLight((1, 1, 0), 3.0)], ambient=0.1), CAM,
               supersample=2)
    assert np.all(np.isfinite(r.rgb)) and r.rgb.min() >= 0 and r.rgb.max() <= 1
    assert r.specular.max() > 0


def test_bad_material_and_light_values_are_refused():
    with pytest.raises(ValueError, match="shininess"):
        Material(0.5, shininess=0.0)
    with pytest.raises(ValueError, match="Material.specular"):
        Material(0.5, specular=-1.0)
    with pytest.raises(ValueError, match="PointLight.intensity"):
        PointLight((0, 0, 0), (1.0, float("nan"), 1.0))
    with pytest.raises(ValueError, match="DirectionalLight.direction"):
        DirectionalLight((0, 0, 0))
    with pytest.raises(ValueError, match="Checker.size"):
        Checker(0.0)


def test_mesh_occluder_casts_the_same_shadow_as_the_equal_plane():
    from stages.scene import Mesh

    floor = Plane.fronto(2.0, size=(5, 5), material=Material(0.8))
    square = [(-0.1, -0.1, -1.0), (0.1, -0.1, -1.0), (0.1, 0.1, -1.0), (-0.1, 0.1, -1.0)]
    mesh = Mesh(square, [(0, 1, 2), (0, 2, 3)], material=Material(0.0))
    plane = Plane.fronto(1.0, size=(0.2, 0.2), material=Material(0.0))
    light = [DirectionalLight((0.3, 0.0, -1.0), 1.0)]
    with_mesh = render(Scene([mesh, floor], light, ambient=0.1, shadows=True), CAM)
    with_plane = render(Scene([plane, floor], light, ambient=0.1, shadows=True), CAM)
    np.testing.assert_allclose(with_mesh.rgb, with_plane.rgb, atol=1e-6)
    assert np.isclose(with_mesh.rgb[..., 0], 0.08).sum() > 10  # the shadow is in view


def test_mesh_uv_texture_coordinates_are_interpolated():
    from stages.scene import Mesh

    verts = [(-0.5, -0.5, -2.0), (0.5, -0.5, -2.0), (0.5, 0.5, -2.0), (-0.5, 0.5, -2.0)]
    uv = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    # Stripes along u with period 2 (in uv units): albedo = (1 + cos(pi·u))/2 → 1 at u = 0, 0 at u = 1.
    mat = Material(Stripes(2.0, 0.0, ((0, 0, 0), (1, 1, 1))))
    r = render(Scene([Mesh(verts, [(0, 1, 2), (0, 2, 3)], material=mat, uv=uv)], [], ambient=1.0), CAM)
    x = r.position[r.hit][:, 0].astype(np.float64)
    np.testing.assert_allclose(r.albedo[r.hit][:, 0], 0.5 * (1 + np.cos(np.pi * (x + 0.5))), atol=1e-5)


def test_compiled_shader_agrees_with_the_numpy_definition():
    # `lights.shade` (numpy, any light type, any occluder) is the definition; scenes of planes, spheres,
    # point and directional lights take the compiled loop. Force the numpy path and compare.
    scene = scenes.get("specular")
    assert scene._lights is not None
    reference = Scene(scene.objects, scene.lights, scene.ambient, scene.background, scene.shadows)
    object.__setattr__(reference, "_lights", None)
    cam = PinholeCamera((0.02, -0.01, 0), (0, 0, -1), (0, 1, 0), 40.0, (32, 32))
    fast, slow = render(scene, cam), render(reference, cam)
    np.testing.assert_allclose(fast.rgb, slow.rgb, atol=1e-6)
    np.testing.assert_allclose(fast.specular, slow.specular, atol=1e-6)
    assert fast.specular.max() > 0.1 and (fast.rgb < 0.3).mean() > 0.05  # highlights and shadows present
