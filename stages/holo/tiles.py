"""Hologram geometry derived from a light field: extent, pitch, wavelengths, tiles T_uv.

The hologram covers the camera grid: camera (v, u) at x_u = (u - uc) b, y_v = -(v - vc) b
owns the tile T_uv of size b x b centred on it (thesis Fig. 6.8a); tiles are widened by
``overlap * b / 2`` on each side and linearly blended (Fig. 6.8b), so the blending
weights of neighbouring tiles sum to one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Default colour wavelengths (m); the derived default keeps their ratios.
RGB_WAVELENGTHS = (633e-9, 532e-9, 450e-9)


@dataclass(frozen=True)
class HologramGeometry:
    """Where the hologram samples and tiles lie (all lengths in metres)."""

    grid: tuple          # (nv, nu)
    resolution: tuple    # (h, w) of a view
    baseline: float
    focal_length_px: float
    focus_distance: float
    pitch: float
    wavelengths: tuple
    shape: tuple         # (ny, nx)
    overlap: float
    sin_max: float       # largest direction sine any source sends into its tile

    def camera(self, v, u):
        """Position (x, y) of camera (v, u) on the plane z = 0."""
        nv, nu = self.grid
        return (u - (nu - 1) / 2) * self.baseline, -(v - (nv - 1) / 2) * self.baseline

    def coords(self, n, axis):
        """Coordinates (m) of samples 0..n-1 along ``axis`` (0 = y, 1 = x): (i - N/2) pitch."""
        return (np.arange(n) - self.shape[axis] / 2) * self.pitch

    def tile_range(self, index, axis):
        """Sample range [i0, i1) of tile ``index`` along ``axis`` including the overlap."""
        n_tiles = self.grid[axis]
        centre = (index - (n_tiles - 1) / 2) * self.baseline * (1 if axis == 1 else -1)
        half = self.baseline * (1 + self.overlap) / 2
        lo = (centre - half) / self.pitch + self.shape[axis] / 2
        hi = (centre + half) / self.pitch + self.shape[axis] / 2
        return max(0, math.ceil(lo - 1e-9)), min(self.shape[axis], math.floor(hi + 1e-9) + 1)

    def tile_position(self, index, axis, samples):
        """Position of samples along ``axis`` in units of b, tile ``index``'s camera at 0.

        Positive towards the next tile (increasing u along x, increasing v along -y).
        """
        n_tiles = self.grid[axis]
        x = (np.asarray(samples, np.float64) - self.shape[axis] / 2) * self.pitch
        return x / self.baseline * (1 if axis == 1 else -1) + (n_tiles - 1) / 2 - index

    def blend_weights(self, index, axis, samples):
        """Linear blending weight of tile ``index`` along ``axis`` at sample indices ``samples``.

        Trapezoids with ramps of width ``overlap * b`` centred on the tile borders; the
        outermost tiles keep weight 1 up to the hologram's edge. Weights of all tiles sum to 1.
        """
        n_tiles = self.grid[axis]
        pos = self.tile_position(index, axis, samples)
        ramp = max(self.overlap, 1e-6)  # overlap 0: a hard edge, shared 50/50 on a border sample
        w = np.clip((0.5 + ramp / 2 - np.abs(pos)) / ramp, 0.0, 1.0)
        if index == 0:
            w = np.where(pos < 0, 1.0, w)
        if index == n_tiles - 1:
            w = np.where(pos > 0, 1.0, w)
        return w.astype(np.float32)


def view_directions(geometry, v, u):
    """Tangent directions (tx, ty) of the pixel rays of view (v, u), shapes (h, w).

    Pixel (t, s) of view (v, u) looks along x/Z = (s - cx - f x_u / Z_f) / f,
    y/Z = -(t - cy + f y_v / Z_f) / f (sensor shifted so the focus plane has zero disparity).
    """
    h, w = geometry.resolution
    f = geometry.focal_length_px
    xu, yv = geometry.camera(v, u)
    s = np.arange(w)
    t = np.arange(h)
    tx = (s - (w - 1) / 2 - f * xu / geometry.focus_distance) / f
    ty = -(t - (h - 1) / 2 + f * yv / geometry.focus_distance) / f
    return np.broadcast_to(tx[None, :], (h, w)), np.broadcast_to(ty[:, None], (h, w))


def max_direction_sine(attrs, overlap, z_near):
    """Largest direction sine (per axis) of the light a source sends into its tile."""
    nv, nu = attrs["grid"]
    h, w = attrs["resolution"]
    f = float(attrs["focal_length_px"])
    b = float(attrs["baseline"])
    zf = float(attrs["focus_distance"])
    spread = b * (1 + overlap) / 2 / z_near
    tx = ((w - 1) / 2 + 0.5) / f + (nu - 1) / 2 * b / zf + spread
    ty = ((h - 1) / 2 + 0.5) / f + (nv - 1) / 2 * b / zf + spread
    t = max(tx, ty)
    return t / math.sqrt(1 + t * t)


def nearest_depth(attrs):
    """Nearest scene depth Z (m) implied by the light field's disparity range (HCI sign)."""
    f = float(attrs["focal_length_px"])
    b = float(attrs["baseline"])
    zf = float(attrs["focus_distance"])
    dmax = float(max(attrs.get("disparity_range", [0.0, 0.0])))
    inv = dmax / (f * b) + 1 / zf
    if inv <= 0:
        raise ValueError(f"disparity_range {attrs.get('disparity_range')}: the largest disparity {dmax} px "
                         "puts points at or behind infinity; check the light field's attrs")
    return 1 / inv


