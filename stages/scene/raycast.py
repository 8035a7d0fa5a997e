"""Compiled (numba) kernels of the ray caster: nearest hit, any-hit shadow tests, shading.

The readable definitions are the primitives' ``intersect`` methods in
:mod:`stages.scene.geometry` and :func:`stages.scene.lights.shade`; these
loops compute the same quantities (same formulas, float64) over all rays and
all planes and spheres of a scene in one pass, without temporaries (tests
check they agree). Meshes, other primitives and other light types use the
numpy definitions.
"""

from __future__ import annotations

import numba
import numpy as np

from stages.scene.geometry import T_MIN, Plane, Sphere

_JIT = dict(nopython=True, nogil=True, cache=True)


def pack(objects):
    """Plane rows [c, n, e_u, e_v, half_w, half_h] (14) and sphere rows [c, r] (4), with their object indices."""
    planes, plane_ids, spheres, sphere_ids = [], [], [], []
    for k, obj in enumerate(objects):
        if isinstance(obj, Plane):
            half = (np.inf, np.inf) if obj.size is None else (0.5 * obj.size[0], 0.5 * obj.size[1])
            planes.append(np.concatenate([obj._c, obj._n, obj._eu, obj._ev, half]))
            plane_ids.append(k)
        elif isinstance(obj, Sphere):
            spheres.append(np.concatenate([obj._c, [obj.radius]]))
            sphere_ids.append(k)
    return (np.array(planes, dtype=np.float64).reshape(-1, 14), np.array(plane_ids, dtype=np.int64),
            np.array(spheres, dtype=np.float64).reshape(-1, 4), np.array(sphere_ids, dtype=np.int64))


@numba.jit(**_JIT)
def _plane_t(p, k, ox, oy, oz, dx, dy, dz):
    rx, ry, rz = ox - p[k, 0], oy - p[k, 1], oz - p[k, 2]
    dn = dx * p[k, 3] + dy * p[k, 4] + dz * p[k, 5]
    on = rx * p[k, 3] + ry * p[k, 4] + rz * p[k, 5]
    if dn == 0.0:
        return np.inf
    t = -on / dn
    if not t > T_MIN:
        return np.inf
    a = rx * p[k, 6] + ry * p[k, 7] + rz * p[k, 8] + t * (dx * p[k, 6] + dy * p[k, 7] + dz * p[k, 8])
    b = rx * p[k, 9] + ry * p[k, 10] + rz * p[k, 11] + t * (dx * p[k, 9] + dy * p[k, 10] + dz * p[k, 11])
    if abs(a) <= p[k, 12] and abs(b) <= p[k, 13]:
        return t
    return np.inf


@numba.jit(**_JIT)
def _sphere_t(s, k, ox, oy, oz, dx, dy, dz):
    rx, ry, rz = ox - s[k, 0], oy - s[k, 1], oz - s[k, 2]
    a = dx * dx + dy * dy + dz * dz
    b = dx * rx + dy * ry + dz * rz
    c = rx * rx + ry * ry + rz * rz - s[k, 3] * s[k, 3]
    disc = b * b - a * c
    if disc < 0.0:
        return np.inf
    root = np.sqrt(disc)
    t = (-b - root) / a
    if not t > T_MIN:
        t = (-b + root) / a
    return t if t > T_MIN else np.inf


@numba.jit(**_JIT)
def nearest(origins, dirs, planes, plane_ids, spheres, sphere_ids, t_out, index_out):
    """Nearest plane/sphere hit of each ray; ``origins`` is (1, 3) (shared) or (N, 3)."""
    shared = origins.shape[0] == 1
    for i in range(dirs.shape[0]):
        j = 0 if shared else i
        ox, oy, oz = origins[j, 0], origins[j, 1], origins[j, 2]
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        best, k_best = np.inf, -1
        for k in range(planes.shape[0]):
            t = _plane_t(planes, k, ox, oy, oz, dx, dy, dz)
            if t < best:
                best, k_best = t, plane_ids[k]
        for k in range(spheres.shape[0]):
            t = _sphere_t(spheres, k, ox, oy, oz, dx, dy, dz)
            if t < best:
                best, k_best = t, sphere_ids[k]
        t_out[i], index_out[i] = best, k_best


