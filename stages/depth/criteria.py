"""Consistency criteria of one shear plane: frequency minimization (FMC) and variance.

A shear plane ``p_s`` is the ``(nv, nu)`` array of grey values that one scene
point at one trial disparity would leave in every view (thesis Sect. 6.3.1).
It is constant for a Lambertian point at its true disparity; the criteria
measure how far from constant it is.

Two implementations of the same quantity live here:

* :func:`frequency_minimization_criterion` — the literal transform form of
  Eq. 6.1 on a batch of planes (``scipy.fft.dctn``), any weight, for tests,
  documentation and slow experiments;
* :func:`plane_criterion` — a numba kernel evaluating the same number in
  O(nv·nu) per plane for the weights of :func:`fmc_weight`, used by the sweeps.

Notes
-----
Why the FMC does not beat the variance in BadPix(0.07) on a Lambertian
scene. The thesis's weight is "a weighted sum of the power spectrum,
penalizing high frequencies and disregarding lower frequencies" (Sect.
6.3.1); ``fmc_weight(kind="highpass")`` is that reading (w = 0 on the DC
term and the lowest ring, 1 above), the default ramp w = 1 + γ(λ/λ₁ − 1)
(γ = 1) is our design that keeps the lowest ring and penalises the rest.

* For a Lambertian point seen with i.i.d. Gaussian noise of variance σ²,
  the log-likelihood of the plane given its radiance c is
  −Σ(x_i − c)²/(2σ²) + const; maximising over c gives c = mean and leaves
  −n·var/(2σ²): minimising the variance *is* the maximum-likelihood
  photo-consistency test (for planes of equal sample count).
* A small shear error δ turns the plane into the ramp
  δ·[(u − uc)·∂I/∂s + (v − vc)·∂I/∂t]; on 9 views 98.8 % of a ramp's
  energy sits at the lowest DCT frequency (0, 1) / (1, 0), 1.1 % at
  (0, 3) (``tests/depth/test_criteria.py``). That is exactly the part a
  high-pass weight discounts.
* Linearising C(δ) = Σ_P w_P |δ·S_P + N_P|² (S the ramp's spectrum, N white
  noise) gives δ̂ = −Σ w S N / Σ w S² with variance σ²·Σw²S² / (Σw S²)²,
  which by Cauchy–Schwarz is smallest for w constant (the variance). For
  9×9 views, relative to the variance: literal high-pass 80.9×, ramp
  γ = 0.1 / 0.5 / 1 / 4: 1.01× / 1.24× / 1.88× / 9.46×. A worse sub-shear
  precision is what BadPix(0.07) and BadPix(0.03) count.
* Measured (``bench_depth_quality`` table 3: centre view, transform form of
  Eq. 6.1, one pass, no occlusion handling, 9×9 of 128², 64 shears),
  BadPix(0.07) on "lambertian": variance 21.84, γ = 0.1 24.28, 0.5 28.65,
  1 30.56, 4 33.94, literal high-pass 30.71 — monotone in γ as predicted;
  "specular" 39.25 / 40.35 / 42.26 / 43.51 / 45.21 / 42.15; "thin"
  65.60 / 69.02 / 73.33 / 75.35 / 78.15 / 77.88. Inside the specular
  highlights, where the Lambertian model fails, the high frequencies do
  help: BadPix(0.07) 80.69 (variance) vs 73.30 (high-pass), MSE×100 36.3 vs
  31.3. With the full method (two passes, occlusion handling, stage
  defaults) FMC (γ = 1) scores 13.31 vs 5.38 (variance) on "lambertian",
  and wins MSE×100 on "specular" (9.07 vs 17.34) and inside its highlights
  (9.79 vs 30.26).

So on Lambertian data the FMC is a worse estimator of the shear by
construction, whatever its weight, unless the weight is flat (γ = 0, the
variance itself); its gain is robustness where a plane is not constant at
the true shear (highlights), which BadPix on a mostly Lambertian scene does
not reward. The defaults stay the thesis's FMC; ``fmc_gain`` = 0 selects
the variance through the same code.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy import fft as sfft

#: Criteria the sweeps understand.
CRITERIA = ("fmc", "variance")
#: Apodization windows over the views.
APODIZATIONS = ("none", "hann")


def dct_eigenvalues(n: int) -> np.ndarray:
    """Eigenvalues 2 − 2cos(πk/n), k = 0..n−1, of the path-graph Laplacian.

    The orthonormal DCT-II diagonalises the free-ended (Neumann) second
    difference on ``n`` samples, so ``sum(diff(y)**2) == sum(lam * dct(y)**2)``.
    """
    return 2.0 - 2.0 * np.cos(np.pi * np.arange(n) / n)


def lowest_ring(shape) -> float:
    """λ₁: the smallest non-zero weight-free eigenvalue of an (nv, nu) plane."""
    nonzero = [dct_eigenvalues(n)[1] for n in shape if n > 1]
    if not nonzero:
        raise ValueError(f"shear plane shape {tuple(shape)} needs at least 2 views along one axis")
    return float(min(nonzero))


def fmc_weight(shape, *, gain: float, kind: str = "ramp") -> np.ndarray:
    """Frequency weight w(P) of Eq. 6.1 on the (nv, nu) DCT-II frequency grid.

    Parameters
    ----------
    shape : (int, int)
        Views (nv, nu) of the shear plane.
    gain : float
        ``kind="ramp"``: slope γ ≥ 0 of the penalty; γ = 0 is the variance
        criterion, γ = 1 weighs every frequency by λ(P)/λ₁ (gradient energy).
    kind : {"ramp", "highpass"}
        ``"ramp"``: w(P) = 1 + γ·(λ(P)/λ₁ − 1), the lowest ring kept at weight 1
        and the penalty growing with the Laplacian eigenvalue λ(P) = λ_v + λ_u.
        ``"highpass"``: the literal reading of the thesis text (penalise high
        frequencies, disregard the lower ones): w = 0 on the DC term and the
        lowest ring (λ ≤ λ₁ in both axes), 1 above. Only the slow
        transform path evaluates it.

    Returns
    -------
    w : ndarray, shape (nv, nu), float64
        w(0, 0) = 0 (the mean is subtracted, Eq. 6.2).
    """
    if gain < 0 or not np.isfinite(gain):
        raise ValueError(f"fmc gain {gain!r} must be a finite number >= 0")
    lam = dct_eigenvalues(shape[0])[:, None] + dct_eigenvalues(shape[1])[None, :]
    lam1 = lowest_ring(shape)
    if kind == "ramp":
        w = 1.0 + gain * (lam / lam1 - 1.0)
    elif kind == "highpass":
        kv, ku = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
        w = ((kv > 1) | (ku > 1)).astype(float)
    else:
        raise ValueError(f"fmc weight kind {kind!r} must be 'ramp' or 'highpass'")
    w[0, 0] = 0.0
    return w


def apodization_window(n: int, kind: str) -> np.ndarray:
    """f_apod along one view axis: ones, or a Hann window that never reaches 0."""
    if kind == "none":
        return np.ones(n)
    if kind == "hann":
        return np.hanning(n + 2)[1:-1] / np.hanning(n + 2)[1:-1].max()
    raise ValueError(f"apodization {kind!r} must be one of {APODIZATIONS}")


def frequency_minimization_criterion(planes, weight, *, apodization="none") -> np.ndarray:
    """FMC of Eq. 6.1 on a batch of shear planes, by an explicit transform.

    Parameters
    ----------
    planes : ndarray, shape (..., nv, nu)
        Grey values of the shear planes (any units; the result has their square).
    weight : ndarray, shape (nv, nu)
        w(P) on the DCT-II frequency grid (see :func:`fmc_weight`).
    apodization : {"none", "hann"}
        f_apod, separable over the two view axes.

    Returns
    -------
    fmc : ndarray, shape (...)
        Σ_P w(P)·|T{(p_s − mean p_s)·f_apod}(P)|² / (nv·nu), with T the
        orthonormal 2-D DCT-II over the views.

    Notes
    -----
    Thesis Eq. 6.1–6.2. The thesis names the Fourier transform with an
    apodization window; the window exists to stop the jump between the first
    and last view (the DFT's periodic wrap) from reading as high frequency.
    The DCT-II is the DFT of the plane's mirror extension, which has no such
    jump, so it measures the same frequencies of the plane without that
    artefact and without giving up the outer views; the window stays
    available. Dividing by nv·nu makes γ = 0 the plain variance.
    """
    planes = np.asarray(planes, dtype=np.float64)
    nv, nu = planes.shape[-2:]
    f = apodization_window(nv, apodization)[:, None] * apodization_window(nu, apodization)[None, :]
    y = (planes - planes.mean(axis=(-2, -1), keepdims=True)) * f
    spec = sfft.dctn(y, type=2, axes=(-2, -1), norm="ortho")
    return np.sum(np.asarray(weight) * spec**2, axis=(-2, -1)) / (nv * nu)


def variance_criterion(planes) -> np.ndarray:
    """Variance of each shear plane over its (nv, nu) views (the baseline of Sect. 6.3.1)."""
    return np.asarray(planes, dtype=np.float64).var(axis=(-2, -1))


@njit(cache=True)
def plane_criterion(x, nv, nu, fv, fu, gain, inv_lam1, fmc):
    """FMC (ramp weight) or variance of one flattened plane ``x`` (nv·nu,), and its variance.

    FMC = [(1 − γ)·(Σy² − (Σy)²/n) + γ/λ₁·Σ_neighbours (Δy)²] / n with
    y = (x − x̄)·f_apod: Parseval for the orthonormal DCT-II applied to
    w(P) = 1 + γ(λ(P)/λ₁ − 1), w(0) = 0. Returns (criterion, variance).
    """
    n = nv * nu
    mean = 0.0
    for i in range(n):
        mean += x[i]
    mean /= n
    var = 0.0
    for i in range(n):
        var += (x[i] - mean) ** 2
    var /= n
    if not fmc:
        return var, var
    s1 = 0.0
    s2 = 0.0
    e1 = 0.0
    for v in range(nv):
        for u in range(nu):
            y = (x[v * nu + u] - mean) * fv[v] * fu[u]
            s1 += y
            s2 += y * y
            if u + 1 < nu:
                dy = (x[v * nu + u + 1] - mean) * fv[v] * fu[u + 1] - y
                e1 += dy * dy
            if v + 1 < nv:
                dy = (x[(v + 1) * nu + u] - mean) * fv[v + 1] * fu[u] - y
                e1 += dy * dy
    e0 = s2 - s1 * s1 / n
    return ((1.0 - gain) * e0 + gain * inv_lam1 * e1) / n, var
