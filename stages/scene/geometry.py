"""Scene primitives and their ray intersections: planes (finite rectangles), spheres, triangle meshes.

Every primitive offers the same two vectorised operations:

* ``intersect(origins, dirs) -> (t, aux)`` — ray parameter ``t`` of the
  nearest hit in front of each ray (``inf`` for a miss) for rays
  ``origins + t·dirs``; ``origins`` is (3,) or (N, 3), ``dirs`` (N, 3) and need
  not be unit length. ``aux`` is ``None`` or an (N, 3) array the primitive
  needs to describe its hit (a mesh: triangle index and barycentrics).
* ``surface(points, aux) -> (normals, uv)`` — geometric unit normals (N, 3)
  and texture coordinates (N, 2) in metres at hit points.

Surfaces are two-sided: the renderer flips a normal to face the ray.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stages.scene.materials import Material

#: Hits closer than this ray parameter are ignored (self-intersection guard for shadow rays).
T_MIN = 1e-7
#: Barycentric tolerance of mesh hits, so rays through a shared edge hit one of its triangles.
EDGE_EPS = 1e-12


def _vec3(value, name) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}={value!r} must be a finite 3-vector (x, y, z) in metres")
    return arr


def _unit(value, name) -> np.ndarray:
    arr = _vec3(value, name)
    norm = np.linalg.norm(arr)
    if norm == 0:
        raise ValueError(f"{name}={value!r} must be a non-zero direction")
    return arr / norm


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (N, 3) or (3,) arrays."""
    if a.ndim == 1 and b.ndim == 1:
        return float(a @ b)
    if a.ndim == 1:
        return b @ a
    if b.ndim == 1:
        return a @ b
    return np.einsum("ij,ij->i", a, b)


@dataclass(frozen=True, eq=False)
class Plane:
    """A plane through ``center`` with unit ``normal``, optionally a finite rectangle.

    Parameters
    ----------
    center : (x, y, z)
        A point of the plane (the rectangle's centre), metres.
    normal : (x, y, z)
        Plane normal; (0, 0, 1) faces the cameras (a fronto-parallel plane).
    size : (width, height) or None
        Rectangle extent along the in-plane axes e_u, e_v, metres; ``None``
        for an infinite plane.
    up : (x, y, z)
        Fixes the in-plane axes: e_u = normalise(up × normal), e_v = normal × e_u.
        For normal +z and up +y, e_u = +x and e_v = +y.
    material : Material

    Notes
    -----
    Texture coordinates are ``uv = ((p − center)·e_u, (p − center)·e_v)`` in metres.
    """

    center: tuple = (0.0, 0.0, -1.0)
    normal: tuple = (0.0, 0.0, 1.0)
    size: tuple | None = None
    up: tuple = (0.0, 1.0, 0.0)
    material: Material = field(default_factory=Material)
    #: A plane cannot shadow itself.
    convex = True

    def __post_init__(self):
        c = _vec3(self.center, "Plane.center")
        n = _unit(self.normal, "Plane.normal")
        up = _unit(self.up, "Plane.up")
        eu = np.cross(up, n)
        if np.linalg.norm(eu) < 1e-9:
            raise ValueError(f"Plane.up={self.up!r} must not be parallel to Plane.normal={self.normal!r}")
        eu /= np.linalg.norm(eu)
        ev = np.cross(n, eu)
        if self.size is not None:
            size = tuple(float(s) for s in self.size)
            if len(size) != 2 or not all(s > 0 for s in size):
                raise ValueError(f"Plane.size={self.size!r} must be (width, height) > 0 metres or None")
            object.__setattr__(self, "size", size)
        object.__setattr__(self, "_c", c)
        object.__setattr__(self, "_n", n)
        object.__setattr__(self, "_eu", eu)
        object.__setattr__(self, "_ev", ev)
        object.__setattr__(self, "_frame", np.stack([n, eu, ev], axis=1))

    @classmethod
    def fronto(cls, depth, *, size=None, center_xy=(0.0, 0.0), material=None) -> "Plane":
        """A plane facing the cameras at depth Z = ``depth`` metres (z = −depth)."""
        if not depth > 0:
            raise ValueError(f"depth={depth!r} must be > 0 metres (the scene lies at z < 0)")
        return cls(center=(center_xy[0], center_xy[1], -float(depth)), normal=(0.0, 0.0, 1.0),
                   size=size, material=material or Material())

    def intersect(self, origins, dirs):
        dn, da, db = (dirs @ self._frame).T
        on, oa, ob = ((origins - self._c) @ self._frame).T
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -on / dn
        ok = t > T_MIN  # False for NaN (ray in the plane) and for hits behind the origin
        if self.size is not None:
            ok &= (np.abs(oa + t * da) <= 0.5 * self.size[0]) & (np.abs(ob + t * db) <= 0.5 * self.size[1])
        return np.where(ok & np.isfinite(t), t, np.inf), None

    def surface(self, points, aux=None):
        rel = points - self._c
        uv = np.stack([rel @ self._eu, rel @ self._ev], axis=-1)
        return np.broadcast_to(self._n, points.shape).copy(), uv


