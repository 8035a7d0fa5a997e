"""EPI structure-tensor disparity: the local baseline the FMC is compared against.

Each horizontal EPI (fixed v, t: an image over (u, s)) and vertical EPI
(fixed u, s: over (v, t)) shows a scene point as a line s = s_c + d·(uc − u);
the orientation of the 2×2 structure tensor of the EPI gives d, its
coherence how much to trust it, and of the two estimates per ray the more
coherent one is kept.

Reference: S. Wanner, B. Goldluecke, "Globally consistent depth labeling of 4D
light fields", CVPR 2012, doi:10.1109/CVPR.2012.6247656 (the local estimate,
without the global labelling).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .grey import principal_axis, to_grey


def _epi_orientation(grey, view_axis, pixel_axis, inner, outer):
    """(disparity, coherence) from the structure tensor of the EPIs spanned by two axes of grey."""
    sig_i = [0.0] * grey.ndim
    sig_i[view_axis] = sig_i[pixel_axis] = inner
    order_v = [0] * grey.ndim
    order_v[view_axis] = 1
    order_p = [0] * grey.ndim
    order_p[pixel_axis] = 1
    gv = ndimage.gaussian_filter(grey, sig_i, order=order_v, mode="nearest")
    gp = ndimage.gaussian_filter(grey, sig_i, order=order_p, mode="nearest")
    sig_o = [0.0] * grey.ndim
    sig_o[view_axis] = sig_o[pixel_axis] = outer
    jvv = ndimage.gaussian_filter(gv * gv, sig_o, mode="nearest")
    jvp = ndimage.gaussian_filter(gv * gp, sig_o, mode="nearest")
    jpp = ndimage.gaussian_filter(gp * gp, sig_o, mode="nearest")
    half = 0.5 * (jvv + jpp)
    root = np.sqrt(0.25 * (jvv - jpp) ** 2 + jvp ** 2)
    lmin, lmax = half - root, half + root
    with np.errstate(invalid="ignore", divide="ignore"):
        # Line direction (1, −d) in (view, pixel) is the eigenvector of lmin.
        d = jvp / (jpp - lmin)
        coh = ((lmax - lmin) / (lmax + lmin)) ** 2
    return np.nan_to_num(d), np.nan_to_num(coh)


def structure_tensor_disparity(lf, *, disparity_range=None, inner=0.8, outer=1.5) -> np.ndarray:
    """Disparity of every ray from EPI structure tensors (local, no global optimisation).

    Parameters
    ----------
    lf : ndarray, shape (nv, nu, h, w, c) or (nv, nu, h, w)
        Light field, HCI order.
    disparity_range : (float, float), optional
        Clip the estimate to [dmin, dmax] pixels per view step.
    inner, outer : float
        Gaussian σ (in samples, along the view and pixel axes of each EPI) of
        the derivative and of the tensor smoothing.

    Returns
    -------
    disparity : ndarray (nv, nu, h, w), float32
        Pixels per view step, HCI sign: a line s = s_c + d(uc − u) has
        ∂s/∂u = −d, so with gradient (I_u, I_s) ⟂ (1, −d), d = J_us/(J_ss − λ_min).
    """
    lf = np.asarray(lf, dtype=np.float32)
    if lf.ndim == 4:
        lf = lf[..., None]
    if lf.ndim != 5:
        raise ValueError(f"lf has shape {lf.shape}: expected LF[v, u, t, s, c]")
    nv, nu = lf.shape[:2]
    grey = to_grey(lf, principal_axis(lf[nv // 2, nu // 2])).astype(np.float64)
    d_h, c_h = _epi_orientation(grey, 1, 3, inner, outer)
    d_v, c_v = _epi_orientation(grey, 0, 2, inner, outer)
    d = np.where(c_h >= c_v, d_h, d_v)
    if disparity_range is not None:
        d = np.clip(d, *disparity_range)
    return d.astype(np.float32)
