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
from .occlusion import fill_holes



@njit(cache=True, inline="always")
def _bilinear_taps(pt, ps, h, w, r0, c0, nr, nc):
    """Bilinear taps of image position (pt, ps), clamped to the image, in a grid starting at (r0, c0).

    Returns (i0, j0, i1, j1, ft, fs): rows i0, i1 and columns j0, j1 of that grid and the weights
    ft, fs of the second row and column.
    """
    qt = min(max(pt, 0.0), h - 1.0) - r0
    qs = min(max(ps, 0.0), w - 1.0) - c0
    i0 = max(0, min(int(math.floor(qt)), nr - 1))
    j0 = max(0, min(int(math.floor(qs)), nc - 1))
    return i0, j0, min(i0 + 1, nr - 1), min(j0 + 1, nc - 1), qt - i0, qs - j0


@njit(cache=True, inline="always")
def _cubic(f):
    """The 4 cubic convolution weights (Keys, a = -1/2) of taps -1, 0, 1, 2 at fraction f."""
    return (((-0.5 * f + 1.0) * f - 0.5) * f, (1.5 * f - 2.5) * f * f + 1.0,
            ((-1.5 * f + 2.0) * f + 0.5) * f, (0.5 * f - 0.5) * f * f)


@njit(cache=True)
def _taps(ds_k, centre, n):
    """Integer offsets floor(d·(centre − i)) and the 4 cubic weights of each view row/column i."""
    off = np.empty(n, np.int64)
    wts = np.empty((n, 4))
    for i in range(n):
        p = ds_k * (centre - i)
        o = int(math.floor(p))
        f = p - o
        off[i] = o
        wts[i, 0], wts[i, 1], wts[i, 2], wts[i, 3] = _cubic(f)
    return off, wts


@njit(cache=True)
def _sample(grey, it, js, toff, twts, soff, swts, x):
    """Shear plane at grey row ``it``, column ``js`` from precomputed taps (see :func:`_taps`)."""
    nv, nu = grey.shape[0], grey.shape[1]
    for v in range(nv):
        i0 = it + toff[v]
        for u in range(nu):
            j0 = js + soff[u]
            acc = 0.0
            for r in range(4):
                row = grey[v, u, i0 - 1 + r]
                acc += twts[v, r] * (swts[u, 0] * row[j0 - 1] + swts[u, 1] * row[j0]
                                     + swts[u, 2] * row[j0 + 1] + swts[u, 3] * row[j0 + 2])
            x[v * nu + u] = acc


