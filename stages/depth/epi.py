"""The 4D epipolar volume EV(v, u, t, s) and its shears (thesis Sect. 6.3.1).

Shearing the volume by a disparity d lines up, at every centre-view pixel
(t, s), the samples that a scene point at disparity d leaves in all views:

    EV'_d(v, u, t, s) = EV(v, u, t + d·(vc − v), s + d·(uc − u)),

so the shear plane p_s of centre pixel (t, s) is EV'_d[:, :, t, s], an
(nv, nu) array (the brief's convention: a point at centre pixel (t_c, s_c)
with disparity d appears in view (v, u) at s = s_c + d·(uc − u),
t = t_c + d·(vc − v); d > 0 nearer than the focus plane, HCI sign).
"""

from __future__ import annotations

import math

import numpy as np


def view_centre(grid) -> tuple[float, float]:
    """(vc, uc) = ((nv − 1)/2, (nu − 1)/2), the centre of the camera grid in view steps."""
    return (grid[0] - 1) / 2.0, (grid[1] - 1) / 2.0


def margin(disparity_range, grid) -> int:
    """Pixels one shear reaches beyond a pixel: ceil(max|d|·max view offset) + 2 (cubic taps)."""
    dmax = max(abs(float(disparity_range[0])), abs(float(disparity_range[1])))
    vc, uc = view_centre(grid)
    return int(math.ceil(dmax * max(vc, uc) - 1e-9)) + 2


def cubic_weights(frac):
    """Keys cubic-convolution weights (a = −1/2) of the taps at floor−1 … floor+2.

    Reproduces polynomials up to degree 2 and passes band-limited texture far
    better than bilinear interpolation, whose blur varies with the fractional
    shift and so differs from view to view at the true disparity.
    """
    f = np.asarray(frac, dtype=np.float64)
    return np.stack([((-0.5 * f + 1.0) * f - 0.5) * f,
                     (1.5 * f - 2.5) * f * f + 1.0,
                     ((-1.5 * f + 2.0) * f + 0.5) * f,
                     (0.5 * f - 0.5) * f * f])


def shear_volume(ev, disparity) -> np.ndarray:
    """EV'_d: the volume sheared by ``disparity`` (cubic interpolation, edge samples repeated).

    Parameters
    ----------
    ev : ndarray, shape (nv, nu, h, w)
        Grey epipolar volume.
    disparity : float
        Shear factor s_xy in pixels per view step (HCI sign).

    Returns
    -------
    sheared : ndarray, shape (nv, nu, h, w), float64
        ``sheared[:, :, t, s]`` is the shear plane p_s of centre pixel (t, s).

    Notes
    -----
    Reference implementation (numpy) of the shear of Sect. 6.3.1; the sweeps
    evaluate the same samples (``stages.depth.sweep``) without forming the
    volume.
    """
    ev = np.asarray(ev, dtype=np.float64)
    nv, nu, h, w = ev.shape
    vc, uc = view_centre((nv, nu))
    out = np.empty_like(ev)
    for v in range(nv):
        for u in range(nu):
            pt = np.arange(h) + disparity * (vc - v)
            ps = np.arange(w) + disparity * (uc - u)
            i0, j0 = np.floor(pt).astype(int), np.floor(ps).astype(int)
            wt, ws = cubic_weights(pt - i0), cubic_weights(ps - j0)
            rows = np.clip(i0[None, :] + np.arange(-1, 3)[:, None], 0, h - 1)
            cols = np.clip(j0[None, :] + np.arange(-1, 3)[:, None], 0, w - 1)
            img = ev[v, u]
            acc = np.zeros((h, w))
            for a in range(4):
                for b in range(4):
                    acc += wt[a][:, None] * ws[b][None, :] * img[rows[a][:, None], cols[b][None, :]]
            out[v, u] = acc
    return out
