"""Directional bins -> view pixels (thesis Eq. 4.6), energy-conserving, with zone lenses (Eq. 6.7).

Bin (l, m) of an n-sample aperture's centred local spectrum is the plane wave of
direction cosines alpha = lambda (m - N/2) / (N p), beta = lambda (l - N/2) / (N p)
(N = n, or P n after zero padding; :mod:`stages.inverse_ops.stft`). Followed back
from the aperture centre C, that direction meets the focus plane Z = Z_f at one
point, a continuous pixel position (t, s) of the view (the inverse of Eq. 4.6 in
the team's sheared-frustum convention, :func:`bin_pixels`). A view is made by
sharing each bin's energy |S|^2 among the pixels its cell covers (:func:`splat`,
area weights): the weights of every bin add up to one, so every bin's energy is
counted exactly once and each pixel sums the energy of its own solid angle,
whatever the number of bins per pixel -- it varies over a wide field of view
(cos^3 of the tilt along it) and between wavelengths. Below about 4 bins per
pixel the split of a diffraction spot (3 bins wide) between pixels depends on
where it falls between bins, so the FFT is zero-padded (:func:`padding_for`).
Light that lands up to :data:`FOLD_REACH` px beyond the border is mirrored back in
(:func:`fold`).

One lens L = exp(-ikr) focused on the aperture's axis (Eq. 6.7) collimates the
axial focus-plane point only. A focus-plane point seen at angle theta off the axis
keeps a residual curvature (1 - cos^3 theta) / Z_f along theta (cos theta (1 - cos theta)
/ Z_f across), a defocus blur of up to 0.36 px RMS in the outer views of the
round-trip benchmark (9 x 9 views, f_px = 35.6, a = b). The view is therefore cut
into ``zones`` x ``zones`` rectangles of pixels, each transformed with a lens aimed
at its centre's focus-plane point (:func:`zone_kernels`), and every bin mixes the
zone spectra with the bilinear weights of the zone centres around its (t, s)
(:func:`zone_weights`; a hard cut shifts a defocused point's energy across the cut,
since each lens gives it a slightly different coma). :func:`zones_for` picks the
fewest zones whose residual blur stays below 0.1 px RMS (:func:`residual_blur`;
3 for the benchmark).
"""

from __future__ import annotations

import functools

import numpy as np

from stages.inverse_ops.stft import window
from stages.optics.splat import splat_samples

#: Largest RMS residual aberration blur (pixels) :func:`zones_for` accepts: added in quadrature to
#: the diffraction spot (RMS about 0.25 px at 4 bins per pixel) it widens it by under 10 %.
ABERRATION_TOLERANCE = 0.1

#: Most zones per axis :func:`zones_for` tries.
MAX_ZONES = 16

#: Fewest spectrum bins per pixel (along either axis, anywhere in a view) :func:`padding_for` accepts:
#: below it the area splat of a diffraction spot (about 3 bins wide) depends on where the spot falls
#: between bins (measured on a flat field at 2 bins per pixel: up to 7 % per pixel; at 4: 2 %).
MIN_BINS_PER_PIXEL = 4.0

#: How far (pixels) beyond a view's border :func:`fold` mirrors light back: the pixel splat's own
#: reach, which holds the diffraction spot (about 1.5 bins, under 0.4 px at >= 4 bins per pixel) and
#: the defocus of the benchmark scenes (|d| a / (2 b) px, 0.9 px at |d| = 1.8 and a = b).
FOLD_REACH = 1.0


def bin_directions(n, *, pitch, wavelength, bins=None):
    """Direction cosines of the centred bins of one axis of an n-sample aperture, float64 (bins,).

    ``bins`` N >= n (default n; more when the aperture is zero-padded before the FFT):
    lambda (i - N/2) / (N p).
    """
    bins = n if bins is None else int(bins)
    return wavelength * (np.arange(bins) - bins / 2) / (bins * pitch)


