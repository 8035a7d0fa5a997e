"""Grey conversion of a colour light field along the first principal component (Sect. 6.3.1)."""

from __future__ import annotations

import numpy as np


def principal_axis(image) -> np.ndarray:
    """First principal component of the colours of ``image``.

    Parameters
    ----------
    image : ndarray, shape (..., c)
        Linear colour values; any leading shape (one view or many).

    Returns
    -------
    axis : ndarray, shape (c,), float64
        Unit vector along which the colours vary most, signed so that its
        components sum to ≥ 0 (brighter colours project to larger grey). For
        c = 1, or colours without variance, the luminance-like (1, …, 1)/√c.

    Notes
    -----
    Thesis Sect. 6.3.1, "Gray Channel Evaluation": the first principal
    component of one image is the axis onto which the colours of all views
    are projected, so one scene colour gets one grey value in every view.
    """
    image = np.asarray(image, dtype=np.float64)
    c = image.shape[-1]
    flat = image.reshape(-1, c)
    flat = flat[np.all(np.isfinite(flat), axis=1)]
    default = np.full(c, 1.0 / np.sqrt(c))
    if c == 1 or flat.shape[0] < 2:
        return default
    cov = np.cov(flat, rowvar=False)
    vals, vecs = np.linalg.eigh(cov)
    if vals[-1] <= 1e-12 * max(1.0, float(np.trace(cov))):
        return default
    axis = vecs[:, -1]
    return axis if axis.sum() >= 0 else -axis


def to_grey(lf, axis) -> np.ndarray:
    """Project colours onto ``axis``: LF[..., c] → grey[...] float32."""
    lf = np.asarray(lf)
    return np.tensordot(lf, np.asarray(axis, dtype=np.float32), axes=([-1], [0])).astype(np.float32)
