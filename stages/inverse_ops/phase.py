"""Depth from the two-wavelength phase difference (thesis Sect. 4.4.3, Eq. 4.10-4.14).

Two images of the same view at lambda_1 and lambda_2 carry, per pixel, the phases
phi_j = k_j (R - f) + phi_0 (Eq. 4.12, lens of focal length f; f = 0 without a lens),
R being the distance of the source from the aperture centre. Their difference

    delta_phi = arg(U_1 conj(U_2)) = (k_1 - k_2) (R - f)   (mod 2 pi)    (Eq. 4.13)

gives R unambiguously over a window of length 2 pi / |k_1 - k_2| = 1 / |1/lambda_1 - 1/lambda_2|:
[0, r_max) without a lens (Eq. 4.10) and [f - d_max, f + d_max] with one, d_max = r_max / 2
(Eq. 4.14).
"""

from __future__ import annotations

import numpy as np


def unambiguous_range(wavelengths, focal_length=0.0):
    """(lo, hi) distances in metres that the wavelength pair maps one-to-one.

    No lens (``focal_length`` 0): [0, r_max), r_max = 1 / |1/lambda_1 - 1/lambda_2| (Eq. 4.10).
    Lens: [f - d_max, f + d_max), d_max = r_max / 2 (Eq. 4.13-4.14).
    """
    l1, l2 = wavelengths
    if l1 == l2:
        raise ValueError(f"wavelengths {l1:.6g} m and {l2:.6g} m are equal: depth from phase needs two "
                         "different wavelengths (lambda_2 = epsilon lambda_1, Eq. 4.11/4.14)")
    r_max = 1.0 / abs(1.0 / l1 - 1.0 / l2)
    if focal_length > 0:
        return focal_length - r_max / 2, focal_length + r_max / 2
    return 0.0, r_max


def epsilon_for_range(wavelength, distance, *, lens=True):
    """epsilon with lambda_2 = epsilon lambda_1 for the wanted range (Eq. 4.11 / 4.14).

    ``lens=True``: ``distance`` is d_max, the half-width around the focal distance,
    epsilon_l = 1 / (1 + lambda_1 / (2 d_max)) (Eq. 4.14). ``lens=False``: ``distance`` is
    r_max, epsilon = 1 / (1 + lambda_1 / r_max) (Eq. 4.11).
    """
    if not distance > 0:
        raise ValueError(f"distance={distance!r} m must be > 0")
    return 1.0 / (1.0 + wavelength / (2 * distance if lens else distance))


def check_depth_range(wavelengths, depth_range, focal_length=0.0):
    """ValueError unless the pair resolves every distance in ``depth_range`` (near, far), metres."""
    lo, hi = unambiguous_range(wavelengths, focal_length)
    near, far = depth_range
    if near >= lo and far < hi:
        return
    l1 = wavelengths[0]
    if focal_length > 0:
        need = max(focal_length - near, far - focal_length)
        eps = epsilon_for_range(l1, need, lens=True)
        where = f"f +- d_max = [{lo * 1e3:.4g}, {hi * 1e3:.4g}] mm around the focus f = {focal_length * 1e3:.4g} mm"
        eq = "Eq. 4.14"
    else:
        eps = epsilon_for_range(l1, far * (1 + 1e-6), lens=False)
        where = f"[0, r_max) = [0, {hi * 1e3:.4g}) mm"
        eq = "Eq. 4.11"
    raise ValueError(
        f"depth_range [{near * 1e3:.4g}, {far * 1e3:.4g}] mm cannot be resolved by the wavelengths "
        f"{wavelengths[0] * 1e9:.6g} nm and {wavelengths[1] * 1e9:.6g} nm: they resolve only {where}. "
        f"For this range use lambda_2 = epsilon lambda_1 with epsilon = {eps:.9f} ({eq}), "
        f"i.e. lambda_2 = {eps * l1 * 1e9:.6g} nm, or narrow the range")


def distance_from_phase(u1, u2, *, wavelengths, focal_length=0.0):
    """Source distance R (metres) from the two complex images (Eq. 4.13 solved for R).

    Parameters
    ----------
    u1, u2 : ndarray, complex
        The same pixels rendered at ``wavelengths[0]`` and ``wavelengths[1]``.
    focal_length : float
        f of the lens function used for both renders (0: no lens).

    Returns
    -------
    ndarray, float64
        R in the pair's unambiguous window (:func:`unambiguous_range`).
    """
    l1, l2 = wavelengths
    dk = 2 * np.pi * (1.0 / l1 - 1.0 / l2)
    dphi = np.angle(u1 * np.conj(u2)).astype(np.float64)
    if focal_length > 0:
        # R - f in [-d_max, d_max): wrap (k1 - k2)(R - f) into [-pi, pi) with the sign of dk
        return focal_length + dphi / dk
    return np.mod(dphi * np.sign(dk), 2 * np.pi) / abs(dk)


def keep_at_max_modulus(estimates, moduli):
    """Per pixel, the estimate of the iteration whose |U_1| is largest (Sect. 4.4.3).

    ``estimates``, ``moduli``: arrays (k, ...) over k random-phase iterations. The thesis
    shows that at max |U_1| the distance of interfering sources lies between theirs.
    """
    best = np.argmax(moduli, axis=0)
    return np.take_along_axis(estimates, best[None], axis=0)[0], np.take_along_axis(moduli, best[None], axis=0)[0]


def depth_along_axis(distance, alpha, beta):
    """Depth Z = R gamma of a source at distance R seen along direction cosines (alpha, beta)."""
    return distance * np.sqrt(np.clip(1.0 - alpha ** 2 - beta ** 2, 0.0, 1.0))

