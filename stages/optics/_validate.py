"""Argument checks shared by the optics kernels: errors name the parameter, the value and the fix."""

from __future__ import annotations

import math

import numpy as np


def positive(name: str, value) -> float:
    """A finite float > 0, else ValueError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} must be a number > 0 (SI units: metres)") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name}={value!r} must be finite and > 0 (SI units: metres)")
    return v


def finite(name: str, value) -> float:
    """A finite float, else ValueError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} must be a finite number") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}={value!r} must be finite")
    return v


def pitch_pair(pitch, *, square: bool = False) -> tuple[float, float]:
    """``pitch`` as (py, px) in metres; a scalar means square samples.

    With ``square=True`` a pair with py != px raises a ValueError saying so.
    """
    values = np.atleast_1d(np.asarray(pitch, dtype=object))
    if values.ndim != 1 or values.size not in (1, 2):
        raise ValueError(f"pitch={pitch!r} must be one number or a pair (py, px) in metres")
    py = positive("pitch", values[0])
    px = positive("pitch", values[-1])
    if square and not math.isclose(py, px, rel_tol=1e-12):
        raise ValueError(
            f"pitch={pitch!r}: this function needs square samples (py == px); "
            f"resample the field first (stages.optics.sampling.resample)")
    return py, px


def pair(name: str, value) -> tuple[float, float]:
    """A pair of finite floats, e.g. an offset (x0, y0)."""
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} must be a pair of numbers") from None
    return finite(name, a), finite(name, b)


def shape2(name: str, shape) -> tuple[int, int]:
    """A 2-D shape (ny, nx) of positive ints."""
    try:
        ny, nx = (int(n) for n in shape)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={shape!r} must be a pair (ny, nx) of positive integers") from None
    if ny < 1 or nx < 1:
        raise ValueError(f"{name}={shape!r} must be a pair (ny, nx) of positive integers")
    return ny, nx


def complex_dtype(dtype, like=None) -> np.dtype:
    """complex64 or complex128: ``dtype`` if given, else from ``like`` (complex64 unless double)."""
    if dtype is None:
        if like is not None and np.dtype(like) in (np.complex128, np.float64):
            return np.dtype(np.complex128)
        return np.dtype(np.complex64)
    d = np.dtype(dtype)
    if d not in (np.complex64, np.complex128):
        raise ValueError(f"dtype={dtype!r} must be complex64 or complex128")
    return d
