"""Occlusion-aware emission: sub-tiles that emit the sources visible from where they lie.

The thesis evaluates every ray's source over the whole tile T_uv of the camera that saw it
(Sect. 6.3.2, Fig. 6.8). That is exact at the camera itself, but a camera elsewhere in the tile
looks past the depth edges of view (v, u) at an angle: points that view (v, u) could not see
(disoccluded beside a foreground edge, or just outside its field of view) have no source there,
and background sources that the foreground now covers still shine through it, since point
sources do not occlude one another. A novel view rendered between the cameras shows both as
dark and double-exposed bands of width |disparity step| x offset along every depth edge.

With ``m`` sub-tiles per tile axis (hologram parameter ``visibility``), tile T_uv is split into
m x m sub-tiles centred on c_j = camera + (j - (m - 1) / 2) b / m; odd m puts one on the camera.
Each emits what a pinhole at its centre sees:

* the sources of view (v, u), minus those a nearer source hides in the pinhole's z-buffer;
* plus, where the view's own surface leaves a pixel uncovered (a disocclusion, or beyond the
  view's border), one source of a neighbouring view on the sub-tile's side (the centre sub-tile
  has no such side and emits exactly the view's rays, so input views are unchanged).

Sub-tile weights are the tile's blending trapezoid times trapezoids of width b/m with ramps of
``overlap`` b/m, a partition of unity, so the weights of all sub-tiles of all tiles still sum to
one and a source shared by neighbouring sub-tiles (same cell, snapped position and phase) adds up
seamlessly across them.

Notes
-----
Our extension of Sect. 6.3.2 (``visibility`` = 1 is the thesis). Choices and why:

* Visible = inverse depth within ``TOLERANCE_PX`` disparity steps of the nearest source whose
  projection rounds to the same pixel (one pixel per source: a 2 x 2 footprint would also hide
  the background within a pixel of every edge, at the camera itself too).
* "Uncovered" is judged on the own view's surface (:func:`surface_cover`: 2 x 2 ray blocks of
  continuous disparity cover the pixels their projections span), not on its samples: the
  parallax stretches slanted surfaces into single-pixel cracks, and a view's samples of a
  surface and a neighbour's fall into different correspondence cells wherever the disparity
  crosses a cell border; adopting there doubled the surface's brightness.
* Adopting from all eight neighbours in every sub-tile, hat-shaped sub-tile weights, or no
  culling / no adoption each measured worse (lambertian scene, 3x the HCI-like baseline, input
  view 33.3 dB with visibility 1: 22-29 dB with those variants, 33.3 dB with the rules above).
* Measured with ``tests/benchmarks/bench_novel_view.py --baseline-scale 3 --oversampling 8
  --aperture 0.3``: novel views 15.70 / 17.18 / 18.22 dB -> 18.40 / 18.85 / 21.87 dB at
  ``--visibility 3``; evaluation time 1.4-1.8x.
"""

from __future__ import annotations

import numpy as np

#: Visibility tolerance in disparity (px per view step): two correspondence cells.
TOLERANCE_PX = 0.5


def subtile_weights(pos, m, j, overlap):
    """Weight of sub-tile ``j`` of ``m`` at tile positions ``pos`` (units of b, camera at 0).

    Trapezoids of width 1/m centred on c_j = (j - (m - 1) / 2) / m with linear ramps of width
    ``overlap`` / m across the sub-tile borders (the tiles' own blending, one level down), the
    outermost ones flat beyond their centre; the m weights sum to one at every position.
    """
    pos = np.asarray(pos, np.float64)
    if m == 1:
        return np.ones_like(pos)
    c = (j - (m - 1) / 2) / m
    ramp = max(overlap, 1e-6) / m
    w = np.clip((0.5 / m + ramp / 2 - np.abs(pos - c)) / ramp, 0.0, 1.0)
    if j == 0:
        w = np.where(pos < c, 1.0, w)
    if j == m - 1:
        w = np.where(pos > c, 1.0, w)
    return w


def subtile_centre(geometry, v, u, jv, ju, m):
    """Centre (x, y) (m) of sub-tile (jv, ju) of tile (v, u) on the plane z = 0."""
    xu, yv = geometry.camera(v, u)
    b = geometry.baseline
    return xu + (ju - (m - 1) / 2) / m * b, yv - (jv - (m - 1) / 2) / m * b


