"""Ray-caster geometry against analytic projections, depths and occlusion order."""

import numpy as np
import pytest

from stages.scene import Material, Mesh, PinholeCamera, Plane, Scene, Sphere, render
from stages.scene.lights import DirectionalLight

F = 60.0
RES = (40, 48)


def _scene(*objects):
    return Scene(objects, [DirectionalLight((0, 0, -1), 1.0)], ambient=0.0)


def _centre_cam(**kw):
    return PinholeCamera((0, 0, 0), (0, 0, -1), (0, 1, 0), F, RES, **kw)


def test_fronto_rectangle_hits_exactly_its_analytic_projection():
    # Rectangle 0.4 x 0.3 m centred at (0.1, -0.05) at Z = 2: pixel (t, s) sees it iff
    # its ray x/Z = (s - cs)/f, y/Z = -(t - ct)/f lands inside.
    rect = Plane.fronto(2.0, size=(0.4, 0.3), center_xy=(0.1, -0.05))
    r = render(_scene(rect), _centre_cam())
    t, s = np.mgrid[0:RES[0], 0:RES[1]]
    x = (s - (RES[1] - 1) / 2) / F * 2.0
    y = -(t - (RES[0] - 1) / 2) / F * 2.0
    inside = (np.abs(x - 0.1) <= 0.2) & (np.abs(y + 0.05) <= 0.15)
    np.testing.assert_array_equal(r.hit, inside)
    # Depth along the optical axis is Z exactly (float32 rounding).
    np.testing.assert_allclose(r.depth[inside], 2.0, rtol=1e-7)
    assert np.all(np.isinf(r.depth[~inside]))


def test_sphere_silhouette_and_nearest_depth():
    c, radius = np.array([0.1, 0.05, -3.0]), 0.5
    r = render(_scene(Sphere(c, radius)), _centre_cam())
    d = _centre_cam().rays().reshape(-1, 3)
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    # Distance from the centre to each ray line (rays start at the origin).
    dist = np.linalg.norm(c - (u @ c)[:, None] * u, axis=1).reshape(RES)
    clear = np.abs(dist - radius) > 1e-6
    np.testing.assert_array_equal(r.hit[clear], (dist <= radius)[clear])
    # Every hit lies on the sphere; the depth is its -z coordinate.
    p = r.position[r.hit].astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(p - c, axis=1), radius, atol=1e-6)
    np.testing.assert_allclose(r.depth[r.hit], -p[:, 2], rtol=1e-6)
    assert r.depth[r.hit].min() >= 3.0 - radius - 1e-6
    # Normals are radial.
    np.testing.assert_allclose(r.normal[r.hit], (p - c) / radius, atol=1e-5)


def test_general_camera_positions_project_back_to_their_pixels():
    cam = PinholeCamera((0.3, -0.2, 0.5), (-0.1, 0.2, -2.5), (0.1, 1, 0), F, RES, principal_point=(20.3, 22.1))
    slanted = Plane((0.0, 0.0, -2.5), (0.4, -0.2, 1.0), size=(3, 3))
    r = render(_scene(slanted), cam)
    assert r.hit.mean() > 0.5
    t, s = np.mgrid[0:RES[0], 0:RES[1]]
    pt, ps, pz = cam.project(r.position[r.hit].astype(np.float64))
    np.testing.assert_allclose(pt, t[r.hit], atol=1e-3)
    np.testing.assert_allclose(ps, s[r.hit], atol=1e-3)
    np.testing.assert_allclose(pz, r.depth[r.hit], rtol=1e-6)
    n = np.array([0.4, -0.2, 1.0]) / np.linalg.norm([0.4, -0.2, 1.0])
    np.testing.assert_allclose((r.position[r.hit] - np.array([0, 0, -2.5])) @ n, 0.0, atol=1e-5)


@pytest.mark.parametrize("order", [(0, 1, 2), (2, 1, 0), (1, 2, 0)])
def test_occlusion_nearest_surface_wins_whatever_the_order(order):
    objs = [Plane.fronto(3.0, size=(4, 4), material=Material(0.2)),
            Plane.fronto(2.0, size=(0.5, 0.5), material=Material(0.5)),
            Sphere((0.0, 0.0, -1.5), 0.1, material=Material(0.9))]
    # Principal point on pixel (20, 24): that pixel's ray is the optical axis.
    r = render(_scene(*[objs[i] for i in order]), _centre_cam(principal_point=(24.0, 20.0)))
    centre = (20, 24)
    assert r.depth[centre] == pytest.approx(1.4, abs=1e-6)
    assert r.albedo[centre][0] == pytest.approx(0.9)
    assert r.depth[0, 0] == pytest.approx(3.0)
    # A pixel seeing the 2 m plane beside the sphere.
    s_plane = int(round(24 + F * 0.18 / 2.0))
    assert r.depth[centre[0], s_plane] == pytest.approx(2.0)
    assert objs[order[r.primitive[centre]]] is objs[2]


