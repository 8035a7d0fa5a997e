"""A one-point hologram node (CGH-style: visible wavelength, 4 um pitch) for the render tests."""

import numpy as np

from stages.contract import NodeView
from stages.holo.pointsum import point_sum

PITCH = 4e-6
WAVELENGTH = 500e-9


def point_hologram(n=512, source=(0.0, 0.0, -0.1), wavelength=WAVELENGTH):
    """Hologram node of one point source whose wave reaches the plane with amplitude ~1."""
    z = -source[2]
    field = point_sum((n, n), origin=(-n / 2 * PITCH, -n / 2 * PITCH), pitch=PITCH, positions=[source],
                      amplitudes=[z], phases=[0.0], wavelengths=[wavelength])
    return NodeView.from_numpy({"field": field[None]},
                               {"pitch": PITCH, "wavelengths": [wavelength], "shape": [n, n], "z": 0.0})


def encircled_diameter(img, fraction=0.84):
    """Diameter (px) of the circle about the intensity centroid holding ``fraction`` of the energy."""
    t, s = np.indices(img.shape)
    w = img / img.sum()
    r = np.hypot(t - (w * t).sum(), s - (w * s).sum()).ravel()
    order = np.argsort(r)
    return 2 * float(np.interp(fraction, np.cumsum(img.ravel()[order]) / img.sum(), r[order]))


def centroid(img, radius=3):
    """Intensity centroid (t, s) within ``radius`` pixels of the brightest pixel."""
    i, j = np.unravel_index(np.argmax(img), img.shape)
    sl = (slice(max(i - radius, 0), i + radius + 1), slice(max(j - radius, 0), j + radius + 1))
    t, s = np.indices(img.shape)
    w = img[sl]
    return float((t[sl] * w).sum() / w.sum()), float((s[sl] * w).sum() / w.sum())