def bin_pixels(n, *, pitch, wavelength, centre, resolution, focal_length_px, focus_distance, look_at=None,
               bins=None):
    """Continuous pixel position of every bin of an aperture centred on ``centre`` (inverse of Eq. 4.6).

    Parameters
    ----------
    n : int
        Aperture samples per axis.
    pitch, wavelength : float
        Metres.
    centre : (float, float)
        (x, y) of the aperture centre C on the hologram plane, metres.
    resolution : (int, int)
        (h, w) of the view.
    focal_length_px, focus_distance : float
        f_px and Z_f (metres) of the light field.
    look_at : (float, float) or None
        Focus-plane point of the principal point; None: (0, 0) (every view looks at
        the same focus-plane points, the light-field convention).
    bins : int or None
        Bins N per axis of the (zero-padded) spectrum; None: n.

    Returns
    -------
    t, s : ndarray, shape (N, N), float64
        Pixel row and column whose centre the bin's direction points at: bin (l, m)
        carries light travelling along (alpha_m, beta_l, gamma) from the focus-plane
        point C - Z_f (alpha, beta) / gamma. NaN for evanescent bins.
    distance : ndarray, shape (n, n)
        |C - P| = Z_f / gamma, metres (NaN where evanescent).

    Notes
    -----
    With column s growing with +x and row t with -y (team brief) this inverts
    :func:`stages.inverse_ops.geometry.pixel_directions` exactly.
    """
    h, w = resolution
    x0, y0 = (0.0, 0.0) if look_at is None else look_at
    a = bin_directions(n, pitch=pitch, wavelength=wavelength, bins=bins)
    alpha, beta = a[None, :], a[:, None]
    g2 = 1.0 - alpha * alpha - beta * beta
    with np.errstate(invalid="ignore"):
        gamma = np.where(g2 > 0, np.sqrt(np.where(g2 > 0, g2, 1.0)), np.nan)
    x = centre[0] - focus_distance * alpha / gamma
    y = centre[1] - focus_distance * beta / gamma
    s = (w - 1) / 2 + focal_length_px * (x - x0) / focus_distance
    t = (h - 1) / 2 - focal_length_px * (y - y0) / focus_distance
    return t, s, focus_distance / gamma


def bin_widths(t, s):
    """Half-widths (ht, hs) in pixels of each bin's cell, from the local spacing of the bins' positions."""
    with np.errstate(invalid="ignore"):
        ht = 0.5 * np.abs(np.gradient(t, axis=0))
        hs = 0.5 * np.abs(np.gradient(s, axis=1))
    return ht, hs


def splat(energy, t, s, resolution, *, widths=None):
    """Splat per-bin energies onto pixels with weights that add up to one for every bin.

    Parameters
    ----------
    energy : ndarray, shape (n, n)
        Energy of each bin.
    t, s : ndarray, shape (n, n)
        Continuous pixel position of each bin (:func:`bin_pixels`); NaN bins are skipped.
    resolution : (int, int)
        (h, w).
    widths : (ndarray, ndarray) or None
        Half-widths (ht, hs) of the bins' cells in pixels (:func:`bin_widths`): each
        bin is a small rectangle and a pixel (the cell [t - 1/2, t + 1/2) x [s - 1/2, s + 1/2))
        gets the fraction of it that it covers (conservative area weighting: a uniform
        energy density gives every pixel its area in bins). None: bilinear weights.

    Returns
    -------
    ndarray, shape (h, w), float64
        A partition of unity: the total is the energy of the bins inside the image
        and the share of a bin that falls beyond the border is lost
        (:func:`stages.optics.splat.splat_samples`).
    """
    return splat_samples(energy, t, s, resolution, half_widths=widths)


