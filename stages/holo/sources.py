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
"""

from __future__ import annotations

import numpy as np

from stages.holo.tiles import view_directions

#: Disparity quantum (pixels per view step) of the phase cell; one pixel keeps corresponding
#: rays of points whose disparity is known to better than +-0.5 px in one cell.
PHASE_CELL_DISPARITY = 1.0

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
    tc = np.rint(t + disparity * (v - (nv - 1) / 2))
    sc = np.rint(s + disparity * (u - (nu - 1) / 2))
    db = np.rint(disparity / PHASE_CELL_DISPARITY)
    return np.stack(np.broadcast_arrays(tc, sc, db), axis=-1).astype(np.int64)


def view_sources(geometry, v, u, colours, depth, disparity, *, seed=0):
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

    Returns
    -------
    dict with ``positions`` (n, 3) m, ``amplitudes`` (n, n_wavelengths), ``phases`` (n,) rad,
    ``cells`` (n, 3) int (centre-view cell, also the speckle-set key).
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
    px = xu + z * tx
    py = yv + z * ty
    r0 = np.sqrt((px - xu) ** 2 + (py - yv) ** 2 + z ** 2)
    amp = np.sqrt(np.clip(intensity, 0, None)) * r0[..., None]
    cells = centre_cells(np.asarray(disparity, np.float64), v, u, geometry.grid)
    return {
        "positions": np.stack([px[ok], py[ok], -z[ok]], axis=-1),
        "amplitudes": amp[ok],
        "phases": cell_phase(cells[ok], seed),
        "cells": cells[ok],
    }
