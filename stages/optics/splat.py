"""Sharing energy out onto pixels: each sample's cell split over the pixel cells it covers.

A sample (a spectrum bin, a ray) at continuous pixel position (t, s) stands for a small
rectangle of half-widths (ht, hs) pixels; pixel (i, j) is the cell [i - 1/2, i + 1/2) x
[j - 1/2, j + 1/2). The sample's energy goes to the (at most two per axis) pixels its rectangle
overlaps, in proportion to the overlap, so the shares of every sample add up to one: a
partition of unity, and a uniform density gives every pixel its own area. Half-widths are
clipped to 1/2 (a cell wider than a pixel would reach a third one); a half-width of 1/2 is the
bilinear split. Shares that fall beyond the image are dropped.

Used by the wave camera (:mod:`stages.holo.wavecam`, which maps bins to pixels inline) and the
inverse mapping (:mod:`stages.inverse_ops.mapping`).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def deposit(out, e, t, s, ht, hs):
    """Add energy ``e`` of the sample at (t, s) with half-widths (ht, hs) to ``out`` (h, w)."""
    h, w = out.shape
    ht = min(max(ht, 1e-9), 0.5)
    hs = min(max(hs, 1e-9), 0.5)
    kt = int(math.floor(t - ht + 0.5))
    ks = int(math.floor(s - hs + 0.5))
    wt1 = min(max((t + ht - (kt + 0.5)) / (2 * ht), 0.0), 1.0)
    ws1 = min(max((s + hs - (ks + 0.5)) / (2 * hs), 0.0), 1.0)
    for a in range(2):
        tt = kt + a
        wt = wt1 if a else 1.0 - wt1
        if wt <= 0.0 or tt < 0 or tt >= h:
            continue
        for b in range(2):
            ss = ks + b
            ws = ws1 if b else 1.0 - ws1
            if ws <= 0.0 or ss < 0 or ss >= w:
                continue
            out[tt, ss] += e * wt * ws


@numba.njit(cache=True, nogil=True)
def _splat_samples(energy, t, s, ht, hs, out):
    for i in range(energy.size):
        if math.isfinite(t[i]) and math.isfinite(s[i]):
            deposit(out, energy[i], t[i], s[i], ht[i], hs[i])


def splat_samples(energy, t, s, resolution, *, half_widths=None):
    """Image (h, w) float64 of the samples' energies shared out over the pixels they cover.

    ``energy``, ``t``, ``s`` (and each of ``half_widths``) are arrays of one shape; NaN
    positions are skipped; ``half_widths`` None: 1/2 (bilinear).
    """
    flat = lambda x: np.ascontiguousarray(np.broadcast_to(np.asarray(x, np.float64), np.shape(t)).ravel())
    if half_widths is None:
        half_widths = (0.5, 0.5)
    ht, hs = (np.nan_to_num(flat(x), nan=1e-9) for x in half_widths)
    out = np.zeros(tuple(resolution), np.float64)
    _splat_samples(flat(energy), flat(t), flat(s), ht, hs, out)
    return out