def fold(p, pixels, reach=None):
    """Mirror continuous pixel positions up to ``reach`` px beyond the image's edges back inside.

    The edges are -1/2 and ``pixels`` - 1/2 (the outer sides of the outer pixels);
    p -> -1 - p below, 2 pixels - 1 - p above; positions farther out stay (and are
    dropped by :func:`splat`). ``reach`` None: :data:`FOLD_REACH`.

    Notes
    -----
    A hologram made by the forward mapping M (Sect. 6.3.2) holds sources only inside
    each view's field of view, so light found up to a blur radius beyond the border
    was spread there by the point-spread function (diffraction of the window,
    defocus of sources off the focus plane) of sources just inside it. Mirroring it
    back gives every border pixel the light of its own mirrored neighbourhood: for
    a uniform field and any symmetric point-spread function, whatever the depth,
    that is exactly the light an unbounded field would bring, so a flat light field
    comes back flat up to its border.
    """
    reach = FOLD_REACH if reach is None else reach
    lo, hi = -0.5, pixels - 0.5
    p = np.where((p < lo) & (p > lo - reach), 2 * lo - p, p)
    return np.where((p > hi) & (p < hi + reach), 2 * hi - p, p)


def zone_centres(pixels, zones):
    """Centres of ``zones`` equal ranges tiling the continuous pixel axis [-1/2, pixels - 1/2)."""
    return -0.5 + (np.arange(zones) + 0.5) * pixels / zones


def zone_index(t, s, resolution, zones):
    """Zone ky * zones + kx of each continuous pixel position (beyond the image: the nearest zone)."""
    h, w = resolution
    kt = np.clip(np.floor((np.nan_to_num(t) + 0.5) * zones / h), 0, zones - 1).astype(np.int64)
    ks = np.clip(np.floor((np.nan_to_num(s) + 0.5) * zones / w), 0, zones - 1).astype(np.int64)
    return kt * zones + ks


def zone_weights(t, s, resolution, zones):
    """Bilinear weights of the (up to) four nearest zone centres at continuous pixel positions.

    Returns a list of four (index, weight) pairs of arrays shaped like ``t``: zone
    ky * zones + kx and its weight; the weights add up to one everywhere (clamped to
    the outermost centres beyond them).
    """
    h, w = resolution
    out = []
    axes = []
    for p, pixels in ((t, h), (s, w)):
        u = np.clip((np.nan_to_num(p) + 0.5) * zones / pixels - 0.5, 0, zones - 1)
        k0 = np.minimum(np.floor(u).astype(np.int64), zones - 1)
        f = u - k0
        axes.append(((k0, 1 - f), (np.minimum(k0 + 1, zones - 1), f)))
    for kt, wt in axes[0]:
        for ks, ws in axes[1]:
            out.append((kt * zones + ks, wt * ws))
    return out


def focus_points(t, s, *, resolution, focal_length_px, focus_distance, look_at=None):
    """Focus-plane points (X, Y) of continuous pixel positions (the pixel -> scene half of Eq. 4.6)."""
    h, w = resolution
    x0, y0 = (0.0, 0.0) if look_at is None else look_at
    return (x0 + focus_distance * (np.asarray(s, np.float64) - (w - 1) / 2) / focal_length_px,
            y0 - focus_distance * (np.asarray(t, np.float64) - (h - 1) / 2) / focal_length_px)


