"""Exact point-source sum on a sampled plane (thesis Eq. 4.2, Sect. 6.3.2).

U(x, y) = sum_m A_m w_m(x, y) exp(i (k r_m + phi_m)) / r_m,  r_m = |P - P_m|,

evaluated only over each source's rectangular footprint. The fast kernel runs
in numba, parallel over rows, in float32 with the accurate phase split

    k r = k z + k rho^2 / (r + z),   rho^2 = dx^2 + dy^2,

where ``k z`` (up to ~1e6 rad) is reduced modulo 2 pi in float64 once per
source and only the small remainder is formed in float32 (DEPENDENCIES.md:
naive float32 ``k*r`` is ~5 % wrong at 10 cm). sin/cos are evaluated by a
vectorisable float32 polynomial after Cody-Waite range reduction (no SVML on
this machine), max error ~1e-6 on the reduced argument.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_TWO_PI = 2.0 * math.pi


@numba.njit(inline="always", fastmath=True)
def _sincos(x):
    # Cody-Waite reduction to [-pi, pi] with a 2-part 2*pi, then to [-pi/2, pi/2].
    n = math.floor(x * np.float32(0.15915494309189535) + np.float32(0.5))
    y = x - n * np.float32(6.28125) - n * np.float32(0.0019353071795864769)
    sgn = np.float32(1.0)
    if y > np.float32(1.5707963267948966):
        y = np.float32(3.141592653589793) - y
        sgn = np.float32(-1.0)
    elif y < np.float32(-1.5707963267948966):
        y = np.float32(-3.141592653589793) - y
        sgn = np.float32(-1.0)
    y2 = y * y
    s = y * (np.float32(1.0) + y2 * (np.float32(-1.0 / 6) + y2 * (np.float32(1.0 / 120) + y2 * (
        np.float32(-1.0 / 5040) + y2 * (np.float32(1.0 / 362880) + y2 * np.float32(-1.0 / 39916800))))))
    c = np.float32(1.0) + y2 * (np.float32(-0.5) + y2 * (np.float32(1.0 / 24) + y2 * (
        np.float32(-1.0 / 720) + y2 * (np.float32(1.0 / 40320) + y2 * (
            np.float32(-1.0 / 3628800) + y2 * np.float32(1.0 / 479001600))))))
    return s, sgn * c


@numba.njit(parallel=True, fastmath=True, cache=True)
def _point_sum_kernel(out_re, out_im, bx, by, pitch, dz, amp, ph0, k,
                      row0, row1, col0, col1, tile, wy, wx):
    nc, ny, nx = out_re.shape
    ns = bx.shape[0]
    for i in numba.prange(ny):
        q = np.empty(nx, np.float32)
        inv = np.empty(nx, np.float32)
        fi = np.float32(i) * pitch
        for s in range(ns):
            if i < row0[s] or i >= row1[s]:
                continue
            t = tile[s]
            wyi = wy[t, i]
            if wyi == 0:
                continue
            dy = by[s] + fi
            dy2 = dy * dy
            z = dz[s]
            z2 = z * z
            j0 = col0[s]
            j1 = col1[s]
            for j in range(j0, j1):
                dx = bx[s] + np.float32(j) * pitch
                rho2 = dx * dx + dy2
                r = math.sqrt(rho2 + z2)
                q[j] = rho2 / (r + z)
                inv[j] = wx[t, j] / r
            for c in range(nc):
                a = amp[s, c] * wyi
                p0 = ph0[s, c]
                kc = k[c]
                for j in range(j0, j1):
                    sn, cs = _sincos(p0 + kc * q[j])
                    w = a * inv[j]
                    out_re[c, i, j] += w * cs
                    out_im[c, i, j] += w * sn


def _prepare(shape, origin, pitch, positions, amplitudes, phases, wavelengths, footprints, tiles, weights):
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    ns = positions.shape[0]
    wavelengths = np.atleast_1d(np.asarray(wavelengths, dtype=np.float64))
    nc = wavelengths.size
    ny, nx = int(shape[0]), int(shape[1])
    amplitudes = np.asarray(amplitudes, dtype=np.float64).reshape(ns, -1)
    if amplitudes.shape[1] not in (1, nc):
        raise ValueError(f"amplitudes: shape {amplitudes.shape} must be (n_sources, {nc}) or (n_sources,)")
    amplitudes = np.broadcast_to(amplitudes, (ns, nc))
    phases = np.broadcast_to(np.asarray(phases, dtype=np.float64), (ns,))
    dz = -positions[:, 2]
    if ns and np.any(dz <= 0):
        raise ValueError("positions: every source must lie in front of the plane (z < 0, light travels +z); "
                         f"got max z = {positions[:, 2].max():.3g} m")
    if footprints is None:
        footprints = np.tile(np.array([0, ny, 0, nx], np.int64), (ns, 1))
    footprints = np.clip(np.asarray(footprints, np.int64).reshape(ns, 4), 0, [ny, ny, nx, nx])
    if tiles is None:
        tiles = np.zeros(ns, np.int64)
        weights = (np.ones((1, ny), np.float32), np.ones((1, nx), np.float32))
    k = 2 * np.pi / wavelengths
    ph0 = np.mod(np.outer(dz, k) + phases[:, None], _TWO_PI)
    return dict(
        bx=(origin[1] - positions[:, 0]).astype(np.float32),
        by=(origin[0] - positions[:, 1]).astype(np.float32),
        dz=dz.astype(np.float32), amp=np.ascontiguousarray(amplitudes, np.float32),
        ph0=ph0.astype(np.float32), k=k.astype(np.float32),
        row0=footprints[:, 0].astype(np.int32), row1=footprints[:, 1].astype(np.int32),
        col0=footprints[:, 2].astype(np.int32), col1=footprints[:, 3].astype(np.int32),
        tile=np.asarray(tiles, np.int32),
        wy=np.ascontiguousarray(weights[0], np.float32), wx=np.ascontiguousarray(weights[1], np.float32),
        nc=nc, ny=ny, nx=nx, wavelengths=wavelengths)


def point_sum(shape, *, origin, pitch, positions, amplitudes, phases, wavelengths,
              footprints=None, tiles=None, weights=None):
    """Sum of spherical waves on a plane z = 0, each over its own footprint.

    Parameters
    ----------
    shape : (ny, nx)
        Samples of the plane.
    origin : (y0, x0) float
        Coordinates (m) of sample [0, 0]; sample [i, j] sits at (y0 + i*pitch, x0 + j*pitch).
    pitch : float
        Sample spacing (m).
    positions : ndarray, shape (n, 3)
        Source positions (x, y, z) in metres, z < 0.
    amplitudes : ndarray, shape (n, c) or (n,)
        Source amplitudes A_m per wavelength (the field is A e^{i(kr+phi)}/r).
    phases : ndarray, shape (n,)
        Initial phases phi_m (rad), the same for every wavelength (Sect. 4.4.5).
    wavelengths : sequence of float, length c
        Wavelengths (m).
    footprints : ndarray of int, shape (n, 4), optional
        ``[row0, row1, col0, col1)`` sample ranges each source is evaluated over
        (default: the whole plane).
    tiles, weights : optional
        ``tiles[m]`` indexes separable blending weights ``weights = (wy[T, ny], wx[T, nx])``
        multiplied onto source m (linear tile blending, Fig. 6.8b).

    Returns
    -------
    ndarray, shape (c, ny, nx), complex64
        The wavefield; agrees with :func:`point_sum_reference` to ~1e-4 relative RMS.

    Notes
    -----
    Thesis Eq. 4.2 (object wave) with the per-tile evaluation of Sect. 6.3.2.
    Time dependence e^{-i omega t}; light travels +z.
    """
    a = _prepare(shape, origin, pitch, positions, amplitudes, phases, wavelengths, footprints, tiles, weights)
    re = np.zeros((a["nc"], a["ny"], a["nx"]), np.float32)
    im = np.zeros_like(re)
    if a["bx"].size:
        _point_sum_kernel(re, im, a["bx"], a["by"], np.float32(pitch), a["dz"], a["amp"], a["ph0"], a["k"],
                          a["row0"], a["row1"], a["col0"], a["col1"], a["tile"], a["wy"], a["wx"])
    out = np.empty(re.shape, np.complex64)
    out.real = re
    out.imag = im
    return out


def point_sum_reference(shape, *, origin, pitch, positions, amplitudes, phases, wavelengths,
                        footprints=None, tiles=None, weights=None):
    """The same sum as :func:`point_sum` in plain numpy float64 (reference and baseline)."""
    a = _prepare(shape, origin, pitch, positions, amplitudes, phases, wavelengths, footprints, tiles, weights)
    positions = np.asarray(positions, np.float64).reshape(-1, 3)
    phases = np.broadcast_to(np.asarray(phases, np.float64), (positions.shape[0],))
    y = origin[0] + np.arange(a["ny"]) * pitch
    x = origin[1] + np.arange(a["nx"]) * pitch
    k = 2 * np.pi / a["wavelengths"]
    out = np.zeros((a["nc"], a["ny"], a["nx"]), np.complex128)
    for s in range(positions.shape[0]):
        r0, r1, c0, c1 = a["row0"][s], a["row1"][s], a["col0"][s], a["col1"][s]
        if r1 <= r0 or c1 <= c0:
            continue
        t = a["tile"][s]
        w = np.outer(a["wy"][t, r0:r1], a["wx"][t, c0:c1])
        r = np.sqrt((x[None, c0:c1] - positions[s, 0]) ** 2 + (y[r0:r1, None] - positions[s, 1]) ** 2
                    + positions[s, 2] ** 2)
        for c in range(a["nc"]):
            out[c, r0:r1, c0:c1] += a["amp"][s, c] * w * np.exp(1j * (k[c] * r + phases[s])) / r
    return out
