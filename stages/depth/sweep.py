"""The shear sweep: a criterion per centre-view pixel and trial disparity (numba kernels).

``sweep`` evaluates, for each disparity of a list and every centre-view pixel
of a region, the criterion of its shear plane — with the rays claimed by
nearer points removed and filled (occlusion handling) when a claim map is
given. ``readout`` turns such a cost volume into the disparity of every ray
of one view.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .criteria import plane_criterion
from .epi import sample_plane
from .occlusion import fill_holes


@njit(parallel=True, cache=True)
def sweep(grey, g_t0, g_s0, t0, s0, ds, vc, uc, fv, fu, gain, inv_lam1, fmc,
          claims, c_t0, c_s0, h, w, half_step, use_claims, min_visible,
          base, use_base, out, var_out):
    """Criterion of every shear plane of region rows t0.., columns s0.., for each d in ``ds``.

    ``out`` and ``var_out`` (len(ds), nt, ns) receive the criterion and the
    plane variance. With ``use_claims``, a sample is removed (and filled) when
    one of the up to 2×2 rays its interpolation centres on has a claim above
    d + half_step; a plane that loses nothing, or keeps fewer than
    ``min_visible`` of its rays, takes ``base`` (when ``use_base``) or its
    unmasked criterion.
    """
    nv, nu = grey.shape[0], grey.shape[1]
    n = nv * nu
    nt, ns = out.shape[1], out.shape[2]
    hc, wc = claims.shape[2], claims.shape[3]
    for k in range(ds.shape[0]):
        d = ds[k]
        for a in prange(nt):
            x = np.empty(n)
            filled = np.empty(n)
            vis = np.empty(n, dtype=np.bool_)
            t = t0 + a
            for b in range(ns):
                s = s0 + b
                removed = 0
                if use_claims:
                    for v in range(nv):
                        pt = t + d * (vc - v)
                        rt0 = int(math.floor(pt))
                        rt1 = rt0 + 1 if pt > rt0 else rt0
                        for u in range(nu):
                            i = v * nu + u
                            vis[i] = True
                            ps = s + d * (uc - u)
                            rs0 = int(math.floor(ps))
                            rs1 = rs0 + 1 if ps > rs0 else rs0
                            for rt in range(rt0, rt1 + 1):
                                if rt < 0 or rt >= h or rt < c_t0 or rt >= c_t0 + hc:
                                    continue
                                for rs in range(rs0, rs1 + 1):
                                    if rs < 0 or rs >= w or rs < c_s0 or rs >= c_s0 + wc:
                                        continue
                                    if vis[i] and claims[v, u, rt - c_t0, rs - c_s0] > d + half_step:
                                        vis[i] = False
                                        removed += 1
                if removed == 0 or n - removed < min_visible * n:
                    if use_base:
                        out[k, a, b] = base[k, a, b]
                        var_out[k, a, b] = math.nan
                        continue
                    sample_plane(grey, g_t0, g_s0, t, s, d, vc, uc, x)
                    c, var = plane_criterion(x, nv, nu, fv, fu, gain, inv_lam1, fmc)
                else:
                    sample_plane(grey, g_t0, g_s0, t, s, d, vc, uc, x)
                    fill_holes(x, vis, nv, nu, filled)
                    c, var = plane_criterion(filled, nv, nu, fv, fu, gain, inv_lam1, fmc)
                    if not fmc:
                        mean = 0.0
                        for i in range(n):
                            if vis[i]:
                                mean += x[i]
                        mean /= n - removed
                        var = 0.0
                        for i in range(n):
                            if vis[i]:
                                var += (x[i] - mean) ** 2
                        var /= n - removed
                        c = var
                out[k, a, b] = c
                var_out[k, a, b] = var


@njit(cache=True)
def parabola_offset(cm, c0, cp):
    """Sub-step offset in [−0.5, 0.5] of the vertex of the parabola through (−1, cm), (0, c0), (1, cp)."""
    den = cm - 2.0 * c0 + cp
    if not (den > 0.0) or not math.isfinite(den):
        return 0.0
    off = 0.5 * (cm - cp) / den
    return min(0.5, max(-0.5, off))


@njit(parallel=True, cache=True)
def readout(cost, k_t0, k_s0, ds, dv, du, h, w, claims, c_t0, c_s0, t0, s0, out):
    """Disparity of every ray of one view from a centre-grid cost volume and the claims.

    Parameters
    ----------
    cost : float32 (steps, hk, wk)
        Criterion on centre-view rows k_t0.., columns k_s0.., for disparities ``ds``
        (descending, equally spaced).
    dv, du : float
        The view's offset (v − vc, u − uc) from the grid centre.
    claims : float32 (hc, wc)
        The view's claim map (rows c_t0.., columns c_s0..); a claimed ray takes
        its claim.
    out : float32 (nt, ns)
        Rays at rows t0.., columns s0.. of the view.

    Notes
    -----
    The plane through ray r of view (v, u) at disparity d is the plane of centre
    pixel q = r + d·(v − vc, u − uc) (clamped to the image); its cost is read
    bilinearly, the smallest one wins and a parabola through its neighbours
    refines it to a fraction of a step.
    """
    steps = ds.shape[0]
    hk, wk = cost.shape[1], cost.shape[2]
    step = (ds[0] - ds[steps - 1]) / max(steps - 1, 1)
    nt, ns = out.shape
    for a in prange(nt):
        vals = np.empty(steps)
        t = t0 + a
        for b in range(ns):
            s = s0 + b
            cl = claims[t - c_t0, s - c_s0]
            if cl > -np.inf:
                out[a, b] = cl
                continue
            best = np.inf
            kb = 0
            for k in range(steps):
                qt = min(max(t + ds[k] * dv, 0.0), h - 1.0) - k_t0
                qs = min(max(s + ds[k] * du, 0.0), w - 1.0) - k_s0
                i0 = max(0, min(int(math.floor(qt)), hk - 1))
                j0 = max(0, min(int(math.floor(qs)), wk - 1))
                i1 = min(i0 + 1, hk - 1)
                j1 = min(j0 + 1, wk - 1)
                ft = qt - i0
                fs = qs - j0
                c = ((1.0 - ft) * ((1.0 - fs) * cost[k, i0, j0] + fs * cost[k, i0, j1])
                     + ft * ((1.0 - fs) * cost[k, i1, j0] + fs * cost[k, i1, j1]))
                vals[k] = c
                if c < best:
                    best = c
                    kb = k
            off = 0.0
            if 0 < kb < steps - 1:
                off = parabola_offset(vals[kb - 1], vals[kb], vals[kb + 1])
            out[a, b] = ds[kb] - off * step
