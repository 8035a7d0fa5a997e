"""Fast layered evaluator of the per-tile point-source sum, with a checked error bound.

Around the centre C of a block of the footprint, the distance from source m is expanded to
third order in the block coordinates (xi, eta) (unit vector n = (a, b, .) from the source to C,
r0 = |C - P_m|):

    r = r0 + a xi + b eta + [(1 - a^2) xi^2 + (1 - b^2) eta^2 - 2 a b xi eta] / (2 r0)
        - [a (1 - a^2) xi^3 + b (1 - b^2) eta^3] / (2 r0^2) + (mixed cubic terms) + O(4).

Everything except the cross term is a product of a function of xi and a function of eta,
so for sources sharing the cross curvature kappa = a b / r0 the block field is one matrix
product  U = Ey^T diag(c) Ex  times exp(-i k kappa xi eta). Sources are therefore binned into
layers of equal kappa (layer width from the tolerance); blocks are small enough that the
dropped mixed cubic terms stay below the tolerance. The amplitude 1/r is expanded to first
order, (1/r0) exp(-(a xi + b eta)/r0).

Error bound: every call evaluates the exact sum at ``checks`` random samples of the block
and, if the relative RMS error there exceeds ``tolerance``, recomputes the whole plane with
the exact kernel (:func:`stages.holo.pointsum.point_sum`), so the result always meets the bound
at the checked samples.

Notes
-----
The issue sketch asks for depth layers propagated plane-to-plane with ``rs``/``asm``. For the
light-field holograms of this project a tile is in the far field of its sources (Fresnel
number (b/2)^2 / (lambda Z) ~ 0.25 for b = 1 cm, Z = 1 m, lambda = b / (2 f_px)), and a depth
layer's sources spread over the camera's whole field of view (2 Z tan(theta) ~ 7000 samples
for a ~100-sample tile), so a plane-to-plane propagation would cost far more than the exact sum.
The curvature layers above are the far-field counterpart: same role (sources binned by a
geometric parameter, each bin evaluated at once), two orders of magnitude faster here.
"""

from __future__ import annotations

import math
import warnings

import numba
import numpy as np

from stages.holo.pointsum import _prepare, _sincos, point_sum

#: Samples of each plane checked against the exact sum.
CHECKS = 32


def _block_size(k, r_min, mixed, tol_phase, pitch, limit):
    """Block side (samples) keeping the mixed cubic phase k m |xi|^3 below tol_phase.

    ``mixed`` bounds (|b (3a^2 - 1)| + |a (3b^2 - 1)|) / 2 over the sources, the coefficient of
    the dropped terms xi^2 eta and xi eta^2 (divided by r0^2), so k mixed (B p / 2)^3 / r0^2 <= tol.
    """
    side = 2 * (tol_phase * r_min ** 2 / (k * max(mixed, 1e-6))) ** (1 / 3) / pitch
    return max(8, min(int(limit), int(side)))


@numba.njit(parallel=True, fastmath=True, cache=True)
def _bin_products(ex_re, ex_im, ey_re, ey_im, order, starts, kappa, k, eta, xi, out_re, out_im):
    """out[i, j] += sum_bins exp(-i k kappa_b eta_i xi_j) sum_{m in bin b} ey[m, i] ex[m, j].

    One matrix product per curvature bin, written out so that it runs single-threaded per row
    (multithreaded BLAS on tiny products is ~100x slower on a loaded 2-core machine).
    """
    ny = ey_re.shape[1]
    nx = ex_re.shape[1]
    nb = starts.shape[0] - 1
    for i in numba.prange(ny):
        acc_re = np.empty(nx, np.float32)
        acc_im = np.empty(nx, np.float32)
        for q in range(nb):
            acc_re[:] = 0
            acc_im[:] = 0
            for p in range(starts[q], starts[q + 1]):
                m = order[p]
                yr = ey_re[m, i]
                yi = ey_im[m, i]
                for j in range(nx):
                    xr = ex_re[m, j]
                    xim = ex_im[m, j]
                    acc_re[j] += yr * xr - yi * xim
                    acc_im[j] += yr * xim + yi * xr
            c = -k * kappa[q] * eta[i]
            for j in range(nx):
                sn, cs = _sincos(c * xi[j])
                out_re[i, j] += acc_re[j] * cs - acc_im[j] * sn
                out_im[i, j] += acc_re[j] * sn + acc_im[j] * cs


