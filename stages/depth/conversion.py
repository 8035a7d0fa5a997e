"""Disparity ↔ metric depth for the sensor-shifted camera grid (thesis Eq. 6.3)."""

from __future__ import annotations

import math

import numpy as np


def focal_length_from_fov(pixels: int, fov: float) -> float:
    """f_px = (N/2) / tan(ϑ/2): focal length in pixels of N pixels spanning field of view ϑ (radians)."""
    if not 0 < fov < math.pi:
        raise ValueError(f"fov={fov!r} rad must be in (0, pi)")
    return 0.5 * pixels / math.tan(0.5 * fov)


def disparity_to_depth(disparity, *, baseline, focal_length_px, focus_distance=math.inf) -> np.ndarray:
    """Depth Z (metres) of a disparity d (pixels per view step, HCI sign).

    Parameters
    ----------
    disparity : array_like
        d, pixels per view step, positive nearer than the focus plane.
    baseline : float
        Camera spacing Δu, metres (> 0).
    focal_length_px : float
        f_px, pixels (> 0).
    focus_distance : float
        Z_f of the zero-disparity plane, metres; ``inf`` for unshifted sensors.

    Returns
    -------
    depth : ndarray, float32
        Z = 1 / (d/(f_px·b) + 1/Z_f), the inverse of d = f_px·b·(1/Z − 1/Z_f);
        ``inf`` where 1/Z ≤ 0 (beyond infinity).

    Notes
    -----
    Thesis Eq. 6.3, z_R = Δu / ((d_px/N)·2·tan(ϑ/2)), is the case Z_f = ∞
    with f_px = N/(2 tan(ϑ/2)) (:func:`focal_length_from_fov`): Z = Δu·f_px/d.
    The brief's cameras shift their sensors so that Z_f has zero disparity,
    which adds the 1/Z_f term.
    """
    if not (baseline > 0 and math.isfinite(baseline)):
        raise ValueError(f"baseline={baseline!r} must be a finite length > 0 (metres)")
    if not (focal_length_px > 0 and math.isfinite(focal_length_px)):
        raise ValueError(f"focal_length_px={focal_length_px!r} must be a finite number of pixels > 0")
    if not focus_distance > 0:
        raise ValueError(f"focus_distance={focus_distance!r} must be > 0 metres (inf for no sensor shift)")
    inv = np.asarray(disparity, dtype=np.float64) / (focal_length_px * baseline) + 1.0 / focus_distance
    with np.errstate(divide="ignore"):
        depth = np.where(inv > 0, 1.0 / np.where(inv > 0, inv, 1.0), np.inf)
    return depth.astype(np.float32)


def depth_to_disparity(depth, *, baseline, focal_length_px, focus_distance=math.inf) -> np.ndarray:
    """d = f_px·b·(1/Z − 1/Z_f), pixels per view step (the inverse of :func:`disparity_to_depth`)."""
    depth = np.asarray(depth, dtype=np.float64)
    return (focal_length_px * baseline * (1.0 / depth - 1.0 / focus_distance)).astype(np.float32)
