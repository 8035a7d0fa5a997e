"""Speckle reduction: hologram sets and random-phase iterations (thesis Sect. 6.3.2, 4.4.5).

Design choice
-------------
The design card draws ``speckle`` as its own box between ``hologram`` and ``inverse``. In
the code the n hologram sets are a parameter of the ``hologram`` stage (``sets``,
``iterations``) and this module holds the logic the hologram and render stages share:
which set a source belongs to, how set and iteration images are composed, and the
speckle-contrast measure. A separate stage would re-read the same light-field views,
redo the same tile-footprint search and write a node of the same format [k, c, y, x];
evaluating all sets in one pass over a chunk's sources is cheaper and keeps one node
format. There is therefore no ``STAGE`` here and no ``data_schema/params/speckle.schema.json``.

Hologram axis k
---------------
``k = iteration * sets + set``: ``sets`` hologram sets (every n-th source, summed in
intensity when rendered) times ``iterations`` random-phase draws (composed by mean or max).
"""

from __future__ import annotations

import math

import numpy as np


def set_stride(n_sets):
    """Row stride a of the set lattice k = (s_c + a t_c) mod n.

    With a = round(sqrt(n)) horizontal (+-1), vertical (+-a) and, for n >= 4, diagonal
    (a +- 1) neighbours all land in different sets.
    """
    return max(1, int(round(math.sqrt(n_sets))))


def assign_sets(cells, n_sets):
    """Speckle set of each source from its centre-view cell (t_c, s_c, d_bin).

    Parameters
    ----------
    cells : ndarray of int, shape (..., 3)
        Centre-view cells of the sources (:func:`stages.holo.sources.centre_cells`).
    n_sets : int
        Number of hologram sets n >= 1.

    Returns
    -------
    ndarray of int, shape (...)
        Set index in [0, n). Corresponding rays of one scene point share a cell and hence a set;
        neighbouring rays of a view (adjacent pixels, the same frequency band of the aperture,
        Sect. 6.3.2) fall into different sets.

    Notes
    -----
    Thesis Sect. 6.3.2 "Speckle elimination": every n-th point source into one hologram. The
    thesis does not say how "every n-th" is ordered in 2-D; a lattice colouring of the pixel
    grid makes neighbours differ in both directions (a checkerboard for n = 2, Fig. 6.9).
    """
    if int(n_sets) < 1:
        raise ValueError(f"sets: {n_sets} must be >= 1")
    cells = np.asarray(cells, np.int64)
    return np.mod(cells[..., 1] + set_stride(n_sets) * cells[..., 0], int(n_sets))


def compose(images, *, sets, iterations, composition="mean"):
    """Combine per-hologram intensity images into one (Sect. 6.3.2 and 4.4.5).

    Parameters
    ----------
    images : ndarray, shape (sets * iterations, ...)
        Intensity image of each hologram k = iteration * sets + set.
    composition : {"mean", "max"}
        How the iterations are combined: per-pixel mean (blending) or maximum.

    Returns
    -------
    ndarray, shape (...)
        Sum over sets, then mean or max over iterations.
    """
    images = np.asarray(images)
    if images.shape[0] != sets * iterations:
        raise ValueError(f"images: {images.shape[0]} holograms but sets x iterations = {sets} x {iterations}")
    per_iteration = images.reshape((iterations, sets) + images.shape[1:]).sum(axis=1)
    if composition == "mean":
        return per_iteration.mean(axis=0)
    if composition == "max":
        return per_iteration.max(axis=0)
    raise ValueError(f"composition: {composition!r} must be 'mean' or 'max'")


def speckle_contrast(intensity, mask=None):
    """Speckle contrast C = std(I) / mean(I) over ``mask`` (all pixels by default)."""
    intensity = np.asarray(intensity, np.float64)
    values = intensity[mask] if mask is not None else intensity.ravel()
    mean = values.mean()
    if mean <= 0:
        raise ValueError("intensity: mean is not positive, speckle contrast undefined")
    return float(values.std() / mean)