@numba.njit(parallel=True, fastmath=True, cache=True)
def _separable(a, r0, coef_re, coef_im, u, w, k):
    """exp(i k (a u + (1 - a^2) u^2 / (2 r0) - a (1 - a^2) u^3 / (2 r0^2)) - a u / r0) w(u) coef, float32."""
    ns = a.shape[0]
    nu = u.shape[0]
    re = np.empty((ns, nu), np.float32)
    im = np.empty((ns, nu), np.float32)
    for m in numba.prange(ns):
        am = a[m]
        c2 = (1 - am * am) / (2 * r0[m])
        c3 = -am * (1 - am * am) / (2 * r0[m] * r0[m])
        g = -am / r0[m]
        for j in range(nu):
            x = u[j]
            sn, cs = _sincos(k * x * (am + x * (c2 + x * c3)))
            gx = g * x  # |gx| <= block / r0 ~ 1e-2: exp to second order (error < 2e-7)
            mag = (1 + gx * (1 + gx * np.float32(0.5))) * w[j]
            re[m, j] = mag * (cs * coef_re[m] - sn * coef_im[m])
            im[m, j] = mag * (sn * coef_re[m] + cs * coef_im[m])
    return re, im


def _block(coef, a, b, r0, bins, kappa, k, xi, eta, wx, wy):
    """Sum over the sources of one tile on a block with local coordinates xi (cols), eta (rows)."""
    one = np.ones(a.shape[0], np.float32)
    zero = np.zeros(a.shape[0], np.float32)
    f32 = np.float32
    ex_re, ex_im = _separable(a.astype(f32), r0.astype(f32), one, zero, xi[0].astype(f32), wx[0].astype(f32), f32(k))
    ey_re, ey_im = _separable(b.astype(f32), r0.astype(f32), coef.real.astype(f32), coef.imag.astype(f32),
                              eta[0].astype(f32), wy[0].astype(f32), f32(k))
    order = np.argsort(bins, kind="stable").astype(np.int64)
    starts = np.searchsorted(bins[order], np.arange(bins.max() + 2)).astype(np.int64)
    out_re = np.zeros((eta.size, xi.size), np.float32)
    out_im = np.zeros_like(out_re)
    _bin_products(ex_re, ex_im, ey_re, ey_im, order, starts, kappa.astype(f32), f32(k), eta[0].astype(f32),
                  xi[0].astype(f32), out_re, out_im)
    return out_re + 1j * out_im


def layered_sum(shape, *, origin, pitch, positions, amplitudes, phases, wavelengths,
                footprints=None, tiles=None, weights=None, tolerance=0.01, block=128, seed=0):
    """The sum of :func:`stages.holo.pointsum.point_sum`, by curvature layers (see module doc).

    Parameters
    ----------
    shape, origin, pitch, positions, amplitudes, phases, wavelengths, footprints, tiles, weights
        As for :func:`~stages.holo.pointsum.point_sum`. Sources sharing a tile index must share
        one footprint (true for the hologram stage: a tile's sources cover the tile).
    tolerance : float
        Bound on the relative RMS error against the exact sum, enforced at ``CHECKS`` random
        samples (exact fallback when exceeded).
    block : int
        Largest block side (samples); smaller blocks are used where the cubic terms require.

    Returns
    -------
    ndarray, shape (c, ny, nx), complex64
    """
    a = _prepare(shape, origin, pitch, positions, amplitudes, phases, wavelengths, footprints, tiles, weights)
    positions = np.asarray(positions, np.float64).reshape(-1, 3)
    phases = np.broadcast_to(np.asarray(phases, np.float64), (positions.shape[0],))
    nc, ny, nx = a["nc"], a["ny"], a["nx"]
    out = np.zeros((nc, ny, nx), np.complex64)
    if positions.shape[0] == 0:
        return out
    tol_phase = tolerance / 2
    tile_ids = a["tile"]
    for t in np.unique(tile_ids):
        idx = np.nonzero(tile_ids == t)[0]
        r0_, r1_, c0_, c1_ = a["row0"][idx[0]], a["row1"][idx[0]], a["col0"][idx[0]], a["col1"][idx[0]]
        if r1_ <= r0_ or c1_ <= c0_:
            continue
        src = positions[idx]
        amp = np.asarray(a["amp"], np.float64)[idx]
        for c in range(nc):
            k = 2 * np.pi / a["wavelengths"][c]
            rmin = float(np.min(-src[:, 2]))
            bsz = _block_size(k, rmin, mixed_bound(src, (c0_ + c1_) / 2, (r0_ + r1_) / 2, origin, pitch),
                              tol_phase, pitch, block)
            for i0 in range(r0_, r1_, bsz):
                i1 = min(i0 + bsz, r1_)
                for j0 in range(c0_, c1_, bsz):
                    j1 = min(j0 + bsz, c1_)
                    ys = origin[0] + np.arange(i0, i1) * pitch
                    xs = origin[1] + np.arange(j0, j1) * pitch
                    yc, xc = 0.5 * (ys[0] + ys[-1]), 0.5 * (xs[0] + xs[-1])
                    d = np.stack([xc - src[:, 0], yc - src[:, 1], -src[:, 2]], axis=-1)
                    r0 = np.linalg.norm(d, axis=-1)
                    na, nb = d[:, 0] / r0, d[:, 1] / r0
                    coef = amp[:, c] / r0 * np.exp(1j * np.mod(k * r0 + phases[idx], 2 * np.pi))
                    kappa = na * nb / r0
                    xi = (xs - xc)[None, :]
                    eta = (ys - yc)[None, :]
                    reach = max(abs(xi).max() * abs(eta).max(), 1e-30)
                    width = 2 * tol_phase / (k * reach)
                    bins = np.floor((kappa - kappa.min()) / width).astype(np.int64)
                    centres = kappa.min() + (np.arange(bins.max() + 1) + 0.5) * width
                    out[c, i0:i1, j0:j1] += _block(coef, na, nb, r0, bins, centres, k, xi, eta,
                                                   a["wx"][t, j0:j1][None, :], a["wy"][t, i0:i1][None, :])
    error = checked_error(out, a, positions, phases, origin, pitch, seed)
    if error > tolerance:
        warnings.warn(f"layered evaluator: relative RMS error {error:.2%} > tolerance "
                      f"{tolerance:.2%} at the checked samples; recomputed with the exact sum", RuntimeWarning)
        return point_sum(shape, origin=origin, pitch=pitch, positions=positions, amplitudes=amplitudes,
                         phases=phases, wavelengths=wavelengths, footprints=footprints, tiles=tiles,
                         weights=weights)
    return out