def neighbours(geometry, v, u, jv, ju, m):
    """Views adjacent to (v, u) on the side of sub-tile (jv, ju) of m x m, nearest first.

    The sub-tile at the camera (odd m, the centre one) has none: the view's own rays are what a
    pinhole there sees.
    """
    nv, nu = geometry.grid
    dv, du = np.sign(jv - (m - 1) / 2), np.sign(ju - (m - 1) / 2)
    steps = [(a, c) for a in {0, int(dv)} for c in {0, int(du)} if a or c]
    out = [(v + a, u + c) for a, c in steps if 0 <= v + a < nv and 0 <= u + c < nu]
    return sorted(out, key=lambda q: (abs(q[0] - v) + abs(q[1] - u), q))


def _keys(cells):
    cells = np.asarray(cells, np.int64)
    return (cells[:, 0] << 42) ^ ((cells[:, 1] & 0x1FFFFF) << 21) ^ (cells[:, 2] & 0x1FFFFF)


def candidates(own, others):
    """Sources of ``own`` plus those of ``others`` (nearest view first) with cells ``own`` lacks.

    Parameters
    ----------
    own, others : dict, list of dict
        View sources (:func:`stages.holo.sources.view_sources`) with ``positions``,
        ``amplitudes`` (for their own camera), ``cells``; the dicts also carry ``view``.

    Returns
    -------
    dict with ``origin`` (n,) int: 0 for own, i + 1 for ``others[i]``, and ``index`` (n,) into
    that view's arrays.
    """
    seen = _keys(own["cells"])
    origin = [np.zeros(len(seen), np.int64)]
    index = [np.arange(len(seen))]
    for i, src in enumerate(others):
        keys = _keys(src["cells"])
        _, first = np.unique(keys, return_index=True)
        first = np.sort(first)
        new = first[~np.isin(keys[first], seen)]
        seen = np.concatenate([seen, keys[new]])
        origin.append(np.full(len(new), i + 1))
        index.append(new)
    return {"origin": np.concatenate(origin), "index": np.concatenate(index)}


def pixel_key(t, s):
    """Flat int64 key of pixel (row t, column s), both rounded to the nearest integer."""
    return ((np.floor(np.asarray(t) + 0.5) + 32768) * 65536 + np.floor(np.asarray(s) + 0.5) + 32768).astype(np.int64)


def _project(geometry, positions, centre):
    """Sub-pixel (t, s) and inverse depth of ``positions`` seen by a pinhole at ``centre``."""
    h, w = geometry.resolution
    f, zf = geometry.focal_length_px, geometry.focus_distance
    xc, yc = centre
    z = -positions[..., 2]
    s = (w - 1) / 2 + f * xc / zf + f * (positions[..., 0] - xc) / z
    t = (h - 1) / 2 - f * yc / zf - f * (positions[..., 1] - yc) / z
    return t, s, 1.0 / z


