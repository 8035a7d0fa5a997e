"""Light-field views from a hologram: the inverse mapping M^-1 of thesis Sect. 6.5-6.6."""

from __future__ import annotations

import numpy as np

from stages.inverse_ops.geometry import pixel_directions, view_centres
from stages.inverse_ops.stft import (aperture_kernel, aperture_origin, bin_coordinates, cut_aperture,
                                     edge_coverage, local_spectrum, radiometric_gain, sample_complex, sample_intensity,
                                     spectral_intensity, window_energy)


def lightfield_views(field, *, pitch, wavelength, hologram_shape, grid, baseline, resolution,
                     focal_length_px, focus_distance, aperture_samples, view_rows=None, row_offset=0,
                     apodization="cosine", amplitude="thesis", edge_correction=True, batch=16,
                     workers=None):
    """Views LF[v, u, t, s] of one wavelength of a hologram, speckle sets summed in intensity.

    Parameters
    ----------
    field : ndarray, shape (k, rows, nx), complex
        k speckle sets of one wavelength; ``rows`` rows of the full hologram
        starting at full-hologram row ``row_offset`` (a slab holding every
        aperture of ``view_rows``; the rest counts as zero).
    pitch, wavelength : float
        Metres.
    hologram_shape : (int, int)
        (ny, nx) of the full hologram.
    grid, baseline, resolution, focal_length_px, focus_distance
        The light-field geometry (team brief's LF attrs), SI units.
    aperture_samples : int
        Even aperture width n in hologram samples (square aperture).
    view_rows : sequence of int, optional
        The view rows v to compute (default all).
    apodization : {"cosine", "hann", "none"}
    amplitude : {"thesis", "unit"}
        Source amplitude convention, see :func:`stft.radiometric_gain`.
    edge_correction : bool
        Divide by :func:`stft.edge_coverage`: right when the hologram holds sources only
        inside the light field's field of view (as the forward mapping M makes it).
    batch : int
        Apertures transformed per FFT call.

    Returns
    -------
    ndarray, shape (len(view_rows), nu, h, w), float32
        Intensity of the sources seen by each pixel (the light field's linear
        value for this channel).

    Notes
    -----
    For view (v, u) the aperture is centred on the camera position, multiplied
    by the lens function L = exp(-ik r) focused at Z_f (Eq. 6.7) and the
    window, and Fourier transformed (STFT, Eq. 6.5-6.6). Each pixel's
    direction cosines (Eq. 4.6 in the brief's sheared-frustum convention) pick
    a point of |S|^2 by bilinear interpolation; the k speckle sets add in
    intensity (Sect. 6.3.2). The DFT's bin grid is shifted by a fraction of a
    bin per view (a linear phase ramp on the aperture) so that the centre
    pixel's direction falls on a bin: the pixels then sample the local
    spectrum at their own directions rather than between bins. Apertures running past the hologram's border see
    zeros there; the gain uses the window energy actually inside, so border
    views keep their brightness.
    """
    nv, nu = grid
    h, w = resolution
    n = int(aperture_samples)
    view_rows = list(range(nv)) if view_rows is None else list(view_rows)
    ys, xs = view_centres(grid, baseline)
    kernel = aperture_kernel(n, pitch=pitch, wavelength=wavelength, focal_length=focus_distance,
                             apodization=apodization)
    q = n * pitch / (wavelength * focal_length_px)
    out = np.zeros((len(view_rows), nu, h, w), dtype=np.float32)
    coverage = 1.0
    if edge_correction:
        coverage = edge_coverage(n, q, h, apodization)[:, None] * edge_coverage(n, q, w, apodization)[None, :]
    jobs = [(i, u) for i in range(len(view_rows)) for u in range(nu)]
    for start in range(0, len(jobs), batch):
        chunk = jobs[start:start + batch]
        blocks, metas = [], []
        for i, u in chunk:
            origin, centre = aperture_origin((xs[u], ys[view_rows[i]]), n, pitch=pitch, shape=hologram_shape)
            block, inside = cut_aperture(field, origin, n, row_offset=row_offset)
            alpha, beta, dist = pixel_directions(resolution, focal_length_px=focal_length_px,
                                                 focus_distance=focus_distance, centre=centre,
                                                 dtype=np.float32)
            mx, my = bin_coordinates(alpha, beta, n=n, pitch=pitch, wavelength=wavelength)
            dx, dy = _fraction(mx[h // 2, w // 2]), _fraction(my[h // 2, w // 2])
            blocks.append(block * (_ramp(n, dy)[:, None] * _ramp(n, dx)[None, :]))
            metas.append((i, u, mx - dx, my - dy, dist, inside))
        intensity = spectral_intensity(np.stack(blocks), kernel, workers=workers).sum(axis=1)
        for spec, (i, u, mx, my, dist, inside) in zip(intensity, metas):
            gain = radiometric_gain(dist, n=n, pitch=pitch, wavelength=wavelength,
                                    focal_length_px=focal_length_px, focus_distance=focus_distance,
                                    energy=window_energy(n, inside, apodization), amplitude=amplitude)
            out[i, u] = sample_intensity(spec, mx, my, bins_per_pixel=q) * (gain / coverage)
    return out


def camera_view(field, *, pitch, wavelength, position, look_at, resolution, focal_length_px, focus_distance,
                aperture_samples, apodization="cosine", amplitude="thesis"):
    """Complex image of one camera on the hologram plane, per speckle set / iteration.

    Parameters
    ----------
    field : ndarray, shape (k, ny, nx), complex
        The whole hologram at ``wavelength``.
    position : (float, float)
        Aperture centre (x, y) on the hologram plane, metres.
    look_at : (float, float)
        Focus-plane point (x, y) seen by the principal point (``position`` for a camera
        looking straight along -z).
    focus_distance : float
        Lens focal distance f (Eq. 4.8), metres; the pixels look at the plane Z = f.

    Returns
    -------
    image : ndarray, shape (k, h, w), complex64
        Local spectrum at each pixel's direction, scaled so |image|^2 is the source
        intensity (see :func:`stft.radiometric_gain`); its phase is k (R - f) + phi_0
        for a source at distance R (Eq. 4.12).
    alpha, beta : ndarray, shape (h, w)
        The pixels' direction cosines.
    """
    n = int(aperture_samples)
    origin, centre = aperture_origin(position, n, pitch=pitch, shape=field.shape[-2:])
    shift = (look_at[0] - position[0] + centre[0], look_at[1] - position[1] + centre[1])
    alpha, beta, dist = pixel_directions(resolution, focal_length_px=focal_length_px,
                                         focus_distance=focus_distance, centre=centre, look_at=shift)
    mx, my = bin_coordinates(alpha, beta, n=n, pitch=pitch, wavelength=wavelength)
    h, w = resolution
    dx, dy = _fraction(mx[h // 2, w // 2]), _fraction(my[h // 2, w // 2])
    block, inside = cut_aperture(field, origin, n)
    block = block * (_ramp(n, dy)[:, None] * _ramp(n, dx)[None, :])
    kernel = aperture_kernel(n, pitch=pitch, wavelength=wavelength, focal_length=focus_distance,
                             apodization=apodization)
    spec = local_spectrum(block, kernel)
    gain = np.sqrt(radiometric_gain(dist, n=n, pitch=pitch, wavelength=wavelength, focal_length_px=focal_length_px,
                                    focus_distance=focus_distance, energy=window_energy(n, inside, apodization),
                                    amplitude=amplitude))
    image = np.stack([sample_complex(s, mx - dx, my - dy) for s in spec]) * gain
    return image, alpha, beta


def _fraction(index):
    """Signed distance of a fractional bin index from the nearest integer, in (-0.5, 0.5]."""
    return float(index - np.round(index))


def _ramp(n, shift):
    """exp(-2 pi i shift (j - n/2) / n): moves the DFT's bins by ``shift`` so bin m samples m + shift."""
    return np.exp(-2j * np.pi * shift * (np.arange(n) - n / 2) / n).astype(np.complex64)