def mixed_bound(src, col, row, origin, pitch):
    """Largest (|b (3a^2 - 1)| + |a (3b^2 - 1)|) / 2 of the sources seen from sample (row, col)."""
    d = np.stack([origin[1] + col * pitch - src[:, 0], origin[0] + row * pitch - src[:, 1], -src[:, 2]], -1)
    n = d / np.linalg.norm(d, axis=-1, keepdims=True)
    a, b = np.abs(n[:, 0]), np.abs(n[:, 1])
    return float(np.max(b * np.abs(3 * a ** 2 - 1) + a * np.abs(3 * b ** 2 - 1)) / 2) + 0.05


@numba.njit(parallel=True, cache=True)
def _exact_points(px, py, sx, sy, sz, amp, ph, k, row0, row1, col0, col1, tile, wy, wx, rows, cols, out_re, out_im):
    for q in numba.prange(rows.shape[0]):
        i, j = rows[q], cols[q]
        re = 0.0
        im = 0.0
        for m in range(sx.shape[0]):
            if i < row0[m] or i >= row1[m] or j < col0[m] or j >= col1[m]:
                continue
            r = math.sqrt((px[q] - sx[m]) ** 2 + (py[q] - sy[m]) ** 2 + sz[m] ** 2)
            w = amp[m] * wy[tile[m], i] * wx[tile[m], j] / r
            re += w * math.cos(k * r + ph[m])
            im += w * math.sin(k * r + ph[m])
        out_re[q] = re
        out_im[q] = im


def exact_at(a, positions, phases, origin, pitch, rows, cols):
    """Exact float64 sum (no fast math) at samples (rows[q], cols[q]), shape (c, n)."""
    rows = np.asarray(rows, np.int64)
    cols = np.asarray(cols, np.int64)
    out = np.empty((a["nc"], rows.size), np.complex128)
    re = np.empty(rows.size)
    im = np.empty(rows.size)
    for c in range(a["nc"]):
        _exact_points(origin[1] + cols * pitch, origin[0] + rows * pitch, positions[:, 0], positions[:, 1],
                      positions[:, 2], np.asarray(a["amp"][:, c], np.float64), np.asarray(phases, np.float64),
                      2 * np.pi / a["wavelengths"][c], a["row0"], a["row1"], a["col0"], a["col1"], a["tile"],
                      a["wy"].astype(np.float64), a["wx"].astype(np.float64), rows, cols, re, im)
        out[c] = re + 1j * im
    return out


def checked_error(out, a, positions, phases, origin, pitch, seed):
    """Relative RMS error of ``out`` against the exact sum at CHECKS random samples."""
    rng = np.random.default_rng(seed)
    n = min(CHECKS, a["ny"] * a["nx"])
    rows = rng.integers(0, a["ny"], n)
    cols = rng.integers(0, a["nx"], n)
    ref = exact_at(a, positions, phases, origin, pitch, rows, cols)
    got = out[:, rows, cols]
    denom = np.sum(np.abs(ref) ** 2)
    return float(np.sqrt(np.sum(np.abs(got - ref) ** 2) / denom)) if denom > 0 else 0.0