@njit(parallel=True, cache=True)
def sweep(grey, g_t0, g_s0, t0, s0, ds, vc, uc, fv, fu, gain, inv_lam1, fmc,
          claims, c_t0, c_s0, h, w, half_step, reach, use_claims, min_visible,
          base, use_base, need, out, var_out, wmax, use_wmax):
    """Criterion of every shear plane of region rows t0.., columns s0.., for each d in ``ds``.

    ``out`` and ``var_out`` (len(ds), nt, ns) receive the criterion and the
    plane variance. With ``use_claims``, a sample is removed (and filled) when
    it falls outside the image, or a ray within ``reach`` pixels (in t and s) of
    its position has a claim above d + half_step; a plane that loses nothing, or keeps fewer than
    ``min_visible`` of its rays, takes ``base`` (when ``use_base``) or its
    unmasked criterion. Planes whose ``need[k, a, b]`` is False take ``base`` at once.
    ``reach`` < 0 checks no claims (only the image bounds remove samples).
    With ``use_wmax`` (``reach`` = 1 only), ``wmax`` = :func:`~stages.depth.occlusion.window_max`
    of ``claims`` answers a sample at a fractional position in both t and s
    with one look-up instead of 16 (the same 4×4 rays); ``out`` may be ``base``.

    Notes
    -----
    ``reach`` = 1 covers the whole cubic footprint of a fractional sample
    position and the neighbours of an integer one: the occluder's edge pixels
    are mixed (anti-aliased) colours that its own centre-view points rarely
    claim, and a cubic tap on them pulls a background sample towards the
    foreground colour. Measured on the "lambertian" scene (9×9 of 128²,
    supersample 4, 64 shears): reach 0 (the 2×2 centre rays) gave BadPix(0.07)
    14.0 % (variance) / 21.7 % (FMC γ = 1), reach 1 gave 9.9 % / 19.4 %, but
    doubled MSE×100 (3.4 → 7.7, variance): a mixed pixel on a foreground
    boundary lost its own centre-view sample to its neighbours' claims at
    background trials and matched the background (87 % of the 415 errors
    > 0.5 px). The view(s) nearest the grid centre therefore keep reach 0.
    """
    nv, nu = grey.shape[0], grey.shape[1]
    n = nv * nu
    nt, ns = out.shape[1], out.shape[2]
    hc, wc = claims.shape[2], claims.shape[3]
    for k in range(ds.shape[0]):
        d = ds[k]
        toff, twts = _taps(d, vc, nv)
        soff, swts = _taps(d, uc, nu)
        for a in prange(nt):
            x = np.empty(n)
            filled = np.empty(n)
            vis = np.empty(n, dtype=np.bool_)
            known = np.empty(n, dtype=np.bool_)
            prev = np.empty(n, dtype=np.bool_)
            t = t0 + a
            for b in range(ns):
                s = s0 + b
                if use_base and not need[k, a, b]:
                    out[k, a, b] = base[k, a, b]
                    var_out[k, a, b] = math.nan
                    continue
                removed = 0
                if use_claims:
                    for v in range(nv):
                        pt = t + d * (vc - v)
                        for u in range(nu):
                            i = v * nu + u
                            vis[i] = True
                            ps = s + d * (uc - u)
                            if pt < 0.0 or pt > h - 1.0 or ps < 0.0 or ps > w - 1.0:
                                vis[i] = False  # the ray leaves the image: a missing sample
                                removed += 1
                                continue
                            if reach < 0.0:
                                continue
                            # The view(s) nearest the grid centre hold the ray under test itself:
                            # only the rays it centres on may remove it.
                            r = 0.0 if abs(v - vc) < 0.5 + 1e-9 and abs(u - uc) < 0.5 + 1e-9 else reach
                            if use_wmax and r == 1.0:
                                ft = math.floor(pt)
                                fs = math.floor(ps)
                                it = int(ft) - c_t0
                                js = int(fs) - c_s0
                                if pt != ft and ps != fs and 0 <= it < hc and 0 <= js < wc:
                                    if wmax[v, u, it, js] > d + half_step:
                                        vis[i] = False
                                        removed += 1
                                    continue
                            rt0 = int(math.floor(pt - r))
                            rt1 = int(math.ceil(pt + r))
                            rs0 = int(math.floor(ps - r))
                            rs1 = int(math.ceil(ps + r))
                            for rt in range(rt0, rt1 + 1):
                                if rt < 0 or rt >= h or rt < c_t0 or rt >= c_t0 + hc:
                                    continue
                                for rs in range(rs0, rs1 + 1):
                                    if rs < 0 or rs >= w or rs < c_s0 or rs >= c_s0 + wc:
                                        continue
                                    if vis[i] and claims[v, u, rt - c_t0, rs - c_s0] > d + half_step:
                                        vis[i] = False
                                        removed += 1
                                        break
                                if not vis[i]:
                                    break
                if removed == 0 or n - removed < min_visible * n:
                    if use_base:
                        out[k, a, b] = base[k, a, b]
                        var_out[k, a, b] = math.nan
                        continue
                    _sample(grey, t - g_t0, s - g_s0, toff, twts, soff, swts, x)
                    c, var = plane_criterion(x, nv, nu, fv, fu, gain, inv_lam1, fmc)
                else:
                    _sample(grey, t - g_t0, s - g_s0, toff, twts, soff, swts, x)
                    fill_holes(x, vis, nv, nu, filled, known, prev)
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
def readout(cost, k_t0, k_s0, ds, vc, uc, h, w, claims, c_t0, c_s0, t0, s0, out):
    """Disparity of every ray of every view from a centre-grid cost volume and the claims.

    Parameters
    ----------
    cost : float32 (steps, hk, wk)
        Criterion on centre-view rows k_t0.., columns k_s0.., for disparities ``ds``
        (descending, equally spaced).
    vc, uc : float
        Centre of the camera grid.
    claims : float32 (nv, nu, hc, wc)
        Claim maps (rows c_t0.., columns c_s0..); a claimed ray takes its claim.
    out : float32 (nv, nu, nt, ns)
        Rays at rows t0.., columns s0.. of every view.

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
    nv, nu, nt, ns = out.shape
    for job in prange(nv * nu * nt):
        v = job // (nu * nt)
        u = (job // nt) % nu
        a = job % nt
        dv = v - vc
        du = u - uc
        vals = np.empty(steps)
        t = t0 + a
        for b in range(ns):
            s = s0 + b
            cl = claims[v, u, t - c_t0, s - c_s0]
            if cl > -np.inf:
                out[v, u, a, b] = cl
                continue
            best = np.inf
            kb = 0
            for k in range(steps):
                i0, j0, i1, j1, ft, fs = _bilinear_taps(t + ds[k] * dv, s + ds[k] * du, h, w, k_t0, k_s0, hk, wk)
                c = ((1.0 - ft) * ((1.0 - fs) * cost[k, i0, j0] + fs * cost[k, i0, j1])
                     + ft * ((1.0 - fs) * cost[k, i1, j0] + fs * cost[k, i1, j1]))
                vals[k] = c
                if c < best:
                    best = c
                    kb = k
            off = 0.0
            if 0 < kb < steps - 1:
                off = parabola_offset(vals[kb - 1], vals[kb], vals[kb + 1])
            out[v, u, a, b] = ds[kb] - off * step


@njit(parallel=True, cache=True)
def sweep_unmasked(grey, g_t0, g_s0, t0, s0, ds, vc, uc, fv, fu, gain, inv_lam1, fmc, out, var_out):
    """:func:`sweep` without claims, a whole row of shear planes at a time.

    For one d the fractional shift of a view is the same at every pixel, so
    each view's row is interpolated separably (4 taps down, 4 across) and the
    criterion's sums are accumulated over the views: Σx, Σx², Σf·x, Σf²·x,
    Σf²·x² and, over neighbouring views a, b, Σ(f_a x_a − f_b x_b)² and
    Σ(f_a x_a − f_b x_b)(f_a − f_b), from which the mean-subtracted,
    apodized energies of :func:`~stages.depth.criteria.plane_criterion` follow.
    """
    nv, nu = grey.shape[0], grey.shape[1]
    n = nv * nu
    nt, ns = out.shape[1], out.shape[2]
    f1 = 0.0
    f2 = 0.0
    kk = 0.0
    for v in range(nv):
        for u in range(nu):
            f = fv[v] * fu[u]
            f1 += f
            f2 += f * f
            if u > 0:
                kk += (f - fv[v] * fu[u - 1]) ** 2
            if v > 0:
                kk += (f - fv[v - 1] * fu[u]) ** 2
    for k in range(ds.shape[0]):
        d = ds[k]
        for a in prange(nt):
            acc = np.zeros((7, ns))
            rows = np.empty((nu, ns))
            prev = np.empty((nu, ns))
            tmp = np.empty(ns + 3)
            t = t0 + a
            for v in range(nv):
                pt = t + d * (vc - v) - g_t0
                i0 = int(math.floor(pt))
                f = pt - i0
                w0, w1, w2, w3 = _cubic(f)
                for u in range(nu):
                    ps = s0 + d * (uc - u) - g_s0
                    j0 = int(math.floor(ps))
                    g = ps - j0
                    b0, b1, b2, b3 = _cubic(g)
                    img = grey[v, u]
                    for c in range(ns + 3):
                        j = j0 - 1 + c
                        tmp[c] = (w0 * img[i0 - 1, j] + w1 * img[i0, j] + w2 * img[i0 + 1, j]
                                  + w3 * img[i0 + 2, j])
                    fa = fv[v] * fu[u]
                    fl = fv[v] * fu[u - 1] if u > 0 else 0.0
                    fup = fv[v - 1] * fu[u] if v > 0 else 0.0
                    for b in range(ns):
                        x = b0 * tmp[b] + b1 * tmp[b + 1] + b2 * tmp[b + 2] + b3 * tmp[b + 3]
                        rows[u, b] = x
                        acc[0, b] += x
                        acc[1, b] += x * x
                        if fmc:
                            fx = fa * x
                            acc[2, b] += fx
                            acc[3, b] += fa * fx
                            acc[4, b] += fx * fx
                            if u > 0:
                                dd = fx - fl * rows[u - 1, b]
                                acc[5, b] += dd * dd
                                acc[6, b] += dd * (fa - fl)
                            if v > 0:
                                dd = fx - fup * prev[u, b]
                                acc[5, b] += dd * dd
                                acc[6, b] += dd * (fa - fup)
                for u in range(nu):
                    for b in range(ns):
                        prev[u, b] = rows[u, b]
            for b in range(ns):
                m = acc[0, b] / n
                var = max(acc[1, b] / n - m * m, 0.0)
                var_out[k, a, b] = var
                if not fmc:
                    out[k, a, b] = var
                    continue
                sy = acc[2, b] - m * f1
                e0 = acc[4, b] - 2.0 * m * acc[3, b] + m * m * f2 - sy * sy / n
                e1 = acc[5, b] - 2.0 * m * acc[6, b] + m * m * kk
                out[k, a, b] = ((1.0 - gain) * e0 + gain * inv_lam1 * e1) / n


@njit(parallel=True, cache=True)
def needed_points(need, g_t0, g_s0, ds, vc, uc, h, w, claims, c_t0, c_s0, t0, s0, nt, ns):
    """Mark (in ``need[k]``, centre rows g_t0.., columns g_s0..) the planes :func:`readout` reads.

    For every unclaimed ray of every view (v, u) in rows t0..t0+nt, columns
    s0..s0+ns and every shear k, the four bilinear neighbours of the centre
    point q = r + d_k·(v − vc, u − uc) (clamped as :func:`readout` clamps it).
    Threads only ever write True, so their overlapping writes commute.
    """
    steps, hn, wn = need.shape
    nv, nu = claims.shape[0], claims.shape[1]
    for job in prange(nv * nu * nt):
        v = job // (nu * nt)
        u = (job // nt) % nu
        a = job % nt
        dv = v - vc
        du = u - uc
        t = t0 + a
        for b in range(ns):
            s = s0 + b
            if claims[v, u, t - c_t0, s - c_s0] > -np.inf:
                continue
            for k in range(steps):
                i0, j0, i1, j1, _, _ = _bilinear_taps(t + ds[k] * dv, s + ds[k] * du, h, w, g_t0, g_s0, hn, wn)
                need[k, i0, j0] = True
                need[k, i0, j1] = True
                need[k, i1, j0] = True
                need[k, i1, j1] = True


@njit(parallel=True, cache=True)
def leaving_planes(need, g_t0, g_s0, ds, vc, uc, h, w):
    """Mark (in ``need[k]``) the planes one of whose samples at shear ``ds[k]`` falls outside the image."""
    steps, hn, wn = need.shape
    for k in prange(steps):
        rt = abs(ds[k]) * vc
        rs = abs(ds[k]) * uc
        for i in range(hn):
            t = g_t0 + i
            out_t = t - rt < 0.0 or t + rt > h - 1.0
            for j in range(wn):
                s = g_s0 + j
                need[k, i, j] = out_t or s - rs < 0.0 or s + rs > w - 1.0