@dataclass(frozen=True, eq=False)
class Sphere:
    """A sphere of ``radius`` metres around ``center``.

    Texture coordinates are arc lengths in metres: u = R·atan2(x, z) (azimuth
    from the +z pole facing the cameras), v = R·arccos(y/R) (from the top).
    """

    center: tuple = (0.0, 0.0, -2.0)
    radius: float = 0.5
    material: Material = field(default_factory=Material)
    #: A sphere cannot shadow its own lit side.
    convex = True

    def __post_init__(self):
        object.__setattr__(self, "_c", _vec3(self.center, "Sphere.center"))
        if not self.radius > 0:
            raise ValueError(f"Sphere.radius={self.radius!r} must be > 0 metres")

    def intersect(self, origins, dirs):
        oc = origins - self._c
        a = np.einsum("ij,ij->i", dirs, dirs)
        b = _dot(dirs, oc)
        c = _dot(oc, oc) - self.radius**2
        disc = b * b - a * c
        hit = disc >= 0
        root = np.sqrt(np.where(hit, disc, 0.0))
        t1 = (-b - root) / a
        t2 = (-b + root) / a
        t = np.where(t1 > T_MIN, t1, t2)
        return np.where(hit & (t > T_MIN), t, np.inf), None

    def surface(self, points, aux=None):
        n = (points - self._c) / self.radius
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        r = self.radius
        uv = np.stack([r * np.arctan2(n[:, 0], n[:, 2]), r * np.arccos(np.clip(n[:, 1], -1.0, 1.0))], axis=-1)
        return n, uv


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh with flat (per-face) normals.

    Parameters
    ----------
    vertices : array (n, 3)
        Vertex positions, metres.
    faces : array (m, 3) of int
        Vertex indices of each triangle; the face normal is
        normalise((v1 − v0) × (v2 − v0)).
    material : Material
    uv : array (n, 2), optional
        Per-vertex texture coordinates in metres, interpolated with the
        barycentrics; default the world (x, y) of the hit point.

    Notes
    -----
    Intersections use the Möller–Trumbore test (doi:10.1080/10867651.1997.10487468),
    one triangle at a time over all rays that hit the mesh's bounding sphere;
    meant for meshes of up to a few hundred triangles.
    """

    vertices: object = ()
    faces: object = ()
    material: Material = field(default_factory=Material)
    uv: object = None

    def __post_init__(self):
        v = np.asarray(self.vertices, dtype=np.float64)
        f = np.asarray(self.faces)
        if v.ndim != 2 or v.shape[1] != 3 or not np.all(np.isfinite(v)):
            raise ValueError(f"Mesh.vertices has shape {v.shape}; expected finite (n, 3) metres")
        if f.ndim != 2 or f.shape[1] != 3 or f.size == 0 or not np.issubdtype(f.dtype, np.integer):
            raise ValueError(f"Mesh.faces has shape {f.shape} and dtype {f.dtype}; expected int (m, 3)")
        if f.min() < 0 or f.max() >= len(v):
            raise ValueError(f"Mesh.faces index vertices 0..{len(v) - 1}, got {f.min()}..{f.max()}")
        uv = None if self.uv is None else np.asarray(self.uv, dtype=np.float64)
        if uv is not None and uv.shape != (len(v), 2):
            raise ValueError(f"Mesh.uv has shape {uv.shape}; expected ({len(v)}, 2)")
        tri = v[f]
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        n = np.cross(e1, e2)
        area = np.linalg.norm(n, axis=1)
        if np.any(area == 0):
            raise ValueError(f"Mesh.faces {np.flatnonzero(area == 0).tolist()} are degenerate (zero area)")
        centre = v.mean(axis=0)
        object.__setattr__(self, "_tri", tri)
        object.__setattr__(self, "_e1", e1)
        object.__setattr__(self, "_e2", e2)
        object.__setattr__(self, "_n", n / area[:, None])
        object.__setattr__(self, "_f", f.astype(np.int64))
        object.__setattr__(self, "_uv", uv)
        object.__setattr__(self, "_bound", Sphere(centre, float(np.linalg.norm(v - centre, axis=1).max()) * 1.0001))

    def intersect(self, origins, dirs):
        n_rays = len(dirs)
        t_best = np.full(n_rays, np.inf)
        aux = np.zeros((n_rays, 3))
        t_bound, _ = self._bound.intersect(origins, dirs)
        # A ray starting inside the bounding sphere reports its exit point; keep it too.
        cand = np.flatnonzero(np.isfinite(t_bound))
        if cand.size == 0:
            return t_best, aux
        d = dirs[cand]
        o = origins if origins.ndim == 1 else origins[cand]
        for k in range(len(self._tri)):
            e1, e2 = self._e1[k], self._e2[k]
            p = np.cross(d, e2)
            det = p @ e1
            with np.errstate(divide="ignore", invalid="ignore"):
                inv = 1.0 / det
                s = o - self._tri[k, 0]
                b1 = _dot(s, p) * inv if s.ndim == 2 else (p @ s) * inv
                q = np.cross(s, e1)
                b2 = (d @ q if q.ndim == 1 else np.einsum("ij,ij->i", d, q)) * inv
                t = (q @ e2) * inv
            # A margin of EDGE_EPS in the barycentrics closes the cracks along shared edges.
            ok = ((np.abs(det) > 1e-14) & (b1 >= -EDGE_EPS) & (b2 >= -EDGE_EPS) & (b1 + b2 <= 1 + EDGE_EPS)
                  & (t > T_MIN))
            better = ok & (t < t_best[cand])
            if np.any(better):
                idx = cand[better]
                t_best[idx] = t[better] if np.ndim(t) else t
                aux[idx] = np.stack([np.full(idx.size, k), b1[better], b2[better]], axis=-1)
        return t_best, aux

    def surface(self, points, aux):
        k = aux[:, 0].astype(np.int64)
        n = self._n[k]
        if self._uv is None:
            return n, points[:, :2].copy()
        uvw = self._uv[self._f[k]]
        b1, b2 = aux[:, 1:2], aux[:, 2:3]
        return n, (1 - b1 - b2) * uvw[:, 0] + b1 * uvw[:, 1] + b2 * uvw[:, 2]
