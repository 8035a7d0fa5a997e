"""Named synthetic scenes: ``get(name, **kw)`` and ``names()``.

All scenes sit 1–6.5 m in front of the camera plane (z < 0), are designed for
cameras looking along −z from near the origin with a horizontal field of view
of about 48.5° (tan(fov/2) = 0.45), and fill that field with geometry (a
back wall), so no pixel misses. Each carries ``hints`` (focus distance, working
depth range, target disparity) from which
:func:`stages.scene.lightfield.default_setup` picks the camera parameters:
with the defaults a 9×9 grid of 128² views has disparities within about
±2 px per view step, like the HCI benchmark.

=========== ============================================= =========== =======
name        content                                       depth (m)   Z_f (m)
=========== ============================================= =========== =======
plane       one textured fronto-parallel plane            ``depth``   2.0
lambertian  fronto-parallel planes, a 45° slanted plane,  1.2 – 4.0   2.2
            a sphere, occlusions, a shadow; diffuse
specular    the lambertian geometry with strong Phong     1.2 – 4.0   2.2
            highlights from two point lights by the
            cameras
thin        bars (1–3 px) and wires (~1 px) and an        1.2 – 3.5   2.0
            occlusion edge in front of a textured wall
patches     six grey patches at 1, 2, …, 6 m, lit by a    1.0 – 6.5   2.0
            flash at the origin (falloff test)
two_planes  a near plane covering the left half of a far  1.5 – 3.0   2.0
            plane
=========== ============================================= =========== =======

With the default camera set-up (:func:`stages.scene.lightfield.default_setup`)
the disparity ranges of a 9×9 grid of 128² views are (px per view step):
lambertian and specular [−0.97, +1.80], thin [−1.16, +1.80], patches
[−1.25, +1.80], two_planes [−1.80, +1.80], plane (1.5 m) +0.60.
"""

from __future__ import annotations

import math

from stages.scene.geometry import Plane, Sphere
from stages.scene.lightfield import DEFAULT_FOV
from stages.scene.lights import DirectionalLight, PointLight
from stages.scene.materials import Checker, Material, Noise, Stripes
from stages.scene.render import Scene

_TAN = math.tan(0.5 * DEFAULT_FOV)


def _hints(focus, near, far, max_disparity=1.8):
    return {"fov": DEFAULT_FOV, "focus_distance": focus, "depth_range": [near, far], "max_disparity": max_disparity}


def _wall(depth, material) -> Plane:
    """A fronto-parallel plane covering the whole field of view of every camera near the origin."""
    side = 2.0 * (1.4 * _TAN * depth + 1.0)
    return Plane.fronto(depth, size=(side, side), material=material)


def _tilted(yaw):
    """Unit normal of a plane turned by ``yaw`` radians about the y axis (0 = facing the cameras)."""
    return (math.sin(yaw), 0.0, math.cos(yaw))


def plane(*, depth=1.5, seed=0) -> Scene:
    """One noise-textured fronto-parallel plane at ``depth`` metres (fills the view)."""
    mat = Material(Noise(scale=0.06 * depth, octaves=4, seed=seed))
    return Scene([_wall(depth, mat)], [DirectionalLight((0.0, 0.0, -1.0), 0.7)], ambient=0.3,
                 name="plane", hints=_hints(2.0, 1.0, 4.0))


def _lambertian_geometry(seed, specular=0.0, plane_shininess=20.0, sphere_shininess=60.0):
    def mat(texture, shininess):
        return Material(texture, specular=specular, shininess=shininess)

    return [
        _wall(4.0, mat(Noise(scale=0.3, octaves=5, seed=seed), plane_shininess)),
        Plane.fronto(1.5, size=(0.5, 0.4), center_xy=(-0.35, 0.25),
                     material=mat(Noise(scale=0.08, octaves=4, seed=seed + 1, low=(0.2, 0.1, 0.05),
                                        high=(0.95, 0.8, 0.6)), plane_shininess)),
        Plane.fronto(2.6, size=(0.9, 0.7), center_xy=(0.5, 0.4),
                     material=mat(Checker(0.07, ((0.15, 0.2, 0.3), (0.8, 0.75, 0.6))), plane_shininess)),
        Plane(center=(0.35, -0.45, -2.8), normal=_tilted(math.radians(45.0)), size=(1.2, 0.6),
              material=mat(Noise(scale=0.1, octaves=4, seed=seed + 2, low=(0.05, 0.2, 0.1),
                                 high=(0.7, 0.95, 0.8)), plane_shininess)),
        Sphere(center=(-0.2, -0.15, -2.0), radius=0.3,
               material=mat(Noise(scale=0.06, octaves=3, seed=seed + 3, low=(0.3, 0.05, 0.05),
                                  high=(0.95, 0.7, 0.6)), sphere_shininess)),
        Plane.fronto(1.2, size=(0.12, 0.35), center_xy=(0.25, 0.0),
                     material=mat(Stripes(0.03, math.radians(30.0), ((0.1, 0.1, 0.3), (0.9, 0.9, 0.95))),
                                  plane_shininess)),
    ]


