"""Occlusion handling: rays claimed by a found point leave the later shears (Sect. 6.3.1).

Claims are kept per ray (view (v, u), pixel (t, s)) as the disparity of the
nearest point that has claimed it (−inf: unclaimed). While a point is tested at
disparity d, the rays claimed by a point nearer than d (claim > d + Δ/2) are
left out of its shear plane, and the holes are filled from their neighbours
by a normalised 3×3 Gauss filter, so that missing samples do not read as high
frequencies.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

#: The 3×3 Gauss kernel [1, 2, 1] ⊗ [1, 2, 1] / 16 used to fill holes.
GAUSS3 = np.outer([1.0, 2.0, 1.0], [1.0, 2.0, 1.0]) / 16.0


def no_claims(shape) -> np.ndarray:
    """A claim map with every ray unclaimed (−inf), float32."""
    return np.full(shape, -np.inf, dtype=np.float32)


@njit(cache=True)
def fill_holes(x, visible, nv, nu, out, known, prev):
    """Fill the invisible samples of a flattened (nv, nu) plane by a normalised 3×3 Gauss.

    Each pass sets every hole with at least one known 8-neighbour to the
    Gauss-weighted mean of its known neighbours (weights 4 centre, 2 edge,
    1 corner); passes repeat until no hole is left. Visible samples are
    copied unchanged. ``known`` and ``prev`` are bool work buffers of nv·nu.
    Returns False if nothing is visible.
    """
    n = nv * nu
    count = 0
    for i in range(n):
        known[i] = visible[i]
        out[i] = x[i] if visible[i] else 0.0
        count += visible[i]
    if count == 0:
        return False
    while count < n:
        for i in range(n):
            prev[i] = known[i]
        for v in range(nv):
            for u in range(nu):
                i = v * nu + u
                if prev[i]:
                    continue
                acc = 0.0
                wsum = 0.0
                for dv in range(-1, 2):
                    vv = v + dv
                    if vv < 0 or vv >= nv:
                        continue
                    for du in range(-1, 2):
                        uu = u + du
                        if uu < 0 or uu >= nu or not prev[vv * nu + uu]:
                            continue
                        w = (2.0 - abs(dv)) * (2.0 - abs(du))
                        acc += w * out[vv * nu + uu]
                        wsum += w
                if wsum > 0.0:
                    out[i] = acc / wsum
                    known[i] = True
                    count += 1
    return True


@njit(cache=True, inline="always")
def _claim(claims, c_t0, c_s0, qt, qs, d, vc, uc, h, w):
    """Point (qt, qs) of the centre view at disparity d claims its ray in every view (max = nearest)."""
    nv, nu, hc, wc = claims.shape
    for v in range(nv):
        rt = int(math.floor(qt + d * (vc - v) + 0.5))
        if rt < 0 or rt >= h or rt < c_t0 or rt >= c_t0 + hc:
            continue
        for u in range(nu):
            rs = int(math.floor(qs + d * (uc - u) + 0.5))
            if rs < 0 or rs >= w or rs < c_s0 or rs >= c_s0 + wc:
                continue
            if d > claims[v, u, rt - c_t0, rs - c_s0]:
                claims[v, u, rt - c_t0, rs - c_s0] = d


@njit(cache=True)
def claim_rays(claims, c_t0, c_s0, disparity, q_t0, q_s0, vc, uc, h, w):
    """Let every point with a finite ``disparity`` claim the rays of its shear plane.

    Parameters
    ----------
    claims : float32 array (nv, nu, hc, wc)
        Claim map of image rows c_t0.. and columns c_s0..; updated in place
        with the maximum (nearest) claiming disparity.
    disparity : float array (nq_t, nq_s)
        Disparity of the centre-view points at image rows q_t0.., columns
        q_s0..; NaN for points that claim nothing.
    vc, uc : float
        Centre of the camera grid. h, w : image size (rays outside it do not exist).

    Notes
    -----
    The point at centre pixel q with disparity d is seen in view (v, u) at
    q + d·(vc − v, uc − u); the nearest pixel there is its ray.
    """
    for a in range(disparity.shape[0]):
        for b in range(disparity.shape[1]):
            d = disparity[a, b]
            if math.isfinite(d):
                _claim(claims, c_t0, c_s0, q_t0 + a, q_s0 + b, d, vc, uc, h, w)


@njit(cache=True)
def claim_nearest_first(claims, c_t0, c_s0, disparity, q_t0, q_s0, vc, uc, h, w, tolerance, reach):
    """Let points claim their rays nearest first, each only if no nearer point owns one of them.

    Parameters
    ----------
    claims : float32 array (nv, nu, hc, wc)
        Claim map of image rows c_t0.. and columns c_s0.. (see :func:`claim_rays`), updated in place.
    disparity : float array (nq_t, nq_s)
        Candidate disparity of the centre-view points at rows q_t0.., columns
        q_s0..; NaN for points that are no candidates.
    tolerance : float
        A ray counts as owned by a nearer point when its claim exceeds the
        candidate's disparity by more than this (pixels per view step).
    reach : float
        Pixels (in t and s) around each ray's position searched for such a
        claim; the view(s) nearest the grid centre search their own ray only.

    Returns
    -------
    accepted : bool array (nq_t, nq_s)
        The candidates that claimed their rays.

    Notes
    -----
    Occluded points lie farther than their occluders (Sect. 6.3.1), so
    candidates are taken from the nearest disparity to the farthest. A
    candidate one of whose rays (within ``reach``) is already owned by a
    nearer point is occluded in that view: its criterion, evaluated with all
    rays, mixes the occluder into its plane and its minimum cannot be
    trusted, and its claim would take rays the nearer point owns. It claims
    nothing and is left to the pass that removes the claimed rays.
    """
    nv, nu, hc, wc = claims.shape
    nq_t, nq_s = disparity.shape
    flat = np.empty(nq_t * nq_s)
    for a in range(nq_t):
        for b in range(nq_s):
            d = disparity[a, b]
            flat[a * nq_s + b] = d if math.isfinite(d) else -np.inf
    order = np.argsort(-flat, kind="mergesort")
    accepted = np.zeros((nq_t, nq_s), dtype=np.bool_)
    for idx in order:
        d = flat[idx]
        if not d > -np.inf:
            break
        a = idx // nq_s
        b = idx % nq_s
        blocked = False
        for v in range(nv):
            pt = q_t0 + a + d * (vc - v)
            for u in range(nu):
                ps = q_s0 + b + d * (uc - u)
                r = 0.0 if abs(v - vc) < 0.5 + 1e-9 and abs(u - uc) < 0.5 + 1e-9 else reach
                for rt in range(int(math.floor(pt - r + 0.5)), int(math.floor(pt + r + 0.5)) + 1):
                    if rt < 0 or rt >= h or rt < c_t0 or rt >= c_t0 + hc:
                        continue
                    for rs in range(int(math.floor(ps - r + 0.5)), int(math.floor(ps + r + 0.5)) + 1):
                        if rs < 0 or rs >= w or rs < c_s0 or rs >= c_s0 + wc:
                            continue
                        if claims[v, u, rt - c_t0, rs - c_s0] > d + tolerance:
                            blocked = True
                            break
                    if blocked:
                        break
                if blocked:
                    break
            if blocked:
                break
        if blocked:
            continue
        accepted[a, b] = True
        _claim(claims, c_t0, c_s0, q_t0 + a, q_s0 + b, d, vc, uc, h, w)
    return accepted


@njit(parallel=True, cache=True)
def window_max(claims, out):
    """``out[v, u, i, j]`` = max of ``claims[v, u, i−1..i+2, j−1..j+2]`` (inside the array).

    The 4×4 rays a 1-px reach covers around a sample at a fractional
    position (floor = (i, j)): the removal test of the sweep in one look-up.
    """
    nv, nu, hc, wc = claims.shape
    for job in prange(nv * nu):
        v = job // nu
        u = job % nu
        rows = np.empty((hc, wc), np.float32)
        for i in range(hc):
            for j in range(wc):
                m = -np.inf
                for r in range(max(i - 1, 0), min(i + 3, hc)):
                    if claims[v, u, r, j] > m:
                        m = claims[v, u, r, j]
                rows[i, j] = m
        for i in range(hc):
            for j in range(wc):
                m = -np.inf
                for c in range(max(j - 1, 0), min(j + 3, wc)):
                    if rows[i, c] > m:
                        m = rows[i, c]
                out[v, u, i, j] = m