def zone_kernels(n, *, pitch, wavelength, centre, targets, focus_distance, apodization="cosine"):
    """Window x zone lens x (-1)^(l+m) for each target, complex64 (len(targets), n, n).

    Parameters
    ----------
    targets : sequence of (X, Y)
        Focus-plane points (metres, on Z = Z_f) the zone lenses collimate.

    Notes
    -----
    For D = C - P (P the target, |D| = R, d = D / R) the wave from P reaches the
    aperture sample C + x with phase k |D + x| = k (R + d.x + Phi(x)). The kernel is
    exp(-ik Phi(x)): the lens of Eq. 6.7 with its axis on the line C -> P, minus its
    tilt, so P leaves as the plane wave of direction d -- the bin that
    :func:`bin_pixels` maps to P's pixel -- and nothing moves. For P on the axis
    this is exactly the thin lens of :func:`stages.inverse_ops.stft.aperture_kernel`.
    """
    k = 2 * np.pi / wavelength
    w = window(n, apodization)
    sign = 1.0 - 2.0 * (np.arange(n) % 2)
    w2d = ((w * sign)[:, None] * (w * sign)[None, :]).astype(np.float32)
    off = (np.arange(n) - n / 2) * pitch
    y, x = off[:, None], off[None, :]
    out = np.empty((len(targets), n, n), np.complex64)
    for i, (px, py) in enumerate(targets):
        dx, dy, dz = centre[0] - px, centre[1] - py, focus_distance
        r = np.sqrt(dx * dx + dy * dy + dz * dz)
        dot = x * dx + y * dy
        rx = np.sqrt((dx + x) ** 2 + (dy + y) ** 2 + dz * dz)
        # k (|D + x| - R - d.x) in float64 without cancellation; the result is a few radians -> float32
        phase = (k * ((2 * dot + x * x + y * y) / (rx + r) - dot / r)).astype(np.float32)
        np.multiply(w2d, np.cos(phase), out=out[i].real)
        np.multiply(w2d, -np.sin(phase), out=out[i].imag)
    return out


def _curvature_and_jacobian(alpha, beta, distance, focal_length_px):
    """Wavefront curvature Q = (I - d d^T) / R and d(s, t)/d(alpha, beta), both (..., 2, 2)."""
    d = np.stack([alpha, beta], -1)
    q = (np.eye(2) - d[..., :, None] * d[..., None, :]) / distance[..., None, None]
    g3 = (1 - alpha ** 2 - beta ** 2) ** 1.5
    f = focal_length_px
    jac = np.stack([np.stack([-f * (1 - beta ** 2) / g3, -f * alpha * beta / g3], -1),
                    np.stack([f * alpha * beta / g3, f * (1 - alpha ** 2) / g3], -1)], -2)
    return q, jac


def aperture_spread(apodization="cosine"):
    """RMS of the aperture coordinate under the window's intensity weight w^2, in units of the width a."""
    x = (np.arange(4096) - 2048 + 0.5) / 4096
    w2 = window(4096, apodization) ** 2
    return float(np.sqrt((w2 * x * x).sum() / w2.sum()))