def test_mesh_square_renders_like_the_equal_plane():
    verts = [(-0.3, -0.2, -2.0), (0.3, -0.2, -2.0), (0.3, 0.2, -2.0), (-0.3, 0.2, -2.0)]
    mesh = Mesh(verts, [(0, 1, 2), (0, 2, 3)])
    plane = Plane.fronto(2.0, size=(0.6, 0.4))
    rm, rp = render(_scene(mesh), _centre_cam()), render(_scene(plane), _centre_cam())
    np.testing.assert_array_equal(rm.hit, rp.hit)
    np.testing.assert_allclose(rm.depth[rm.hit], 2.0, rtol=1e-7)
    np.testing.assert_allclose(rm.normal[rm.hit], np.broadcast_to([0.0, 0.0, 1.0], (rm.hit.sum(), 3)))


def test_mesh_slanted_triangle_depth_is_its_plane():
    verts = np.array([(-0.5, -0.4, -2.0), (0.6, -0.3, -3.0), (0.0, 0.5, -2.5)])
    r = render(_scene(Mesh(verts, [(0, 1, 2)])), _centre_cam())
    n = np.cross(verts[1] - verts[0], verts[2] - verts[0])
    p = r.position[r.hit].astype(np.float64)
    assert r.hit.sum() > 100
    np.testing.assert_allclose((p - verts[0]) @ n, 0.0, atol=1e-5)


def test_supersampling_gives_edge_coverage():
    # A white rectangle whose left edge cuts pixel column s0 (spanning s0 - 0.5 .. s0 + 0.5) at s0 - 0.2.
    z = 2.0
    cs = (RES[1] - 1) / 2
    s0 = 30
    x_edge = (s0 - 0.2 - cs) / F * z
    rect = Plane((x_edge + 1.0, 0, -z), (0, 0, 1), size=(2.0, 2.0), material=Material(1.0))
    r = render(_scene(rect), _centre_cam(), supersample=10)
    # Sub-columns sit at offsets -0.45, -0.35, ..., 0.45: 7 of 10 lie right of the edge.
    assert r.rgb[20, s0, 0] == pytest.approx(0.7, abs=1e-6)
    assert r.rgb[20, s0 + 1, 0] == pytest.approx(1.0)
    assert r.rgb[20, s0 - 1, 0] == pytest.approx(0.0)


def test_bad_geometry_is_refused():
    with pytest.raises(ValueError, match="Plane.size"):
        Plane.fronto(2.0, size=(0.0, 1.0))
    with pytest.raises(ValueError, match="depth"):
        Plane.fronto(-1.0)
    with pytest.raises(ValueError, match="Sphere.radius"):
        Sphere((0, 0, -1), -0.1)
    with pytest.raises(ValueError, match="degenerate"):
        Mesh([(0, 0, -1), (1, 0, -1), (2, 0, -1)], [(0, 1, 2)])
    with pytest.raises(ValueError, match="Mesh.faces"):
        Mesh([(0, 0, -1), (1, 0, -1), (0, 1, -1)], [(0, 1, 3)])
    with pytest.raises(ValueError, match="up"):
        PinholeCamera((0, 0, 0), (0, 1, 0), (0, 1, 0), 10.0, (4, 4))
    with pytest.raises(ValueError, match="focal_length_px"):
        PinholeCamera(focal_length_px=0.0)
    with pytest.raises(ValueError, match="Scene.objects"):
        Scene([])


def test_compiled_caster_agrees_with_the_primitives_numpy_definitions():
    from stages.scene.render import _occluded, intersect

    rng = np.random.default_rng(7)
    objs = [Plane.fronto(3.0, size=(2, 1.5)), Plane((0.2, 0.1, -2.0), (0.3, 0.2, 1.0), size=None),
            Sphere((0.1, -0.2, -2.5), 0.4), Sphere((-0.4, 0.3, -1.5), 0.2),
            Mesh([(-0.5, -0.5, -1.8), (0.5, -0.4, -2.2), (0.0, 0.6, -2.0)], [(0, 1, 2)])]
    scene = _scene(*objs)
    origins = rng.uniform(-0.3, 0.3, (4000, 3))
    dirs = rng.normal(size=(4000, 3)) * [0.4, 0.4, 1.0] - [0, 0, 1.0]
    t, index, _ = intersect(scene, origins, dirs)
    per_object = np.stack([o.intersect(origins, dirs)[0] for o in objs])
    # Same formulas, evaluated in another order: equal to a few ulp.
    np.testing.assert_allclose(t, per_object.min(axis=0), rtol=1e-12)
    hit = np.isfinite(t)
    np.testing.assert_array_equal(index[hit], per_object.argmin(axis=0)[hit])
    assert np.all(index[~hit] == -1) and 0.2 < hit.mean() < 1.0
    # Any-hit shadow test: blocked iff some object other than a convex `skip` lies before `dist`.
    dist = rng.uniform(0.5, 4.0, 4000)
    for skip in (0, 2, 4):
        others = [k for k in range(len(objs)) if not (k == skip and k != 4)]
        expected = (per_object[others] < dist).any(axis=0)
        np.testing.assert_array_equal(_occluded(scene, skip)(origins, dirs, dist), expected)
