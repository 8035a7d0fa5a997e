"""Quantization of complex hologram samples (thesis Sect. 6.4 "Compression").

The thesis follows Shortt, Naughton and Javidi (2006): non-linear quantization keeps a
hologram's spatial detail at few bits per complex number. Here b bits per complex sample
are split evenly between the real and the imaginary part, each quantized to one of
2^(b/2) levels. ``"lloyd"`` levels minimise the mean squared error for the data's own
distribution (Lloyd-Max, i.e. 1-D k-means: levels are the centroids of their cells, cell
borders the midpoints between levels); ``"uniform"`` levels are evenly spaced over
[-max|x|, max|x|], the linear quantizer it is compared with.

References
----------
[SNJ06] of the thesis: A. E. Shortt, T. J. Naughton, B. Javidi (2006), non-uniform
quantization of digital holograms (no DOI checked here). S. P. Lloyd, "Least squares quantization in PCM", IEEE Trans.
Inf. Theory 28 (1982), doi:10.1109/TIT.1982.1056489.
"""

from __future__ import annotations

import numpy as np

SCHEMES = ("lloyd", "uniform")


def check_bits(bits):
    """b bits per complex sample: even, 2..16 (b/2 per real and imaginary part)."""
    if int(bits) != bits or bits < 2 or bits > 16 or bits % 2:
        raise ValueError(f"bits={bits!r} per complex sample must be an even integer in 2..16 "
                         "(b/2 bits each for the real and the imaginary part)")
    return int(bits)


def lloyd_max(values, n_levels, *, iterations=100):
    """Lloyd-Max levels (sorted, float64) for the samples ``values`` (1-D, real).

    Starts from the quantiles (i + 1/2)/L and alternates nearest-level cells and
    centroids; a level whose cell is empty keeps its value.
    """
    values = np.asarray(values, np.float64).ravel()
    if values.size == 0:
        return np.zeros(n_levels)
    levels = np.quantile(values, (np.arange(n_levels) + 0.5) / n_levels)
    for _ in range(iterations):
        cells = np.searchsorted(0.5 * (levels[1:] + levels[:-1]), values)
        count = np.bincount(cells, minlength=n_levels)
        total = np.bincount(cells, weights=values, minlength=n_levels)
        new = np.where(count > 0, total / np.maximum(count, 1), levels)
        new = np.sort(new)
        if np.allclose(new, levels, rtol=0, atol=1e-12 * (np.abs(levels).max() + 1e-300)):
            break
        levels = new
    return levels


def uniform_levels(values, n_levels):
    """Evenly spaced mid-rise levels over [-max|x|, max|x|]."""
    m = float(np.abs(values).max()) if np.size(values) else 0.0
    step = 2 * m / n_levels
    return -m + step * (np.arange(n_levels) + 0.5)


def fit_levels(field, bits, *, scheme="lloyd", max_samples=32768):
    """Levels for the real and imaginary parts of ``field`` pooled (circular data), float32.

    At most ``max_samples`` complex samples (a regular stride through the array) feed the fit.
    """
    n_levels = 2 ** (check_bits(bits) // 2)
    flat = np.asarray(field).ravel()
    stride = max(1, flat.size // max_samples)
    sample = flat[::stride]
    pooled = np.concatenate([sample.real, sample.imag]).astype(np.float64)
    if scheme == "lloyd":
        return lloyd_max(pooled, n_levels).astype(np.float32)
    if scheme == "uniform":
        return uniform_levels(pooled, n_levels).astype(np.float32)
    raise ValueError(f"scheme={scheme!r} must be one of {SCHEMES}")


def encode(field, levels):
    """Indices (..., 2) of the nearest level for the real and imaginary parts (uint8 or uint16)."""
    borders = 0.5 * (levels[1:] + levels[:-1])
    dtype = np.uint8 if len(levels) <= 256 else np.uint16
    return np.stack([np.searchsorted(borders, field.real), np.searchsorted(borders, field.imag)],
                    axis=-1).astype(dtype)


def decode(codes, levels):
    """Complex64 samples from :func:`encode`'s indices."""
    lv = np.asarray(levels, np.float32)
    return (lv[codes[..., 0]] + 1j * lv[codes[..., 1]]).astype(np.complex64)
