"""HCI 4D light field benchmark scores of a disparity map: BadPix(τ), MSE×100, evaluation masks.

Reference: K. Honauer, O. Johannsen, D. Kondermann, B. Goldluecke, "A dataset and
evaluation methodology for depth estimation on 4D light fields", ACCV 2016,
doi:10.1007/978-3-319-54187-7_2 (15 px border ignored on 512×512 views).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def border_mask(shape, *, border_per_512=15) -> np.ndarray:
    """True inside the evaluated area: the HCI 15-px-per-512 border scaled to ``shape`` (h, w)."""
    h, w = shape
    bt, bs = round(border_per_512 * h / 512), round(border_per_512 * w / 512)
    mask = np.zeros((h, w), bool)
    mask[bt:h - bt, bs:w - bs] = True
    return mask


def badpix(disparity, truth, threshold, mask=None) -> float:
    """Percentage of masked pixels with |d − d_gt| > ``threshold`` (pixels per view step)."""
    err = np.abs(np.asarray(disparity, float) - np.asarray(truth, float))
    err = np.where(np.isfinite(err), err, np.inf)
    sel = np.ones(err.shape, bool) if mask is None else np.asarray(mask, bool)
    return float(100.0 * np.mean(err[sel] > threshold)) if sel.any() else float("nan")


def mse100(disparity, truth, mask=None) -> float:
    """100 × mean squared disparity error over the masked pixels (HCI's MSE×100)."""
    err = np.asarray(disparity, float) - np.asarray(truth, float)
    sel = np.ones(err.shape, bool) if mask is None else np.asarray(mask, bool)
    return float(100.0 * np.mean(err[sel] ** 2)) if sel.any() else float("nan")


def edge_band(truth, *, jump=0.25, width=3) -> np.ndarray:
    """Pixels within ``width`` px of a depth edge (a disparity jump > ``jump`` between neighbours)."""
    truth = np.asarray(truth, float)
    edges = np.zeros(truth.shape, bool)
    dv = np.abs(np.diff(truth, axis=0)) > jump
    du = np.abs(np.diff(truth, axis=1)) > jump
    edges[:-1] |= dv
    edges[1:] |= dv
    edges[:, :-1] |= du
    edges[:, 1:] |= du
    return ndimage.binary_dilation(edges, iterations=width) if width > 0 else edges


def scores(disparity, truth, mask=None) -> dict:
    """BadPix(0.07), BadPix(0.03) (percent) and MSE×100 on the border-masked centre view."""
    m = border_mask(np.shape(truth))
    if mask is not None:
        m &= np.asarray(mask, bool)
    return {"badpix07": badpix(disparity, truth, 0.07, m), "badpix03": badpix(disparity, truth, 0.03, m),
            "mse100": mse100(disparity, truth, m)}