def surface_cover(geometry, positions, pixels, centre, *, tolerance=TOLERANCE_PX):
    """Pixels of the pinhole at ``centre`` that the tile's own view covers, with their inverse depth.

    The own view's sources form a surface over its pixel grid; every 2 x 2 block of neighbouring
    rays whose disparities agree within ``tolerance`` is taken as continuous and covers the
    pixels its four projections span, up to 3 x 3 (the stretch of a slanted surface leaves no
    cracks); blocks across a depth edge cover nothing (the disocclusion stays open).

    Returns
    -------
    keys : ndarray of int64, sorted
        :func:`pixel_key` of every covered pixel.
    inverse_depth : ndarray
        The largest inverse depth (1/m) covering each of them.
    """
    h, w = geometry.resolution
    f, b = geometry.focal_length_px, geometry.baseline
    grid = np.full((h * w, 3), np.nan)
    grid[pixels] = positions
    grid = grid.reshape(h, w, 3)
    t, s, inv = _project(geometry, grid, centre)
    corners = [(slice(0, -1), slice(0, -1)), (slice(0, -1), slice(1, None)),
               (slice(1, None), slice(0, -1)), (slice(1, None), slice(1, None))]
    ct = np.stack([t[c] for c in corners])
    cs = np.stack([s[c] for c in corners])
    ci = np.stack([inv[c] for c in corners])
    ok = np.all(np.isfinite(ci), axis=0)
    ok &= (np.nanmax(ci, axis=0) - np.nanmin(ci, axis=0)) * f * b <= tolerance
    t0 = np.floor(np.nanmin(ct, axis=0) + 0.5)[ok]
    t1 = np.floor(np.nanmax(ct, axis=0) + 0.5)[ok]
    s0 = np.floor(np.nanmin(cs, axis=0) + 0.5)[ok]
    s1 = np.floor(np.nanmax(cs, axis=0) + 0.5)[ok]
    depth = np.nanmax(ci, axis=0)[ok]
    keys, vals = [], []
    for a in range(3):
        for c in range(3):
            m = (t0 + a <= t1) & (s0 + c <= s1)
            keys.append(pixel_key(t0[m] + a, s0[m] + c))
            vals.append(depth[m])
    # single rays (no continuous block) still cover their own pixel
    fin = np.isfinite(inv)
    keys = np.concatenate(keys + [pixel_key(t[fin], s[fin])])
    vals = np.concatenate(vals + [inv[fin]])
    order = np.argsort(keys, kind="stable")
    keys, vals = keys[order], vals[order]
    uniq, start = np.unique(keys, return_index=True)
    return uniq, np.maximum.reduceat(vals, start) if len(vals) else vals


def visible(geometry, positions, centre, *, own=None, pixels=None, margin=0.0, tolerance=TOLERANCE_PX):
    """Mask (n,) of the sources a pinhole at ``centre`` on the plane z = 0 sees.

    The pinhole has the views' sensor-shift convention and focal length; each source writes its
    inverse depth into the pixel its projection rounds to, and a source is visible when its
    inverse depth is within ``tolerance`` disparity steps of the largest (nearest) one there.

    With ``own`` (n,) bool and ``pixels`` (the own sources' flat pixel indices in their view),
    an adopted source (``own`` False) is kept only where the own view's surface
    (:func:`surface_cover`) does not cover its pixel, or covers it farther back than
    ``tolerance``: the same surface sampled by two views lands in different cells wherever its
    disparity crosses a cell border, and without this rule both samples would emit, doubling its
    brightness; a pixel left uncovered is a disocclusion or lies beyond the own view's border.
    Adopted sources more than ``margin`` pixels outside the pinhole's frame are dropped: only
    cameras within the sub-tile need them (the caller passes the parallax across it), and
    farther out their waves would reach the tile at angles beyond the band its pitch samples
    (``sin_max``) and alias into the image.
    """
    positions = np.asarray(positions, np.float64)
    if not len(positions):
        return np.zeros(0, bool)
    f, b = geometry.focal_length_px, geometry.baseline
    t, s, inv = _project(geometry, positions, centre)
    key = pixel_key(t, s)
    uniq, where = np.unique(key, return_inverse=True)
    buf = np.zeros(len(uniq))
    np.maximum.at(buf, where, inv)
    tol = tolerance / (f * b)
    keep = inv >= buf[where] - tol
    if own is None:
        return keep
    own = np.asarray(own, bool)
    ckeys, cinv = surface_cover(geometry, positions[own], pixels, centre, tolerance=tolerance)
    h, w = geometry.resolution
    mg = 0.5 + margin
    framed = (t >= -mg) & (t < h - 1 + mg) & (s >= -mg) & (s < w - 1 + mg)
    adopted = np.nonzero(keep & ~own & framed)[0]
    pos = np.searchsorted(ckeys, key[adopted])
    hit = pos < len(ckeys)
    hit[hit] = ckeys[pos[hit]] == key[adopted][hit]
    cover = np.full(len(adopted), -np.inf)
    cover[hit] = cinv[pos[hit]]
    keep_adopted = inv[adopted] > cover + tol
    # one adopted source per pixel: the first (nearest neighbouring view)
    cand = adopted[keep_adopted]
    first = cand[np.unique(key[cand], return_index=True)[1]] if cand.size else cand
    out = keep & own
    out[first] = True
    return out
