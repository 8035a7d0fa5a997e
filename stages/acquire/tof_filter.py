"""Depth filtering of ToF frames: low-amplitude median, joint adaptive trilateral filter, bilateral baseline.

Thesis Sect. 7.4.1. The filters work on the ToF camera's own grid
(176 x 144 on the SwissRanger). The window sum is one numba kernel that, row
by row, evaluates the range weights of one window offset over the row and
takes their exponential with :func:`exp_f32` (a vectorisable float32 exp;
numba has no vector exp without Intel's SVML), in the order of the former
numpy loop over offsets (same sums up to float32 rounding).
"""

from __future__ import annotations

import cv2
import numba
import numpy as np
from scipy import ndimage

#: Median threshold tau_m of Sect. 7.4.1 (amplitude units of the camera).
TAU_M = 40.0


def median_low_amplitude(depth, amplitude, *, threshold: float = TAU_M, size: int = 5) -> np.ndarray:
    """Replace the depth of low-amplitude pixels by the median of their neighbourhood.

    Parameters
    ----------
    depth, amplitude : ndarray, shape (h, w)
        Measured depth (m) and amplitude.
    threshold : float
        tau_m: only pixels with ``amplitude < threshold`` are replaced.
    size : int
        Odd side of the square median window (pixels).

    Returns
    -------
    ndarray, float32, shape (h, w)
        ``depth`` where ``amplitude >= threshold``, the ``size x size`` median elsewhere.

    Notes
    -----
    Thesis Sect. 7.4.1, "Median Filter": removes outliers in one step without
    blurring regions that have none; tau_m = 40. A 5 x 5 window (our default)
    survives up to 12 outliers among its 25 pixels; the thesis does not give
    the window size.
    """
    d, a = _pair(depth, amplitude)
    size = _odd_size(size)
    if size in (3, 5):
        med = cv2.medianBlur(d, size)
    else:
        med = ndimage.median_filter(d, size=size, mode="nearest")
    return np.where(a < threshold, med, d).astype(np.float32)


def sigma_d(amplitude, *, sigma_d_init: float, tau_a: float) -> np.ndarray:
    """Amplitude-adaptive depth range width, Eq. 7.6: sigma_d_init * (tau_a / a + 1) (m)."""
    a = np.maximum(np.asarray(amplitude, dtype=np.float32), 1e-3)
    return np.float32(sigma_d_init) * (np.float32(tau_a) / a + 1.0)


def sigma_a(amplitude, *, sigma_a_init: float, sigma_a_min: float, tau_a: float) -> np.ndarray:
    """Amplitude-adaptive amplitude range width, Eq. 7.7 (amplitude units).

    ``(sigma_a_init - sigma_a_min) / (1 + exp(-a + tau_a)) + sigma_a_min``:
    close to ``sigma_a_min`` for ``a`` well below ``tau_a``, close to
    ``sigma_a_init`` above it.
    """
    a = np.asarray(amplitude, dtype=np.float32)
    z = np.clip(tau_a - a, -80.0, 80.0)
    return (np.float32(sigma_a_init - sigma_a_min) / (1.0 + np.exp(z)) + np.float32(sigma_a_min)).astype(np.float32)