def lambertian(*, seed=0) -> Scene:
    """Textured fronto-parallel planes at 1.2, 1.5, 2.6 and 4 m, a 45° slanted plane, a sphere; diffuse.

    The 1.5 m plane occludes the sphere's top-left, the 1.2 m strip occludes the
    slanted plane and the 2.6 m plane; a directional light casts shadows.
    """
    return Scene(_lambertian_geometry(seed), [DirectionalLight((0.3, -0.5, -1.0), 0.65)], ambient=0.35,
                 shadows=True, name="lambertian", hints=_hints(2.2, 1.2, 4.0))


def specular(*, seed=0) -> Scene:
    """The lambertian geometry with Phong k_s = 1 (n = 80 planes, 50 sphere) under two point lights by the cameras.

    Highlights move between views (view-dependent), the case where matching
    criteria that assume Lambertian surfaces fail.
    """
    # A fronto-parallel plane mirrors a light at (x, y, ~0) to pixel direction ~(x, y)/2:
    # these two put highlights on the 1.5 m and 2.6 m planes, the sphere and the wall.
    # Intensities keep diffuse + highlight below 1 almost everywhere: clipped (saturated) pixels
    # carry no texture, and no matching criterion can recover their depth. With 1.2 / 4.0 / 0.2 and
    # ambient 0.25, 11 % of the pixels clipped (9x9 of 128^2); with these, < 0.5 %, the Phong part
    # still peaking above 0.4 and covering > 10 % of the pixels.
    lights = [PointLight((-0.7, 0.5, 0.1), 0.72), PointLight((1.0, 0.8, 0.1), 2.4),
              DirectionalLight((0.3, -0.5, -1.0), 0.12)]
    return Scene(_lambertian_geometry(seed, specular=1.0, plane_shininess=80.0, sphere_shininess=50.0), lights,
                 ambient=0.12, shadows=True, name="specular", hints=_hints(2.2, 1.2, 4.0))


def thin(*, seed=0) -> Scene:
    """Vertical bars (1–4 cm), horizontal wires (8–15 mm) and a diagonal bar before a wall at 3.5 m.

    At 128² pixels (f_px ≈ 142) the bars are about 1–3 px wide and the wires about 1 px.
    """
    bright = dict(low=(0.55, 0.5, 0.4), high=(1.0, 0.95, 0.85))
    objects = [_wall(3.5, Material(Noise(scale=0.2, octaves=5, seed=seed, low=(0.02, 0.02, 0.05),
                                         high=(0.6, 0.55, 0.6))))]
    for k, (x, width, depth) in enumerate([(-0.45, 0.01, 1.3), (-0.25, 0.02, 1.6), (-0.05, 0.04, 2.0),
                                           (0.2, 0.015, 1.4), (0.42, 0.03, 1.8)]):
        objects.append(Plane.fronto(depth, size=(width, 1.6), center_xy=(x, 0.0),
                                    material=Material(Noise(scale=0.05, octaves=3, seed=seed + 10 + k, **bright))))
    for k, (y, height, depth) in enumerate([(0.3, 0.008, 1.25), (-0.35, 0.015, 1.7)]):
        objects.append(Plane.fronto(depth, size=(2.0, height), center_xy=(0.0, y),
                                    material=Material(Noise(scale=0.05, octaves=3, seed=seed + 20 + k, **bright))))
    diag = math.radians(35.0)
    objects.append(Plane(center=(0.1, 0.1, -2.4), normal=(0.0, 0.0, 1.0), size=(0.02, 1.5),
                         up=(math.sin(diag), math.cos(diag), 0.0),
                         material=Material(Noise(scale=0.05, octaves=3, seed=seed + 30, **bright))))
    # An occluding board with a straight edge in the lower right.
    objects.append(Plane.fronto(1.2, size=(0.6, 0.4), center_xy=(0.5, -0.45),
                                material=Material(Noise(scale=0.04, octaves=4, seed=seed + 40))))
    return Scene(objects, [DirectionalLight((0.2, -0.3, -1.0), 0.6)], ambient=0.35, name="thin",
                 hints=_hints(2.0, 1.2, 3.5))


