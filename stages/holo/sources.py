"""One point source per light-field ray, placed at the ray's depth (thesis Sect. 6.3.2).

Ray (v, u, t, s) of camera (v, u) hits the scene at depth Z = depth[v, u, t, s]; the source
sits at P = (x_u + Z tx, y_v + Z ty, -Z) with (tx, ty) the pixel's ray direction
(:func:`stages.holo.tiles.view_directions`). Its amplitude per wavelength is sqrt(I) of the
ray's colour (Sect. 4.4.2), scaled by its distance to the tile centre so that the wave
reaches the tile with amplitude sqrt(I) whatever the depth.

Corresponding rays of one scene point get identical phases (Sect. 6.3.2 "Speckle
elimination"): the phase is a hash of the point's cell in centre-view coordinates,
(round(t + d (v - vc)), round(s + d (u - uc)), round(d / PHASE_CELL_DISPARITY)), which is
the same for every view that sees the point; other points get independent uniform phases.

With ``snap`` (the default) the source also moves to its cell's representative point: the
centre-view ray through pixel (t_c, s_c) at the cell's disparity. Identical phases alone do
not make corresponding sources coherent: rays of different views hit the surface up to half a
pixel apart, and at a novel camera between the tiles that offset tilts the partial waves
against each other (k (b/2) (0.5 / f_px) ~ 3 rad across half a tile for lambda = b / (2 f_px)),
so the image of each tile's quarter of the aperture has twice the spot size and speckles
(measured: contrast 0.3-0.6 instead of 0.03 on a flat patch at non-integer disparity). Snapping
costs at most half a pixel of lateral position in the views (a sub-pixel shift of a view whose
disparity is fractional) and 1/8 px of parallax per view step.
"""

from __future__ import annotations

import numpy as np

from stages.holo.tiles import view_directions

#: Disparity quantum (pixels per view step) of a correspondence cell. Snapping a source to its
#: cell's disparity moves it by at most 1/8 px of parallax per view step.
PHASE_CELL_DISPARITY = 0.25

_MASK64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def _splitmix(x):
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & _MASK64
    x = ((x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & _MASK64
    x = ((x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & _MASK64
    return x ^ (x >> np.uint64(31))


def cell_phase(cells, seed):
    """Uniform phase in [0, 2 pi) for integer cells ``(..., 3)``, deterministic in ``seed``."""
    cells = np.asarray(cells, np.int64)
    with np.errstate(over="ignore"):
        h = _splitmix(np.uint64(seed & 0xFFFFFFFF) * np.uint64(0x100000001B3))
        for i in range(cells.shape[-1]):
            h = _splitmix(h ^ cells[..., i].astype(np.uint64))
    return (h >> np.uint64(11)).astype(np.float64) * (2 * np.pi / 2.0 ** 53)


def centre_cells(disparity, v, u, grid):
    """Cells (t_c, s_c, d_bin) of the rays of view (v, u) in centre-view coordinates, shape (h, w, 3)."""
    nv, nu = grid
    h, w = disparity.shape
    t = np.arange(h)[:, None]
    s = np.arange(w)[None, :]
    # floor(x + 1/2), not rint: rint rounds ties to even, which would put two rays of one view
    # into one cell whenever d (u - uc) is a half-integer.
    tc = np.floor(t + disparity * (v - (nv - 1) / 2) + 0.5)
    sc = np.floor(s + disparity * (u - (nu - 1) / 2) + 0.5)
    db = np.floor(disparity / PHASE_CELL_DISPARITY + 0.5)
    return np.stack(np.broadcast_arrays(tc, sc, db), axis=-1).astype(np.int64)


def cell_points(geometry, cells):
    """Representative 3-D points (n, 3) of cells (t_c, s_c, d_bin); NaN where the disparity is at infinity."""
    f, b, zf = geometry.focal_length_px, geometry.baseline, geometry.focus_distance
    h, w = geometry.resolution
    inv = cells[:, 2] * PHASE_CELL_DISPARITY / (f * b) + 1 / zf
    z = np.where(inv > 0, 1 / np.where(inv > 0, inv, 1), np.nan)
    return np.stack([z * (cells[:, 1] - (w - 1) / 2) / f, -z * (cells[:, 0] - (h - 1) / 2) / f, -z], axis=-1)


def view_sources(geometry, v, u, colours, depth, disparity, *, seed=0, snap=True):
    """Point sources of the rays of view (v, u).

    Parameters
    ----------
    geometry : HologramGeometry
    colours : ndarray, shape (h, w, c) or (h, w)
        Linear ray intensities I (channel c drives wavelength c).
    depth : ndarray, shape (h, w)
        Depth Z (m) along the optical axis; rays with non-finite or non-positive depth are dropped.
    disparity : ndarray, shape (h, w)
        Disparity (px per view step) of the same rays, used for the correspondence cells.
    seed : int
        Seed of the phase hash.
    snap : bool
        Move each source to its cell's representative point (see the module notes).

    Returns
    -------
    dict with ``positions`` (n, 3) m, ``amplitudes`` (n, n_wavelengths), ``phases`` (n,) rad,
    ``cells`` (n, 3) int (centre-view cell, also the speckle-set key), ``pixels`` (n,) int (the
    ray's flat pixel index t * w + s in the view).
    """
    nw = len(geometry.wavelengths)
    colours = np.asarray(colours, np.float64)
    if colours.ndim == 2:
        colours = colours[..., None]
    nch = colours.shape[-1]
    if nch == nw:
        intensity = colours
    elif nch == 1:
        intensity = np.repeat(colours, nw, axis=-1)
    elif nw == 1:
        intensity = colours.mean(axis=-1, keepdims=True)
    else:
        raise ValueError(f"wavelengths: {nw} wavelengths cannot carry a light field with {nch} channels; "
                         f"give 1 or {nch} wavelengths")
    depth = np.asarray(depth, np.float64)
    ok = np.isfinite(depth) & (depth > 0)
    tx, ty = view_directions(geometry, v, u)
    xu, yv = geometry.camera(v, u)
    z = np.where(ok, depth, 1.0)
    pos = np.stack([xu + z * tx, yv + z * ty, -z], axis=-1)[ok]
    disparity = np.where(np.isfinite(disparity), disparity, 0.0)
    cells = centre_cells(np.asarray(disparity, np.float64), v, u, geometry.grid)[ok]
    if snap:
        snapped = cell_points(geometry, cells)
        pos = np.where(np.isfinite(snapped), snapped, pos)
    r0 = np.linalg.norm(pos - np.array([xu, yv, 0.0]), axis=-1)
    amp = np.sqrt(np.clip(intensity[ok], 0, None)) * r0[:, None]
    return {"positions": pos, "amplitudes": amp, "phases": cell_phase(cells, seed), "cells": cells,
            "pixels": np.flatnonzero(ok)}
