"""Light field + depth field -> hologram, tile by tile (thesis Sect. 6.3.2, Fig. 6.8).

The forward mapping M: one point source per light-field ray, at the ray's depth, with
amplitude sqrt(I) per wavelength, evaluated only over the (overlapping, linearly blended)
hologram tile T_uv of the camera that saw the ray. A hologram chunk is computed from exactly
the sources whose tile footprints overlap it, so holograms of any size run chunk by chunk.
With ``visibility`` = m > 1 each tile is split into m x m sub-tiles that emit what a pinhole at
their centre sees (:mod:`stages.holo.visibility`, our extension for views between the cameras).

Node format
-----------
array ``field`` complex64 [k, c, y, x], chunked over (y, x) (tile_axes (2, 3)); k =
iteration * sets + set (:mod:`stages.speckle`), c over ``wavelengths``; sample [i, j] at
((i - ny/2) pitch, (j - nx/2) pitch) on the plane z = 0. attrs: ``pitch``, ``wavelengths``,
``shape``, ``z`` = 0, ``sets``, ``iterations``, ``overlap``, ``sin_max``,
``source_solid_angle`` (sr per source, 1/f_px^2: the render stage's radiometric scale),
``amplitude`` = "unit" (each source is scaled by its distance so that its wave reaches its
tile with modulus sqrt(I); a CGH of plain A0 e^{ikr}/r sources is "thesis") and
the light-field geometry (grid, resolution, baseline, focal_length_px, focus_distance,
disparity_range, channels).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage

from stages.holo.pointsum import point_sum
from stages.holo.sources import view_sources
from stages.holo.tiles import derive_geometry
from stages.holo.visibility import candidates, subtile_weights, neighbours, subtile_centre, visible
from stages.speckle import assign_sets

EVALUATORS = ("exact", "layered")


@dataclass(frozen=True)
class Params:
    """Parameters of the hologram stage (lengths in metres)."""

    wavelengths: tuple = ()
    oversampling: float = 2.0
    pitch: float = 0.0
    overlap: float = 0.25
    sets: int = 1
    iterations: int = 1
    seed: int = 0
    snap: bool = True
    evaluator: str = "exact"
    tolerance: float = 0.01
    chunk: int = 512
    visibility: int = 1

    def __post_init__(self):
        object.__setattr__(self, "wavelengths", tuple(float(x) for x in self.wavelengths))
        if self.evaluator not in EVALUATORS:
            raise ValueError(f"evaluator: {self.evaluator!r} must be one of {EVALUATORS}")
        for name in ("sets", "iterations", "chunk", "visibility"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name}: {getattr(self, name)} must be >= 1")
        if not self.tolerance > 0:
            raise ValueError(f"tolerance: {self.tolerance} must be > 0 (relative RMS error bound)")


def _geometry(lf, params):
    return derive_geometry(lf.attrs, wavelengths=params.wavelengths, pitch=params.pitch,
                           oversampling=params.oversampling, overlap=params.overlap)


def _depth_arrays(inputs):
    lf = inputs["lightfield"]
    node = inputs.get("depth") or lf
    if "depth" not in node.arrays:
        raise ValueError("depth: no 'depth' array; wire a depth-field node to the 'depth' input "
                         "or use a light field that carries ground-truth depth")
    return node.arrays["depth"], node.arrays.get("disparity")


def plan(inputs, params):
    """Output spec: ``field`` [sets*iterations, c, ny, nx] complex64 in (chunk x chunk) tiles."""
    lf = inputs["lightfield"]
    shape_lf = tuple(lf.arrays["lightfield"].shape)
    depth, _ = _depth_arrays(inputs)
    if tuple(depth.shape) != shape_lf[:4]:
        raise ValueError(f"depth: shape {tuple(depth.shape)} does not match the light field's "
                         f"[v, u, t, s] = {shape_lf[:4]}")
    g = _geometry(lf, params)
    k = params.sets * params.iterations
    c = len(g.wavelengths)
    ny, nx = g.shape
    ch = min(params.chunk, ny), min(params.chunk, nx)
    attrs = {
        "pitch": g.pitch, "wavelengths": list(g.wavelengths), "shape": [ny, nx], "z": 0.0,
        "sets": params.sets, "iterations": params.iterations, "overlap": g.overlap,
        "sin_max": g.sin_max, "source_solid_angle": 1.0 / g.focal_length_px ** 2,
        "evaluator": params.evaluator, "amplitude": "unit", "snap": bool(params.snap),
    }
    for key in ("grid", "resolution", "baseline", "focal_length_px", "focus_distance",
                "disparity_range", "channels"):
        if key in lf.attrs:
            attrs[key] = lf.attrs[key]
    spec = ArraySpec((k, c, ny, nx), "complex64", (k, c) + ch, kind="wavefield", tile_axes=(2, 3),
                     attrs={"axes": ["k", "c", "y", "x"], "units": "sqrt(W)/m (relative)"})
    return Plan({"field": spec}, tiles=(math.ceil(ny / ch[0]), math.ceil(nx / ch[1])), attrs=attrs)


def _view_data(geometry, inputs, v, u):
    """Colours, depth and disparity of view (v, u) (disparity derived from depth if absent)."""
    lf = inputs["lightfield"].arrays["lightfield"]
    depth, disparity = _depth_arrays(inputs)
    z = np.asarray(depth[v, u], np.float64)
    if disparity is not None:
        d = np.asarray(disparity[v, u], np.float64)
    else:
        with np.errstate(divide="ignore"):
            d = geometry.focal_length_px * geometry.baseline * (1 / z - 1 / geometry.focus_distance)
    return {"view": (v, u), "colours": np.asarray(lf[v, u], np.float64), "depth": z, "disparity": d}


def _support(w):
    """[i0, i1) of the non-zero weights ``w`` (indices into the chunk)."""
    nz = np.nonzero(w > 0)[0]
    return (int(nz[0]), int(nz[-1]) + 1) if nz.size else (0, 0)


def chunk_sources(geometry, inputs, rows, cols, params):
    """Sources whose tile footprints overlap the chunk ``rows`` x ``cols`` (slices of samples).

    Returns a list of (source spec, footprint (r0, r1, c0, c1) relative to the chunk,
    blending weights (wy, wx)), one per view (v, u) whose widened tile meets the chunk, or with
    ``params.visibility`` = m > 1 one per sub-tile of those tiles (:mod:`stages.holo.visibility`);
    a sub-tile's spec names its centre and carries its neighbouring views' data too.
    """
    nv, nu = geometry.grid
    m = int(params.visibility)
    r_idx, c_idx = np.arange(rows.start, rows.stop), np.arange(cols.start, cols.stop)
    cache = {}

    def data(v, u):
        if (v, u) not in cache:
            cache[v, u] = _view_data(geometry, inputs, v, u)
        return cache[v, u]

    out = []
    for v in range(nv):
        r0, r1 = geometry.tile_range(v, 0)
        if min(r1, rows.stop) <= max(r0, rows.start):
            continue
        for u in range(nu):
            c0, c1 = geometry.tile_range(u, 1)
            if min(c1, cols.stop) <= max(c0, cols.start):
                continue
            wy = geometry.blend_weights(v, 0, r_idx)
            wx = geometry.blend_weights(u, 1, c_idx)
            if m == 1:
                fp = (max(r0, rows.start) - rows.start, min(r1, rows.stop) - rows.start,
                      max(c0, cols.start) - cols.start, min(c1, cols.stop) - cols.start)
                out.append((data(v, u), fp, (wy, wx)))
                continue
            py, px = geometry.tile_position(v, 0, r_idx), geometry.tile_position(u, 1, c_idx)
            for jv in range(m):
                sy = (wy * subtile_weights(py, m, jv, geometry.overlap)).astype(np.float32)
                fy = _support(sy)
                if fy[1] <= fy[0]:
                    continue
                for ju in range(m):
                    sx = (wx * subtile_weights(px, m, ju, geometry.overlap)).astype(np.float32)
                    fx = _support(sx)
                    if fx[1] <= fx[0]:
                        continue
                    spec = dict(data(v, u), centre=subtile_centre(geometry, v, u, jv, ju, m), spacing=1 / m,
                                others=[data(*q) for q in neighbours(geometry, v, u, jv, ju, m)])
                    out.append((spec, fy + fx, (sy, sx)))
    return out


def _subtile_sources(geometry, spec, own, others):
    """The sources sub-tile ``spec`` emits: own and adopted ones visible from its centre.

    Adopted sources keep their cell's phase and position; their amplitude is rescaled from
    their own camera's distance to this tile camera's (the unit-amplitude convention).
    """
    cand = candidates(own, others)
    cam = np.array([*geometry.camera(*own["view"]), 0.0])
    parts = {key: [] for key in ("positions", "amplitudes", "phases", "cells")}
    for o, src in enumerate([own] + others):
        idx = cand["index"][cand["origin"] == o]
        for key in parts:
            parts[key].append(src[key][idx])
        if o:
            p = src["positions"][idx]
            other = np.array([*geometry.camera(*src["view"]), 0.0])
            parts["amplitudes"][-1] = parts["amplitudes"][-1] * (
                np.linalg.norm(p - cam, axis=-1) / np.linalg.norm(p - other, axis=-1))[:, None]
    out = {key: np.concatenate(val) for key, val in parts.items()}
    f, b, zf = geometry.focal_length_px, geometry.baseline, geometry.focus_distance
    parallax = np.max(np.abs(f * b * (-1 / out["positions"][:, 2] - 1 / zf)), initial=0.0)
    keep = visible(geometry, out["positions"], spec["centre"], own=cand["origin"] == 0, pixels=own["pixels"],
                   margin=parallax * spec["spacing"])
    return {key: val[keep] for key, val in out.items()}


def evaluate_chunk(geometry, views, shape, origin, params):
    """Field [k, c, ny, nx] of one chunk from the views' sources (see :func:`chunk_sources`)."""
    k_total = params.sets * params.iterations
    nc = len(geometry.wavelengths)
    field = np.zeros((k_total, nc) + tuple(shape), np.complex64)
    if not views:
        return field
    wy = np.stack([w[0] for _, _, w in views])
    wx = np.stack([w[1] for _, _, w in views])
    if params.evaluator == "exact":
        evaluate = point_sum
    else:
        from stages.holo.layered import layered_sum as evaluate
    extra = {} if params.evaluator == "exact" else {"tolerance": params.tolerance}
    for it in range(params.iterations):
        seed = params.seed * 1_000_003 + it
        cache = {}

        def sources(src):
            if src["view"] not in cache:
                cache[src["view"]] = dict(view_sources(geometry, *src["view"], src["colours"], src["depth"],
                                                       src["disparity"], seed=seed, snap=params.snap),
                                          view=src["view"])
            return cache[src["view"]]

        per_view = [sources(src) if "centre" not in src else
                    _subtile_sources(geometry, src, sources(src), [sources(o) for o in src["others"]])
                    for src, _, _ in views]
        sets = [assign_sets(s["cells"], params.sets) for s in per_view]
        for k_set in range(params.sets):
            sel = [sets[i] == k_set for i in range(len(views))]
            positions = np.concatenate([s["positions"][m] for s, m in zip(per_view, sel)])
            if not len(positions):
                continue
            field[it * params.sets + k_set] = evaluate(
                shape, origin=origin, pitch=geometry.pitch, positions=positions,
                amplitudes=np.concatenate([s["amplitudes"][m] for s, m in zip(per_view, sel)]),
                phases=np.concatenate([s["phases"][m] for s, m in zip(per_view, sel)]),
                wavelengths=geometry.wavelengths,
                footprints=np.concatenate([np.tile(fp, (int(m.sum()), 1)) for (_, fp, _), m in zip(views, sel)]),
                tiles=np.concatenate([np.full(int(m.sum()), i) for i, m in enumerate(sel)]),
                weights=(wy, wx), **extra)
    return field


def kernel(tile, inputs, params):
    """One chunk of ``field`` from the sources whose footprints overlap it."""
    g = _geometry(inputs["lightfield"], params)
    region = tile.regions["field"]
    rows, cols = region[2], region[3]
    views = chunk_sources(g, inputs, rows, cols, params)
    origin = ((rows.start - g.shape[0] / 2) * g.pitch, (cols.start - g.shape[1] / 2) * g.pitch)
    shape = (rows.stop - rows.start, cols.stop - cols.start)
    return {"field": evaluate_chunk(g, views, shape, origin, params)}


STAGE = Stage(
    name="hologram",
    version="2",
    params=Params,
    plan=plan,
    kernel=kernel,
    inputs=(Input("lightfield"), Input("depth", optional=True)),
    description="light field + depth field -> hologram sets [k, c, y, x], one point source per ray (Sect. 6.3.2)",
)