def trilateral_filter(depth, amplitude, *, size: int = 5, sigma_p: float = 2.5, sigma_d_init: float = 0.02,
                      sigma_a_init: float = 300.0, sigma_a_min: float = 40.0, tau_a: float = 4000.0,
                      iterations: int = 2) -> np.ndarray:
    """Joint adaptive trilateral filter (JATF) of a ToF depth frame.

    Parameters
    ----------
    depth, amplitude : ndarray, shape (h, w)
        Depth (m, after :func:`median_low_amplitude`) and amplitude.
    size : int
        Odd side of the square support Omega (pixels).
    sigma_p : float
        Spatial Gaussian g, pixels.
    sigma_d_init : float
        Depth range width at high amplitude (m), Eq. 7.6.
    sigma_a_init, sigma_a_min : float
        Amplitude range widths at high and low amplitude, Eq. 7.7.
    tau_a : float
        Amplitude scale of Eq. 7.6–7.7.
    iterations : int
        Number of passes (the thesis shows two 5 x 5 passes, Fig. 7.5).

    Returns
    -------
    ndarray, float32, shape (h, w)
        d_m = sum_i d_i g(|m - i|) f(d_m - d_i) h(a_m - a_i) / k_c  (Eq. 7.4–7.5)
        with Gaussian g, f, h of widths sigma_p, sigma_d(a_m), sigma_a(a_m).
        A constant frame is returned unchanged.

    Notes
    -----
    Thesis Eq. 7.4–7.7, Sect. 7.4.1. The widths are evaluated at the centre
    pixel's amplitude a_m. Eq. 7.7's sigmoid has unit width in amplitude units,
    as printed (the text's "dropping to sigma_a_min at a_m = tau_a" is its
    midpoint, not its end). Outside the frame there are no samples: k_c sums
    over the pixels inside only. Defaults were tuned (on seeds other than the
    benchmark's) on the simulator's scenes seen by its ToF camera (noise of
    :mod:`stages.acquire.tof_noise`, 2000 electrons for white at 1 m, so
    amplitudes 1–950; ``tests/benchmarks/bench_tof_filter.py``), minimising
    the RMS error with the 10–90 % width of a 0.5 m step kept under 1 px:
    sigma_d(a) = 0.02 (4000 / a + 1) m is about 2.5–4 times the depth noise
    of Eq. 7.1 between a = 100 and 1000, so dark regions are smoothed hard,
    while the amplitude term (sigma_a_min = 40 below tau_a) keeps their
    depth edges, which are also amplitude edges (1/d^2 falloff). For a
    camera with another amplitude scale, scale tau_a and the sigma_a's with it.
    """
    d, a = _pair(depth, amplitude)
    size = _odd_size(size)
    sd = sigma_d(a, sigma_d_init=sigma_d_init, tau_a=tau_a)
    sa = sigma_a(a, sigma_a_init=sigma_a_init, sigma_a_min=sigma_a_min, tau_a=tau_a)
    inv_d = (-0.5 / sd**2).astype(np.float32)
    inv_a = (-0.5 / sa**2).astype(np.float32)
    for _ in range(_count(iterations)):
        d = _windowed(d, a, size=size, sigma_p=sigma_p, inv_d=inv_d, inv_a=inv_a)
    return d


def bilateral_filter(depth, *, size: int = 5, sigma_p: float = 2.5, sigma_d: float = 0.3,
                     iterations: int = 2) -> np.ndarray:
    """Plain bilateral filter of a depth frame, the baseline of Sect. 7.4.1 (Fig. 7.5b).

    Parameters
    ----------
    depth : ndarray, shape (h, w)
        Depth (m).
    size, sigma_p, iterations : see :func:`trilateral_filter`.
    sigma_d : float
        Fixed depth range width (m).

    Returns
    -------
    ndarray, float32, shape (h, w)
        The trilateral filter's sum with a constant range width and no amplitude term.
    """
    d = _as_frame("depth", depth)
    if not sigma_d > 0:
        raise ValueError(f"sigma_d = {sigma_d!r} must be > 0 (metres)")
    inv_d = np.full(d.shape, -0.5 / sigma_d**2, np.float32)
    for _ in range(_count(iterations)):
        d = _windowed(d, None, size=_odd_size(size), sigma_p=sigma_p, inv_d=inv_d, inv_a=None)
    return d


def filter_tof(depth, amplitude, *, median_threshold: float = TAU_M, median_size: int = 5, **trilateral) -> np.ndarray:
    """The whole depth filtering step of Sect. 7.4.1: low-amplitude median, then the JATF.

    ``trilateral`` are keyword arguments of :func:`trilateral_filter`.
    """
    d = median_low_amplitude(depth, amplitude, threshold=median_threshold, size=median_size)
    return trilateral_filter(d, amplitude, **trilateral)