def derive_geometry(attrs, *, wavelengths=(), pitch=0.0, oversampling=2.0, overlap=0.25):
    """Hologram geometry for a light field (thesis Sect. 6.3.2 "Choice of wavelength", App. A).

    Parameters
    ----------
    attrs : dict
        Light-field node attrs (grid, resolution, baseline, focal_length_px,
        focus_distance, disparity_range).
    wavelengths : sequence of float
        Wavelengths (m); empty: derived so that a tile of width b resolves the
        pixel angle 1/f_px ``oversampling`` times over (lambda_max = b / (oversampling f_px)),
        three of them in the ratio 633 : 532 : 450 nm.
    pitch : float
        Hologram sample spacing (m); 0: the largest pitch that samples the shortest
        wavelength at the light field's field of view, rounded down to b / n.
    overlap : float in [0, 1]
        Tile overlap as a fraction of the tile size b.

    Raises
    ------
    ValueError
        If ``pitch`` undersamples: d > lambda_min / (2 sin theta_max) (thesis Sect. 3.5.1, App. A.4).

    Notes
    -----
    Appendix A.3: a hologram of extent a resolves the angle lambda / a, so a tile of width b
    matches a view's pixel angle 1 / f_px when lambda = b / f_px; ``oversampling`` > 1 shortens
    lambda to leave the render camera headroom (Airy radius below a pixel). Appendix A.4:
    the field of view needs d <= lambda / (2 sin theta_max). The thesis leaves the wavelength
    free for an intermediate hologram (Sect. 6.3.2); real RGB wavelengths would need sub-micron
    pitches (a 1 cm tile = 20 000 samples), hence the scaled default.
    """
    if not 0 <= overlap <= 1:
        raise ValueError(f"overlap: {overlap} must lie in [0, 1] (fraction of the tile size, Sect. 6.3.2)")
    b = float(attrs["baseline"])
    f = float(attrs["focal_length_px"])
    if wavelengths:
        wavelengths = tuple(float(x) for x in wavelengths)
        if min(wavelengths) <= 0:
            raise ValueError(f"wavelengths: {wavelengths} must all be > 0 m")
    else:
        if oversampling <= 0:
            raise ValueError(f"oversampling: {oversampling} must be > 0")
        lam = b / (oversampling * f)
        wavelengths = tuple(lam * x / RGB_WAVELENGTHS[0] for x in RGB_WAVELENGTHS)
    sin_max = max_direction_sine(attrs, overlap, nearest_depth(attrs))
    limit = min(wavelengths) / (2 * sin_max)
    if pitch:
        if pitch > limit * (1 + 1e-9):
            raise ValueError(
                f"pitch: {pitch:.4g} m undersamples the field: d must be <= lambda_min / (2 sin theta_max) "
                f"= {min(wavelengths):.4g} / (2 x {sin_max:.3f}) = {limit:.4g} m (thesis Sect. 3.5.1, App. A.4); "
                "lower the pitch or use longer wavelengths")
    else:
        pitch = b / math.ceil(b / limit)
    nv, nu = attrs["grid"]
    shape = (int(round(nv * b / pitch)), int(round(nu * b / pitch)))
    return HologramGeometry(tuple(attrs["grid"]), tuple(attrs["resolution"]), b, f,
                            float(attrs["focus_distance"]), float(pitch), wavelengths, shape,
                            float(overlap), sin_max)
