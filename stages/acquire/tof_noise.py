"""Time-of-flight camera noise: amplitude-dependent depth noise and low-amplitude outliers.

The depth noise of a continuous-wave ToF camera is set by the photon shot
noise of its four phase samples: a pixel that returns a weak signal (dark,
distant or steeply inclined surface) measures a noisy phase. This module
draws ToF frames with that noise, for the device simulator and for tests
of the filters in :mod:`stages.acquire.tof_filter`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

SPEED_OF_LIGHT = 299_792_458.0  # m/s


class ToFFrame(NamedTuple):
    """One simulated ToF frame: measured depth (m) and amplitude (electrons), float32 (h, w)."""

    depth: np.ndarray
    amplitude: np.ndarray


def ambiguity_range(modulation_frequency: float) -> float:
    """Unambiguous depth range c / (2 f_mod) in metres (7.5 m at 20 MHz)."""
    _check_positive("modulation_frequency", modulation_frequency, "Hz, e.g. 20e6")
    return SPEED_OF_LIGHT / (2.0 * modulation_frequency)


def depth_sigma(amplitude, *, modulation_frequency: float = 20e6, background: float = 0.0,
                c_demod: float = 0.5) -> np.ndarray:
    """Standard deviation of the measured depth, Eq. 7.1–7.3.

    Parameters
    ----------
    amplitude : array_like
        Measured amplitude A (electrons) of each pixel; A = c_demod * A_sig.
    modulation_frequency : float
        f_mod in Hz.
    background : float
        Background illumination BG in electrons.
    c_demod : float
        Demodulation contrast A / B, in (0, 1] (0.5 following [BOL+]).

    Returns
    -------
    sigma : ndarray
        sigma_D in metres, ``c / (4 pi f_mod sqrt 2) * sqrt(B) / A`` with
        ``B = A_sig + BG`` and ``A_sig = A / c_demod``; ``inf`` where A <= 0.

    Notes
    -----
    Thesis Eq. 7.1–7.3, Sect. 7.4.1. With BG = 0 and c_demod = 0.5 this is the
    thesis's approximation sigma_D = k / sqrt(A_sig), k = c / (2 pi f_mod sqrt 2).
    """
    _check_positive("modulation_frequency", modulation_frequency, "Hz, e.g. 20e6")
    if not 0.0 < c_demod <= 1.0:
        raise ValueError(f"c_demod = {c_demod!r} must lie in (0, 1]; the thesis uses 0.5")
    if background < 0:
        raise ValueError(f"background = {background!r} electrons must be >= 0")
    a = np.asarray(amplitude, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        b = a / c_demod + background
        sigma = SPEED_OF_LIGHT / (4.0 * np.pi * modulation_frequency * np.sqrt(2.0)) * np.sqrt(b) / a
    return np.where(a > 0, sigma, np.inf)


def expected_amplitude(distance, *, albedo=1.0, cos_incidence=1.0, amplitude_at_1m: float = 4000.0):
    """Noise-free ToF amplitude of a Lambertian surface lit by the camera's own emitter.

    Parameters
    ----------
    distance : array_like
        Distance from the camera to the surface (m); ``inf`` (no surface) gives 0.
    albedo : array_like
        Infrared reflectance in [0, 1].
    cos_incidence : array_like
        Cosine of the angle between the surface normal and the ray (clipped at 0).
    amplitude_at_1m : float
        Amplitude (electrons) of a white surface facing the camera at 1 m.

    Returns
    -------
    amplitude : ndarray, float32
        ``amplitude_at_1m * albedo * cos_incidence / distance**2``.

    Notes
    -----
    The emitter sits at the camera, so the returned signal falls off as the
    inverse square of the distance. The default scale makes a white wall at
    6 m return about 110 electrons, well above the median-filter threshold
    tau_m = 40 of Sect. 7.4.1 — a choice for the simulator, not a thesis figure.
    """
    _check_positive("amplitude_at_1m", amplitude_at_1m, "electrons")
    d = np.asarray(distance, dtype=np.float64)
    cos = np.clip(np.asarray(cos_incidence, dtype=np.float64), 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = amplitude_at_1m * np.asarray(albedo, dtype=np.float64) * cos / d**2
    return np.where(np.isfinite(d) & (d > 0), a, 0.0).astype(np.float32)


def simulate_tof(true_depth, amplitude, *, rng, modulation_frequency: float = 20e6,
                 background: float = 0.0, c_demod: float = 0.5, outlier_amplitude: float = 40.0,
                 outlier_probability: float = 0.3) -> ToFFrame:
    """Draw one ToF frame with amplitude-dependent noise and low-amplitude outliers.

    Parameters
    ----------
    true_depth : array_like, shape (h, w)
        Depth along the ToF camera's optical axis (m); ``inf`` or NaN where no
        surface is hit (such a pixel returns no signal).
    amplitude : array_like, shape (h, w)
        Noise-free amplitude A (electrons), e.g. from :func:`expected_amplitude`.
    rng : numpy.random.Generator
        Source of randomness (seeded by the caller: a frame is reproducible).
    modulation_frequency, background, c_demod : float
        See :func:`depth_sigma`.
    outlier_amplitude : float
        Pixels whose amplitude is below this (electrons) may be outliers.
    outlier_probability : float
        Probability, in [0, 1], that a pixel below ``outlier_amplitude`` is an
        outlier; an outlier's depth is uniform over the ambiguity range.

    Returns
    -------
    ToFFrame
        ``depth``: true depth + N(0, sigma_D(A)) wrapped into [0, c / (2 f_mod))
        (phase ambiguity), outliers replaced; ``amplitude``: A + N(0, sqrt(B / 2)),
        clipped at 0. Both float32.

    Notes
    -----
    Thesis Eq. 7.1–7.3 for the depth noise. The amplitude noise
    sqrt(B / 2) is the shot noise of a four-bucket amplitude estimate, the same
    noise that gives Eq. 7.1 (sigma_phase = sigma_A / A). The outlier model
    (uniform depth with a fixed probability below a threshold) is ours: the
    thesis only says that depths at very low amplitude are very often outliers.
    """
    depth = np.asarray(true_depth, dtype=np.float64)
    a = np.asarray(amplitude, dtype=np.float64)
    if depth.ndim != 2 or depth.shape != a.shape:
        raise ValueError(f"true_depth {depth.shape} and amplitude {a.shape} must be equal 2-D shapes")
    if not 0.0 <= outlier_probability <= 1.0:
        raise ValueError(f"outlier_probability = {outlier_probability!r} must lie in [0, 1]")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator (np.random.default_rng(seed)), "
                         f"got {type(rng).__name__}")
    hit = np.isfinite(depth)
    a = np.where(hit, np.maximum(a, 0.0), 0.0)
    d_range = ambiguity_range(modulation_frequency)
    sigma = depth_sigma(np.maximum(a, 1e-6), modulation_frequency=modulation_frequency,
                        background=background, c_demod=c_demod)
    noise = rng.standard_normal(depth.shape)
    measured = np.mod(np.where(hit, depth, 0.0) + sigma * noise, d_range)
    b = a / c_demod + background
    amp = np.maximum(a + np.sqrt(b / 2.0) * rng.standard_normal(depth.shape), 0.0)
    outlier = (a < outlier_amplitude) & (rng.random(depth.shape) < outlier_probability)
    outlier |= ~hit
    measured = np.where(outlier, rng.uniform(0.0, d_range, depth.shape), measured)
    return ToFFrame(measured.astype(np.float32), amp.astype(np.float32))


def _check_positive(name, value, unit):
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} = {value!r} must be a positive number ({unit})")