def rise_distance(profile, *, low: float = 0.1, high: float = 0.9) -> float:
    """Width (samples) over which a monotonic step profile rises from ``low`` to ``high`` of its height.

    Parameters
    ----------
    profile : array_like, shape (n,)
        Samples across one step; the step height is taken from the means of
        the first and last quarter of the profile.
    low, high : float
        Fractions of the step height (10 % and 90 % by default).

    Returns
    -------
    float
        Distance in samples between the first crossings of the two levels,
        linearly interpolated between samples (0.8 for a perfect step).
    """
    p = np.asarray(profile, dtype=np.float64)
    q = max(len(p) // 4, 1)
    p0, p1 = p[:q].mean(), p[-q:].mean()
    if p1 == p0:
        raise ValueError("profile has no step: its first and last quarters have the same mean")
    f = (p - p0) / (p1 - p0)
    return _crossing(f, high) - _crossing(f, low)


def _crossing(f, level):
    k = int(np.argmax(f >= level))
    if k == 0:
        return 0.0
    return k - 1 + (level - f[k - 1]) / (f[k] - f[k - 1])


def _windowed(d, a, *, size, sigma_p, inv_d, inv_a):
    if not sigma_p > 0:
        raise ValueError(f"sigma_p = {sigma_p!r} must be > 0 (pixels)")
    r = size // 2
    o = np.arange(-r, r + 1, dtype=np.float64)
    g = np.exp(-(o[:, None] ** 2 + o[None, :] ** 2) / (2.0 * sigma_p**2)).astype(np.float32)
    out = np.empty(d.shape, np.float32)
    use_a = a is not None
    _window_sum(d, a if use_a else d, inv_d, inv_a if use_a else inv_d, g, r, use_a, out)
    return out


# Vectorisable float32 exp (Cephes expf): x = n ln2 + r, |r| <= ln2 / 2, exp(r) by a degree-7
# polynomial, 2^n from the exponent bits; max relative error 1e-7 (< 1 ulp) for x in [-80, 88].
_LOG2E, _LN2_HI, _LN2_LO = np.float32(1.4426950408889634), np.float32(0.693359375), np.float32(-2.12194440e-4)
_EXP_P = tuple(np.float32(c) for c in (1.9875691500e-4, 1.3981999507e-3, 8.3334519073e-3, 4.1665795894e-2,
                                       1.6666665459e-1, 5.0000001201e-1))
_EXP_FLOOR = np.float32(-80.0)


@numba.njit(cache=True, nogil=True, inline="always")
def exp_f32(e, bits, x0, x1):
    """``e[x0:x1] = exp(e[x0:x1])`` in place, float32, for inputs <= 88; ``bits`` is an int32
    scratch array as long as ``e``.

    Inputs below -80 give 0 instead of exp(x) < 1.8e-35: as a weight beside a unit weight
    (the centre of a window) that changes no float32 sum, and it keeps the weights and their
    products away from subnormal numbers, which cost ~100 cycles each on x86.
    """
    p0, p1, p2, p3, p4, p5 = _EXP_P
    for x in range(x0, x1):
        v0 = e[x]
        v = max(v0, _EXP_FLOOR)
        n = np.floor(v * _LOG2E + np.float32(0.5))
        t = v - n * _LN2_HI - n * _LN2_LO
        q = ((((p0 * t + p1) * t + p2) * t + p3) * t + p4) * t + p5
        q = q * t * t + t + np.float32(1.0)
        e[x] = q if v0 >= _EXP_FLOOR else np.float32(0.0)
        bits[x] = (np.int32(n) + np.int32(127)) << np.int32(23)
    scale = bits.view(np.float32)
    for x in range(x0, x1):
        e[x] *= scale[x]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _window_sum(d, a, inv_d, inv_a, g, r, use_a, out):
    # Eq. 7.4-7.5: sum over the offsets of w = exp(inv_d (d_m - d_i)^2 + inv_a (a_m - a_i)^2) g;
    # offsets outside the frame have no sample (the former zero-padded validity mask).
    h, w = d.shape
    num = np.empty(w, np.float32)
    den = np.empty(w, np.float32)
    e = np.empty(w, np.float32)
    bits = np.empty(w, np.int32)
    for y in range(h):
        num[:] = 0.0
        den[:] = 0.0
        dm, am, idm, iam = d[y], a[y], inv_d[y], inv_a[y]
        for dy in range(-r, r + 1):
            yy = y + dy
            if yy < 0 or yy >= h:
                continue
            for dx in range(-r, r + 1):
                x0, x1 = max(0, -dx), min(w, w - dx)
                m = x1 - x0
                di, ai = d[yy, x0 + dx:x1 + dx], a[yy, x0 + dx:x1 + dx]
                dc, ac, idc, iac = dm[x0:x1], am[x0:x1], idm[x0:x1], iam[x0:x1]
                for x in range(m):
                    t = dc[x] - di[x]
                    v = t * t * idc[x]
                    if use_a:
                        s = ac[x] - ai[x]
                        v += s * s * iac[x]
                    e[x] = v
                exp_f32(e, bits, 0, m)
                gw = g[dy + r, dx + r]
                nc, ec = num[x0:x1], den[x0:x1]
                for x in range(m):
                    wt = e[x] * gw
                    ec[x] += wt
                    nc[x] += wt * di[x]
        for x in range(w):
            out[y, x] = num[x] / den[x]


def _pair(depth, amplitude):
    d = _as_frame("depth", depth)
    a = _as_frame("amplitude", amplitude)
    if d.shape != a.shape:
        raise ValueError(f"depth {d.shape} and amplitude {a.shape} must have the same shape")
    return d, a


def _as_frame(name, x):
    x = np.asarray(x, dtype=np.float32)
    if x.ndim != 2:
        raise ValueError(f"{name} must be a 2-D frame (h, w), got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} has non-finite values; ToF frames must be finite (replace them first)")
    return x


def _odd_size(size):
    if int(size) != size or size < 1 or size % 2 == 0:
        raise ValueError(f"size = {size!r} must be an odd positive integer (pixels), e.g. 5")
    return int(size)


def _count(iterations):
    if int(iterations) != iterations or iterations < 0:
        raise ValueError(f"iterations = {iterations!r} must be a non-negative integer")
    return int(iterations)