def residual_blur(zones, *, aperture, resolution, focal_length_px, focus_distance, centres, look_at=None,
                  apodization="cosine"):
    """Largest RMS residual aberration blur (pixels) of in-focus points with ``zones`` x ``zones`` zone lenses.

    Parameters
    ----------
    aperture : float
        Aperture width a, metres (square aperture).
    centres : sequence of (x, y)
        Aperture centres (views) to check.
    apodization : {"cosine", "hann", "none"}
        The window that weighs the aperture.

    Notes
    -----
    A focus-plane point P seen through the lens aimed at a zone centre T keeps the
    residual curvature Q(P) - Q(T), Q = (I - d d^T) / R (second-order expansion of
    k |C + x - P|), so light from aperture offset x leaves along the direction
    cosines d + (Q(P) - Q(T)) x; mapped to pixels by the Jacobian J of Eq. 4.6 at P
    and weighed by the window's intensity, the spread along pixel axis i has the
    variance (sigma a)^2 sum_j (J (Q(P) - Q(T)))_ij^2, sigma = :func:`aperture_spread`.
    The pixel's energy mixes the zones around it with the weights of
    :func:`zone_weights`, and so do the variances. Returns the square root of the
    largest mixed variance over the pixels, both axes and ``centres``.
    """
    from stages.inverse_ops.geometry import pixel_directions

    h, w = resolution
    tt, ss = np.meshgrid(np.arange(h, dtype=np.float64), np.arange(w, dtype=np.float64), indexing="ij")
    tc, sc = zone_centres(h, zones), zone_centres(w, zones)
    scale = aperture * aperture_spread(apodization)
    worst = 0.0
    for cx, cy in centres:
        a, b, r = pixel_directions(resolution, focal_length_px=focal_length_px, focus_distance=focus_distance,
                                   centre=(cx, cy), look_at=look_at)
        q, jac = _curvature_and_jacobian(a, b, r, focal_length_px)
        var = np.zeros((h, w, 2))
        for k, wk in zone_weights(tt, ss, resolution, zones):
            xt, yt = focus_points(tc[k // zones], sc[k % zones], resolution=resolution,
                                  focal_length_px=focal_length_px, focus_distance=focus_distance, look_at=look_at)
            dx, dy = cx - xt, cy - yt
            rt = np.sqrt(dx * dx + dy * dy + focus_distance ** 2)
            qt, _ = _curvature_and_jacobian(dx / rt, dy / rt, rt, focal_length_px)
            m = np.einsum("...ij,...jk->...ik", jac, q - qt)
            var += wk[..., None] * (m * m).sum(-1)
        worst = max(worst, float(scale * np.sqrt(var.max())))
    return worst


def bins_per_pixel(n, *, pitch, wavelength, resolution, focal_length_px, focus_distance, centres, look_at=None):
    """Fewest spectrum bins per pixel along either axis over the pixels of the views at ``centres``.

    The bins are lambda / (n p) apart in direction cosines; a pixel spans the direction
    cosines between its neighbours' (Eq. 4.6), Z_f^2 / (f_px R^2) across the view's
    middle and less towards oblique borders (cos^3 along the tilt).
    """
    from stages.inverse_ops.geometry import pixel_directions

    scale = n * pitch / wavelength
    least = np.inf
    for cx, cy in centres:
        a, b, _ = pixel_directions(resolution, focal_length_px=focal_length_px, focus_distance=focus_distance,
                                   centre=(cx, cy), look_at=look_at)
        for step in (np.abs(np.diff(a, axis=1)), np.abs(np.diff(b, axis=0))):
            if step.size:
                least = min(least, float(step.min()) * scale)
    return least


def padding_for(n, *, pitch, wavelength, resolution, focal_length_px, focus_distance, centres, look_at=None,
                least=MIN_BINS_PER_PIXEL):
    """Zero-padding factor P (1, 2, ...) of the aperture's FFT so every pixel spans >= ``least`` bins."""
    q = bins_per_pixel(n, pitch=pitch, wavelength=wavelength, resolution=resolution, focal_length_px=focal_length_px,
                       focus_distance=focus_distance, centres=centres, look_at=look_at)
    return 1 if not np.isfinite(q) or q >= least else int(np.ceil(least / q))


def probe_centres(ys, xs):
    """The views :func:`zones_for` checks: first, middle and last of each axis (the most oblique and the axial)."""
    pick = lambda a: sorted({float(a[0]), float(a[len(a) // 2]), float(a[-1])})
    return [(x, y) for y in pick(ys) for x in pick(xs)]


@functools.lru_cache(maxsize=64)
def _zones_for(aperture, resolution, focal_length_px, focus_distance, centres, look_at, tolerance, apodization):
    for zones in range(1, MAX_ZONES + 1):
        if residual_blur(zones, aperture=aperture, resolution=resolution, focal_length_px=focal_length_px,
                         focus_distance=focus_distance, centres=centres, look_at=look_at,
                         apodization=apodization) <= tolerance:
            return zones
    return MAX_ZONES


def zones_for(*, aperture, resolution, focal_length_px, focus_distance, centres, look_at=None,
              tolerance=ABERRATION_TOLERANCE, apodization="cosine"):
    """Fewest zones per axis (1 .. MAX_ZONES) whose :func:`residual_blur` is at most ``tolerance`` px RMS."""
    return _zones_for(float(aperture), tuple(int(x) for x in resolution), float(focal_length_px),
                      float(focus_distance), tuple((float(x), float(y)) for x, y in centres),
                      None if look_at is None else tuple(look_at), float(tolerance), apodization)
