"""Light-field views from a hologram: the inverse mapping M^-1 of thesis Sect. 6.5-6.6."""

from __future__ import annotations

import numpy as np
import scipy.fft

from stages.inverse_ops.geometry import pixel_directions, view_centres
from stages.inverse_ops.mapping import (FOLD_REACH, bin_pixels, bin_widths, focus_points, fold, padding_for,
                                        probe_centres, splat,
                                        zone_centres, zone_kernels, zone_weights, zones_for)
from stages.inverse_ops.stft import (aperture_kernel, aperture_origin, bin_coordinates, cut_aperture,
                                     edge_coverage, local_spectrum, radiometric_gain, sample_complex, sample_intensity,
                                     window_energy)


def lightfield_views(field, *, pitch, wavelength, hologram_shape, grid, baseline, resolution,
                     focal_length_px, focus_distance, aperture_samples, view_rows=None, row_offset=0,
                     apodization="cosine", amplitude="thesis", edge_correction=True, lens_zones=0, padding=0,
                     batch=16, workers=None):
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
        Give the border pixels the light their sources spread beyond the border: mirrored
        back (:func:`mapping.fold`) where the spectrum is splatted, divided by
        :func:`stft.edge_coverage` where it is read by interpolation. Right when the
        hologram holds sources only inside the light field's field of view (as the
        forward mapping M makes it).
    lens_zones : int
        Zone lenses per axis (:mod:`stages.inverse_ops.mapping`); 0: the fewest whose
        residual aberration stays below :data:`mapping.ABERRATION_TOLERANCE` px in
        every view of ``view_rows`` (:func:`mapping.zones_for`).
    padding : int
        Zero-padding factor P of the apertures' FFTs (P n bins per axis, P^2 the cost) for
        the splat; 0: the least that gives every pixel of every view of ``view_rows``
        :data:`mapping.MIN_BINS_PER_PIXEL` bins per axis (:func:`mapping.padding_for`).
    batch : int
        Spectra transformed per FFT call.

    Returns
    -------
    ndarray, shape (len(view_rows), nu, h, w), float32
        Intensity of the sources seen by each pixel (the light field's linear
        value for this channel).

    Notes
    -----
    For view (v, u) the aperture is centred on the camera position, multiplied
    by the window and the lens of each zone (Eq. 6.7, aimed at the zone's
    focus-plane point) and Fourier transformed (STFT, Eq. 6.5-6.6). With more
    than 1.5 bins per pixel (q = n p / (lambda f_px)) every bin's energy |S|^2,
    summed over the k speckle sets (Sect. 6.3.2), is shared among the pixels its
    cell covers around the continuous pixel position of its direction (Eq. 4.6
    inverted, :func:`mapping.bin_pixels`, area weights :func:`mapping.splat`) and
    divided by N^2 sum(w^2) (Parseval, N = P n bins after zero padding): a
    partition of unity, so a source's energy is conserved whatever the number of
    bins per pixel, and each pixel sums the energy of its own solid angle -- the
    low-pass of Sect. 6.3.2 / 4.4.5 that averages the finer speckle of the many
    bins. Zone spectra are mixed per bin with the bilinear weights of the zone
    centres (:func:`mapping.zone_weights`). With fewer bins per pixel each pixel reads the intensity bilinearly at
    its direction, times the bins-per-pixel Jacobian (:func:`stft.radiometric_gain`).
    Apertures running past the hologram's border see zeros there; the window
    energy actually inside sets the gain, so border views keep their brightness.
    """
    nv, nu = grid
    n = int(aperture_samples)
    view_rows = list(range(nv)) if view_rows is None else list(view_rows)
    ys, xs = view_centres(grid, baseline)
    q = n * pitch / (wavelength * focal_length_px)
    geo = dict(resolution=tuple(resolution), focal_length_px=focal_length_px, focus_distance=focus_distance)
    if not lens_zones:
        lens_zones = zones_for(aperture=n * pitch, centres=probe_centres(ys, xs), apodization=apodization, **geo)
    view = _splat_view if q > 1.5 else _pull_view
    axial = None
    if q <= 1.5 and int(lens_zones) == 1:
        # one lens on every aperture's axis (thesis Eq. 6.7), the same for all views: built once
        axial = aperture_kernel(n, pitch=pitch, wavelength=wavelength, focal_length=focus_distance,
                                apodization=apodization)[None]
    if q > 1.5 and not padding:
        padding = padding_for(n, pitch=pitch, wavelength=wavelength, centres=probe_centres(ys, xs), **geo)
    out = np.zeros((len(view_rows), nu) + tuple(resolution), dtype=np.float32)
    for i, v in enumerate(view_rows):
        for u in range(nu):
            origin, centre = aperture_origin((xs[u], ys[v]), n, pitch=pitch, shape=hologram_shape)
            block, inside = cut_aperture(field, origin, n, row_offset=row_offset)
            out[i, u] = view(block, centre, n=n, pitch=pitch, wavelength=wavelength, zones=int(lens_zones),
                             energy=window_energy(n, inside, apodization), apodization=apodization,
                             amplitude=amplitude, edge_correction=edge_correction, padding=max(int(padding), 1),
                             batch=batch, workers=workers, kernels=axial, **geo)
    return out


def _zone_spectra(block, centre, *, n, pitch, wavelength, zones, resolution, focal_length_px, focus_distance,
                  apodization, batch, workers, bins=None, kernels=None):
    """|S|^2 summed over the sets, one (N, N) spectrum per zone lens (N = ``bins``, zero padding): (zones^2, N, N).

    ``kernels`` (zones^2, n, n): given lens x window kernels instead of :func:`mapping.zone_kernels`.
    """
    bins = n if bins is None else int(bins)
    if kernels is None:
        tc, sc = zone_centres(resolution[0], zones), zone_centres(resolution[1], zones)
        xt, yt = focus_points(np.repeat(tc, zones), np.tile(sc, zones), resolution=resolution,
                              focal_length_px=focal_length_px, focus_distance=focus_distance)
        kernels = zone_kernels(n, pitch=pitch, wavelength=wavelength, centre=centre, targets=list(zip(xt, yt)),
                               focus_distance=focus_distance, apodization=apodization)
    per = max(1, batch // max(block.shape[0], 1))
    out = np.empty((len(kernels), bins, bins), np.float32)
    for z in range(0, len(kernels), per):
        spec = scipy.fft.fft2(block[None] * kernels[z:z + per, None], s=(bins, bins), workers=workers,
                              overwrite_x=True)
        out[z:z + per] = (np.square(spec.real) + np.square(spec.imag)).sum(axis=1)
    return out


def _splat_view(block, centre, *, n, pitch, wavelength, zones, resolution, focal_length_px, focus_distance,
                energy, apodization, amplitude, edge_correction, padding, batch, workers, kernels=None):
    """One view by the energy-conserving splat of every bin onto the pixels (q > 1.5 bins per pixel)."""
    bins = n * padding
    t, s, dist = bin_pixels(n, pitch=pitch, wavelength=wavelength, centre=centre, resolution=resolution,
                            focal_length_px=focal_length_px, focus_distance=focus_distance, bins=bins)
    spectra = _zone_spectra(block, centre, n=n, pitch=pitch, wavelength=wavelength, zones=zones,
                            resolution=resolution, focal_length_px=focal_length_px, focus_distance=focus_distance,
                            apodization=apodization, batch=batch, workers=workers, bins=bins)
    if zones == 1:
        energies = spectra[0].astype(np.float64)
    else:
        energies = sum(np.take_along_axis(spectra, k[None], axis=0)[0] * wk
                       for k, wk in zone_weights(t, s, resolution, zones))
    if amplitude == "thesis":
        energies = energies * np.nan_to_num(dist) ** 2
    elif amplitude != "unit":
        raise ValueError(f"amplitude={amplitude!r} must be 'thesis' or 'unit'")
    widths = bin_widths(t, s)
    if edge_correction:
        t, s = fold(t, resolution[0], FOLD_REACH), fold(s, resolution[1], FOLD_REACH)
    return splat(energies, t, s, resolution, widths=widths) / (bins * bins * max(energy, 1e-30))


def _pull_view(block, centre, *, n, pitch, wavelength, zones, resolution, focal_length_px, focus_distance,
               energy, apodization, amplitude, edge_correction, padding, batch, workers, kernels=None):
    """One view by bilinear reads of the intensity at each pixel's direction (q <= 1.5 bins per pixel)."""
    h, w = resolution
    q = n * pitch / (wavelength * focal_length_px)
    alpha, beta, dist = pixel_directions(resolution, focal_length_px=focal_length_px,
                                         focus_distance=focus_distance, centre=centre, dtype=np.float32)
    mx, my = bin_coordinates(alpha, beta, n=n, pitch=pitch, wavelength=wavelength)
    dx, dy = _fraction(mx[h // 2, w // 2]), _fraction(my[h // 2, w // 2])
    block = block * (_ramp(n, dy)[:, None] * _ramp(n, dx)[None, :])
    spectra = _zone_spectra(block, centre, n=n, pitch=pitch, wavelength=wavelength, zones=zones,
                            resolution=resolution, focal_length_px=focal_length_px, focus_distance=focus_distance,
                            apodization=apodization, batch=batch, workers=workers, kernels=kernels)
    reads = np.stack([sample_intensity(spec, mx - dx, my - dy, bins_per_pixel=q) for spec in spectra])
    if zones > 1:
        tt, ss = np.meshgrid(np.arange(h, dtype=np.float64), np.arange(w, dtype=np.float64), indexing="ij")
        reads = sum(np.take_along_axis(reads, k[None], axis=0) * wk for k, wk in zone_weights(tt, ss, resolution, zones))
    gain = radiometric_gain(dist, n=n, pitch=pitch, wavelength=wavelength, focal_length_px=focal_length_px,
                            focus_distance=focus_distance, energy=energy, amplitude=amplitude)
    coverage = 1.0
    if edge_correction:
        coverage = edge_coverage(n, q, h, apodization)[:, None] * edge_coverage(n, q, w, apodization)[None, :]
    return reads[0] * (gain / coverage)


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