@numba.jit(**_JIT)
def any_hit(origins, dirs, dist, planes, plane_ids, spheres, sphere_ids, skip, out):
    """``out[i]`` = some plane/sphere other than object ``skip`` is hit at 0 < t < dist[i]."""
    for i in range(dirs.shape[0]):
        ox, oy, oz = origins[i, 0], origins[i, 1], origins[i, 2]
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        hit = False
        for k in range(planes.shape[0]):
            if plane_ids[k] != skip and _plane_t(planes, k, ox, oy, oz, dx, dy, dz) < dist[i]:
                hit = True
                break
        if not hit:
            for k in range(spheres.shape[0]):
                if sphere_ids[k] != skip and _sphere_t(spheres, k, ox, oy, oz, dx, dy, dz) < dist[i]:
                    hit = True
                    break
        out[i] = hit


def pack_lights(lights):
    """Rows [kind, x, y, z, r, g, b]: kind 0 a point light at (x, y, z), 1 a directional light travelling
    along (x, y, z); None if some light is of another type."""
    from stages.scene.lights import DirectionalLight, PointLight

    rows = []
    for light in lights:
        if isinstance(light, PointLight):
            rows.append([0.0, *light.position, *light.intensity])
        elif isinstance(light, DirectionalLight):
            rows.append([1.0, *light.direction, *light.intensity])
        else:
            return None
    return np.array(rows, dtype=np.float64).reshape(-1, 7)


@numba.jit(**_JIT)
def shade_points(points, normals, to_viewer, albedo, ks, shininess, lights, ambient, shadows,
                 planes, plane_ids, spheres, sphere_ids, skip, diffuse, specular):
    """The loop of :func:`stages.scene.lights.shade` for point and directional lights, shadows by any-hit."""
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        i0, i1, i2 = ambient[0], ambient[1], ambient[2]
        s0, s1, s2 = 0.0, 0.0, 0.0
        for j in range(lights.shape[0]):
            if lights[j, 0] == 0.0:
                lx, ly, lz = lights[j, 1] - px, lights[j, 2] - py, lights[j, 3] - pz
                dist = np.sqrt(lx * lx + ly * ly + lz * lz)
                safe = max(dist, 1e-12)
                lx, ly, lz = lx / safe, ly / safe, lz / safe
                fall = 1.0 / (safe * safe)
            else:
                lx, ly, lz = -lights[j, 1], -lights[j, 2], -lights[j, 3]
                dist, fall = np.inf, 1.0
            cos = nx * lx + ny * ly + nz * lz
            if not cos > 0.0:
                continue
            if shadows:
                blocked = False
                for k in range(planes.shape[0]):
                    if plane_ids[k] != skip and _plane_t(planes, k, px, py, pz, lx, ly, lz) < dist:
                        blocked = True
                        break
                if not blocked:
                    for k in range(spheres.shape[0]):
                        if sphere_ids[k] != skip and _sphere_t(spheres, k, px, py, pz, lx, ly, lz) < dist:
                            blocked = True
                            break
                if blocked:
                    continue
            e = fall * cos
            i0, i1, i2 = i0 + lights[j, 4] * e, i1 + lights[j, 5] * e, i2 + lights[j, 6] * e
            if ks[0] > 0.0 or ks[1] > 0.0 or ks[2] > 0.0:
                mx, my, mz = 2.0 * cos * nx - lx, 2.0 * cos * ny - ly, 2.0 * cos * nz - lz
                rv = mx * to_viewer[i, 0] + my * to_viewer[i, 1] + mz * to_viewer[i, 2]
                if rv > 0.0:
                    e = fall * rv ** shininess
                    s0 += lights[j, 4] * ks[0] * e
                    s1 += lights[j, 5] * ks[1] * e
                    s2 += lights[j, 6] * ks[2] * e
        diffuse[i, 0], diffuse[i, 1], diffuse[i, 2] = albedo[i, 0] * i0, albedo[i, 1] * i1, albedo[i, 2] * i2
        specular[i, 0], specular[i, 1], specular[i, 2] = s0, s1, s2
