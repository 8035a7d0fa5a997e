"""Test holograms built directly from point sources (an independent truth for M^-1)."""

from __future__ import annotations

import numexpr as ne
import numpy as np


def point_sources(shape, *, pitch, wavelength, points, amplitudes=None, phases=None, unit=False):
    """Sum of spherical waves A e^{i(kr + phi)}/r on the plane z = 0 (thesis Eq. 3.5).

    points : (m, 3) array of (x, y, z) with z < 0, metres. Samples at (i - N/2) p.
    The phase k r is reduced mod 2 pi in float64. ``unit``: A e^{i(kr+phi)} (no 1/r).
    """
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    m = len(points)
    amplitudes = np.ones(m) if amplitudes is None else np.broadcast_to(amplitudes, (m,))
    phases = np.zeros(m) if phases is None else np.broadcast_to(phases, (m,))
    ny, nx = shape
    y = ((np.arange(ny) - ny / 2) * pitch)[:, None]
    x = ((np.arange(nx) - nx / 2) * pitch)[None, :]
    k = 2 * np.pi / wavelength
    out = np.zeros(shape, dtype=np.complex128)
    for (px, py, pz), a, ph in zip(points, amplitudes, phases):
        # k r = k |z| + k rho^2 / (r + |z|): the large part reduced mod 2 pi once, in float64
        base = float(np.fmod(k * abs(pz), 2 * np.pi) + ph)
        az, a = abs(float(pz)), float(a)
        out += ne.evaluate("where(unit, a, a / sqrt(rho2 + az**2)) * exp(1j * (base + k * rho2 / (sqrt(rho2 + az**2) + az)))",
                           local_dict={"rho2": (x - px) ** 2 + (y - py) ** 2, "az": az, "a": a, "k": k,
                                       "base": base, "unit": bool(unit)})
    return out.astype(np.complex64)
