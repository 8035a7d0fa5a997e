"""Wavefield from a real-valued hologram (thesis Sect. 4.2 step 2, Eq. 4.4, Sect. 3.5.2).

U(P) = R'(P) H'(P), with the reconstruction wave R' equal to the recording reference and
H' = H - mean(H) the DC-suppressed hologram (zero-order term removed).
"""

from __future__ import annotations

import numpy as np


def reference_wave(rows, cols, *, shape, pitch, wavelength, direction, amplitude=1.0):
    """Plane reference wave A0 exp(i k (alpha x + beta y)) on hologram samples ``rows`` x ``cols``.

    ``direction`` = (alpha, beta) direction cosines; sample [i, j] at ((i - ny/2) p, (j - nx/2) p).
    """
    k = 2 * np.pi / wavelength
    y = (np.arange(rows.start, rows.stop) - shape[0] / 2) * pitch
    x = (np.arange(cols.start, cols.stop) - shape[1] / 2) * pitch
    a, b = direction
    phase = np.mod(k * (a * x[None, :] + b * y[:, None]), 2 * np.pi)
    return (amplitude * np.exp(1j * phase)).astype(np.complex64)


def reconstruct(block, *, attrs, wavelength, rows, cols, shape):
    """U = R' (H - mean H) for a block of a real hologram.

    attrs may give ``reference_direction`` (alpha, beta) (default (0, 0): on-axis),
    ``reference_amplitude`` (default 1) and ``hologram_mean`` (default: the block's mean).

    Notes
    -----
    Thesis Eq. 4.4: U = R' H' ~ O (plus the twin term R'^2 O*, which an off-axis reference sends
    to other directions, Sect. 3.5). U is divided by |A0|^2 so that U ~ O.
    """
    block = np.asarray(block, np.float64)
    mean = float(attrs.get("hologram_mean", block.mean()))
    amp = float(attrs.get("reference_amplitude", 1.0))
    ref = reference_wave(rows, cols, shape=shape, pitch=float(attrs["pitch"]), wavelength=wavelength,
                         direction=tuple(attrs.get("reference_direction", (0.0, 0.0))), amplitude=amp)
    return (ref * (block - mean) / amp ** 2).astype(np.complex64)