def patches(*, depths=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0), albedo=0.5, flash=1.0, seed=0) -> Scene:
    """Grey fronto-parallel patches at ``depths`` (m), each 0.22·Z wide (≈ 1/4 of the view), before a dark wall.

    Lit only by a point "flash" of intensity ``flash`` at the origin (no
    ambient), so a patch point of albedo a at distance r from the flash, seen
    at angle θ off its normal, has radiance a·flash·cos θ / r² (for the patch
    centre at direction (x/Z, y/Z) = (ax, ay): r = Z·√(1 + ax² + ay²),
    cos θ = Z / r). Albedo varies by ±2 % (a faint texture).
    The patches sit in a 3 × 2 layout of directions (tan = −0.28, 0, 0.28 by
    +0.15, −0.15) so none hides another from cameras near the origin.
    """
    if len(depths) > 6:
        raise ValueError(f"patches: depths={depths!r} holds at most 6 depths (one per layout slot)")
    slots = [(-0.28, 0.15), (0.0, 0.15), (0.28, 0.15), (-0.28, -0.15), (0.0, -0.15), (0.28, -0.15)]
    objects = [_wall(6.5, Material(0.03))]
    for k, (z, (ax, ay)) in enumerate(zip(depths, slots)):
        tex = Noise(scale=0.02 * z, octaves=2, seed=seed + k, low=0.98 * albedo, high=1.02 * albedo,
                    colored=False, contrast=1.0)
        objects.append(Plane.fronto(z, size=(0.22 * z, 0.22 * z), center_xy=(ax * z, ay * z),
                                    material=Material(tex)))
    return Scene(objects, [PointLight((0.0, 0.0, 0.0), flash)], ambient=0.0, name="patches",
                 hints=_hints(2.0, min(depths), 6.5))


def two_planes(*, near=1.5, far=3.0, seed=0) -> Scene:
    """A plane at ``near`` m covering x < 0 (the left half of the view) in front of one at ``far`` m."""
    if not 0 < near < far:
        raise ValueError(f"two_planes: near={near!r}, far={far!r} must satisfy 0 < near < far (metres)")
    side = 2.0 * (1.4 * _TAN * far + 1.0)
    objects = [_wall(far, Material(Noise(scale=0.15, octaves=5, seed=seed))),
               Plane.fronto(near, size=(side / 2, side), center_xy=(-side / 4, 0.0),
                            material=Material(Noise(scale=0.06, octaves=4, seed=seed + 1, low=(0.1, 0.05, 0.0),
                                                    high=(1.0, 0.9, 0.7))))]
    return Scene(objects, [DirectionalLight((0.0, 0.0, -1.0), 0.6)], ambient=0.35, name="two_planes",
                 hints=_hints(2.0, near, far))


_SCENES = {"plane": plane, "lambertian": lambertian, "specular": specular, "thin": thin,
           "patches": patches, "two_planes": two_planes}


def names() -> list[str]:
    """Names accepted by :func:`get`."""
    return sorted(_SCENES)


def get(name: str, **kw) -> Scene:
    """The named scene, built with keyword options (every scene takes ``seed``)."""
    if name not in _SCENES:
        raise ValueError(f"scene={name!r} is not a named scene; choose one of {names()}")
    try:
        return _SCENES[name](**kw)
    except TypeError as exc:
        raise ValueError(f"scene {name!r}: bad options {kw!r} ({exc})") from None
