"""Light sources and the Lambertian + Phong shading of surface points.

Intensities are linear RGB in renderer units: a white Lambertian surface
(albedo 1) lit head-on by a :class:`DirectionalLight` of intensity 1, or by
a :class:`PointLight` of intensity 1 at 1 m, has radiance 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stages.scene.geometry import _unit, _vec3
from stages.scene.materials import _rgb


@dataclass(frozen=True)
class PointLight:
    """An isotropic point source at ``position`` (metres); irradiance I·cos θ / r²."""

    position: tuple = (0.0, 0.0, 0.0)
    intensity: object = 1.0

    def __post_init__(self):
        object.__setattr__(self, "position", tuple(_vec3(self.position, "PointLight.position")))
        object.__setattr__(self, "intensity", _rgb(self.intensity, "PointLight.intensity"))

    def incident(self, points):
        """Unit directions to the light (N, 3), distances (N,), irradiance at normal incidence (N, 3)."""
        to = np.asarray(self.position) - points
        dist = np.linalg.norm(to, axis=-1)
        safe = np.maximum(dist, 1e-12)
        return to / safe[:, None], dist, np.asarray(self.intensity) / (safe**2)[:, None]


@dataclass(frozen=True)
class DirectionalLight:
    """A distant source whose light travels along ``direction``; irradiance I·cos θ."""

    direction: tuple = (0.0, 0.0, -1.0)
    intensity: object = 1.0

    def __post_init__(self):
        object.__setattr__(self, "direction", tuple(_unit(self.direction, "DirectionalLight.direction")))
        object.__setattr__(self, "intensity", _rgb(self.intensity, "DirectionalLight.intensity"))

    def incident(self, points):
        n = len(points)
        to = np.broadcast_to(-np.asarray(self.direction), (n, 3))
        return to, np.full(n, np.inf), np.broadcast_to(np.asarray(self.intensity), (n, 3))


def shade(points, normals, to_viewer, albedo, material, lights, ambient, occluded=None):
    """Diffuse and specular radiance of surface points.

    Parameters
    ----------
    points, normals, to_viewer : ndarray (N, 3)
        Hit points (metres), unit normals facing the viewer, unit directions
        from the point to the viewer.
    albedo : ndarray (N, 3)
        Lambertian albedo.
    material : Material
        Supplies the Phong ``specular`` k_s and ``shininess`` n.
    lights : sequence of PointLight / DirectionalLight
    ambient : RGB
        Ambient irradiance added to every light's cos θ term.
    occluded : callable, optional
        ``occluded(points, to_light, distance) -> bool (N,)``: shadow test.

    Returns
    -------
    diffuse, specular : ndarray (N, 3)
        ``diffuse = albedo·(ambient + Σ E_i max(0, n·l_i))`` and
        ``specular = k_s·Σ E_i max(0, r_i·v)^n`` over lights in front of the
        surface, with r_i = 2(n·l_i)n − l_i the mirror direction of l_i.

    Notes
    -----
    Phong's model (doi:10.1145/360825.360839); the thesis uses it for its
    synthetic scenes' view-dependent highlights (Sect. 6.3.1 test scenes).
    """
    irradiance = np.broadcast_to(np.asarray(ambient, dtype=np.float64), points.shape).copy()
    specular = np.zeros(points.shape)
    ks = np.asarray(material.specular)
    for light in lights:
        to_light, dist, e = light.incident(points)
        cos = np.einsum("ij,ij->i", normals, to_light)
        lit = cos > 0
        if occluded is not None and np.any(lit):
            idx = np.flatnonzero(lit)
            lit[idx[occluded(points[idx], to_light[idx], dist[idx])]] = False
        cos = np.where(lit, cos, 0.0)
        irradiance += e * cos[:, None]
        if material.is_specular:
            mirror = 2.0 * cos[:, None] * normals - to_light
            rv = np.clip(np.einsum("ij,ij->i", mirror, to_viewer), 0.0, None)
            lobe = np.where(lit, rv**material.shininess, 0.0)
            specular += e * (ks * lobe[:, None])
    return albedo * irradiance, specular
