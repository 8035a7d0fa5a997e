"""Depth filtering of ToF frames: low-amplitude median, joint adaptive trilateral filter, bilateral baseline.

Thesis Sect. 7.4.1. The filters work on the ToF camera's own grid
(176 x 144 on the SwissRanger), so a plain numpy loop over the window's
offsets is fast: every offset costs a handful of whole-frame operations.
"""

from __future__ import annotations

import cv2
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
    h, w = d.shape
    dp = np.pad(d, r, mode="edge")
    vp = np.pad(np.ones((h, w), np.float32), r)
    ap = np.pad(a, r, mode="edge") if a is not None else None
    num = np.zeros((h, w), np.float32)
    den = np.zeros((h, w), np.float32)
    e = np.empty((h, w), np.float32)
    tmp = np.empty((h, w), np.float32)
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            sl = (slice(r + dy, r + dy + h), slice(r + dx, r + dx + w))
            di = dp[sl]
            np.subtract(d, di, out=e)
            np.multiply(e, e, out=e)
            np.multiply(e, inv_d, out=e)
            if ap is not None:
                np.subtract(a, ap[sl], out=tmp)
                np.multiply(tmp, tmp, out=tmp)
                np.multiply(tmp, inv_a, out=tmp)
                np.add(e, tmp, out=e)
            np.exp(e, out=e)
            np.multiply(e, vp[sl], out=e)
            np.multiply(e, np.float32(np.exp(-(dx * dx + dy * dy) / (2.0 * sigma_p**2))), out=e)
            np.add(den, e, out=den)
            np.multiply(e, di, out=e)
            np.add(num, e, out=num)
    return num / den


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
