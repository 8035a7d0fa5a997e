"""Single-shot flash adjustment (Sect. 7.4): from a ToF frame to the flash unit's LCD mask.

Steps (Fig. 7.2): low-amplitude median and joint adaptive trilateral filter
(:mod:`stages.acquire.tof_filter`), mesh reprojection into the flash view
(:mod:`stages.acquire.reproject`), conservative shallow edge diffusion
(Eq. 7.8, :mod:`stages.acquire.edge_diffusion`), depth compensation and attenuation (Eq. 7.9–7.11), artistic
colour or image filters. The mask is the LCD's transmission in [0, 1]: the
flash unit projects ``mask * I_max`` where ``I_max`` is its full power.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import cv2
import numba
import numpy as np

from stages.acquire.edge_diffusion import shallow_edge_diffusion  # noqa: F401  (part of this API)
from stages.acquire.reproject import ray_lengths, reproject_depth, scaled_intrinsics
from stages.acquire.tof_filter import filter_tof


class CompensationRangeWarning(UserWarning):
    """Part of the scene lies beyond d_cmax: the flash cannot reach the virtual source's brightness there."""


def depth_compensation(distance, *, d_off: float, d_sub: float, i_sub: float) -> np.ndarray:
    """Flash intensity that makes the scene look lit from a virtual source at ``d_off``, Eq. 7.9.

    Parameters
    ----------
    distance : array_like
        Distance d of each surface point from the flash (m).
    d_off : float
        Position of the virtual light source on the optical axis (m); negative
        is behind the photographer (the flash sits at 0). Must be <= 0.
    d_sub : float
        Distance of the subject (the camera's focus distance, m), > 0.
    i_sub : float
        Flash intensity wanted at the subject, in LCD units (0–255 in the thesis).

    Returns
    -------
    ndarray
        f_c(d) = I_sub (d_sub - d_off)^2 d^2 / ((d - d_off)^2 d_sub^2). The
        irradiance f_c(d) / d^2 then falls off as 1 / (d - d_off)^2 — a point
        source |d_off| behind the flash — and equals I_sub / d_sub^2 at d_sub.
        For d -> inf, f_c -> I_sub (d_sub - d_off)^2 / d_sub^2.

    Notes
    -----
    Thesis Eq. 7.9, Sect. 7.4.3. The virtual source is taken at distance
    d - d_off from every point, which is exact on the optical axis; off the
    axis by an angle theta the true distance is sqrt(d^2 + d_off^2 - 2 d d_off
    cos theta), i.e. the thesis's form puts the source on a sphere about the
    flash rather than at a point (1.3 % in distance at 20 deg, d = 1 m, d_off = -2 m).
    """
    _check_virtual_source(d_off, d_sub, i_sub)
    d = np.asarray(distance, dtype=np.float32)
    scale = np.float32(i_sub * (d_sub - d_off) ** 2 / d_sub**2)
    with np.errstate(invalid="ignore", over="ignore"):
        q = d / (d - np.float32(d_off))
    return np.where(np.isinf(d), scale, scale * q * q)


def attenuation(f_c, *, i_max: float = 255.0) -> np.ndarray:
    """Attenuation of the LCD, Eq. 7.10: I_max - f_c where f_c < I_max, else 0."""
    f_c = np.asarray(f_c)
    return np.where(f_c < i_max, i_max - f_c, 0.0).astype(np.float32)


def max_compensation_depth(*, d_off: float, d_sub: float, i_sub: float, i_max: float = 255.0) -> float:
    """d_cmax of Eq. 7.11: the distance beyond which f_c exceeds the flash's full power I_max.

    Returns
    -------
    float
        The root d > 0 of f_c(d) = I_max,
        ``sqrt(I_max) d_sub |d_off| / (sqrt(I_sub) (d_sub - d_off) - sqrt(I_max) d_sub)``,
        or ``inf`` when f_c stays below I_max at every distance.

    Notes
    -----
    Thesis Eq. 7.11. f_c(d) = I_max is a quadratic in d,
    (a - b) d^2 + 2 b d_off d - b d_off^2 = 0 with a = I_sub (d_sub - d_off)^2,
    b = I_max d_sub^2; its roots are d = (-b d_off +- |d_off| sqrt(a b)) / (a - b),
    and for d_off <= 0 the one with + is positive (it exists when a > b). The
    printed Eq. 7.11 has the same denominator a - b, but its numerator
    "-I_max d_sub - sqrt(I_max I_sub (d_sub - d_off)^2 d_off d_sub)" is not
    dimensionally consistent (terms in I m and I m^2) and takes the square
    root of a negative number for d_off < 0. With the lost factors restored
    it reads -b d_off - |d_off| sqrt(a b), the negative root (-0.87 m for
    d_off = -2 m, d_sub = 1.5 m, I_sub = 80, I_max = 255, where the + root
    gives 6.52 m). We use the physical root, checked by f_c(d_cmax) = I_max.
    """
    _check_virtual_source(d_off, d_sub, i_sub)
    if not i_max > 0:
        raise ValueError(f"i_max = {i_max!r} must be > 0 (the flash's full power in LCD units)")
    den = np.sqrt(i_sub) * (d_sub - d_off) - np.sqrt(i_max) * d_sub
    if den <= 0:
        return float("inf")
    return float(np.sqrt(i_max) * d_sub * -d_off / den)


def check_compensation_range(distance, *, d_off, d_sub, i_sub, i_max=255.0) -> float:
    """Warn (:class:`CompensationRangeWarning`) when scene points lie beyond d_cmax; return d_cmax.

    The warning gives d_cmax, the scene's farthest distance, the share of
    pixels beyond, and the largest I_sub (or the d_off) that would reach it.
    """
    d_cmax = max_compensation_depth(d_off=d_off, d_sub=d_sub, i_sub=i_sub, i_max=i_max)
    d = np.asarray(distance)
    far = float(np.max(d, where=np.isfinite(d), initial=-np.inf))
    if far <= d_cmax:
        return d_cmax
    d = d[np.isfinite(d)]
    i_ok = i_max * d_sub**2 * (far - d_off) ** 2 / ((d_sub - d_off) ** 2 * far**2)
    si, sm = np.sqrt(i_sub), np.sqrt(i_max)
    den = sm * d_sub - si * far
    off = d_sub * far * (sm - si) / den if den != 0 else float("-inf")
    hint = f" or move the virtual source closer (d_off >= {off:.2f} m)" if den > 0 and off <= 0 else ""
    warnings.warn(CompensationRangeWarning(
        f"{100 * np.mean(d > d_cmax):.1f} % of the scene lies beyond d_cmax = {d_cmax:.2f} m (farthest "
        f"{far:.2f} m; d_off = {d_off:.2f} m, d_sub = {d_sub:.2f} m, I_sub = {i_sub:g}, I_max = {i_max:g}): "
        f"it falls off as 1/d^2 there and will be underexposed; lower I_sub to {i_ok:.0f}{hint}"), stacklevel=2)
    return d_cmax


def color_filter(mask, color) -> np.ndarray:
    """Colour the flash: an RGB mask (H, W, 3) = mask * color, color in [0, 1]^3 (e.g. warm candle light)."""
    c = np.asarray(color, np.float32).reshape(-1)
    if c.shape != (3,) or np.any(c < 0) or np.any(c > 1):
        raise ValueError(f"color = {color!r} must be three values in [0, 1] (linear RGB transmission)")
    return np.asarray(mask, np.float32)[..., None] * c


def image_filter(mask, image) -> np.ndarray:
    """Project an image through the mask: (H, W, 3) = mask * image resized to the mask (Sect. 7.4.3, Fig. 7.7d)."""
    im = np.asarray(image, np.float32)
    if im.ndim == 2:
        im = np.repeat(im[..., None], 3, -1)
    if im.ndim != 3 or im.shape[2] != 3 or im.min() < 0 or im.max() > 1:
        raise ValueError(f"image must be (h, w) or (h, w, 3) linear values in [0, 1], got shape {im.shape}")
    m = np.asarray(mask, np.float32)
    im = cv2.resize(im, (m.shape[1], m.shape[0]), interpolation=cv2.INTER_AREA)
    return m[..., None] * im


def compensation_mask(flash_depth, K, *, d_off, d_sub, i_sub, i_max=255.0, dist=None):
    """LCD transmission min(f_c, I_max) / I_max from the flash-view depth (Eq. 7.9–7.10).

    ``flash_depth`` is along the flash's optical axis (m, inf = nothing there);
    the distance d of Eq. 7.9 is the Euclidean distance from the flash centre,
    z |(x/z, y/z, 1)|. Pixels without depth get I_sub / I_max (a plain flash
    set for the subject). Returns (mask float32 (H, W), distance (H, W)).
    """
    mask, d, _ = _compensation(flash_depth, K, d_off=d_off, d_sub=d_sub, i_sub=i_sub, i_max=i_max, dist=dist)
    return mask, d


def _compensation(flash_depth, K, *, d_off, d_sub, i_sub, i_max, dist, want_distance=True):
    """:func:`compensation_mask` in one pass, also returning the largest finite distance.

    With ``want_distance=False`` the distance map is not written (None is
    returned for it): the chain needs it only for the d_cmax warning.
    """
    _check_virtual_source(d_off, d_sub, i_sub)
    z = np.ascontiguousarray(flash_depth, np.float32)
    mask = np.empty(z.shape, np.float32)
    d = np.empty(z.shape if want_distance else (0, 0), np.float32)
    far = _mask(z, ray_lengths(K, dist, z.shape), mask, d, np.float32(d_off),
                np.float32(i_sub * (d_sub - d_off) ** 2 / d_sub**2 / i_max), np.float32(min(i_sub / i_max, 1.0)))
    return mask, (d if want_distance else None), float(far)


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"nsz", "contract"})
def _mask(z, lengths, out, dist, d_off, scale, fallback):
    # min(f_c(d), I_max) / I_max of Eq. 7.9-7.10 (the formula of depth_compensation), d = z |ray|;
    # returns the largest finite d. Branch-free so that it vectorises: a non-finite d gets the
    # fallback through a select, and feeds q a harmless 1 instead of inf.
    n = z.size
    zf, lf, of, df = z.ravel(), lengths.ravel(), out.ravel(), dist.ravel()
    if df.size:
        for i in range(n):
            df[i] = zf[i] * lf[i]
    far = np.float32(-np.inf)
    for i in range(n):
        v = zf[i] * lf[i]
        fin = v - v == np.float32(0.0)
        w = v if fin else np.float32(1.0)
        q = w / (w - d_off)
        of[i] = min(scale * q * q, np.float32(1.0)) if fin else fallback
        far = max(far, w if fin else np.float32(-np.inf))
    return far


@dataclass
class SingleShotResult:
    """What :func:`single_shot_mask` returns (arrays float32; lengths in metres)."""

    mask: np.ndarray            #: LCD transmission (H, W), or (H, W, 3) with a colour/image filter
    flash_depth: np.ndarray     #: depth along the flash axis after edge diffusion (H, W), inf = none
    filtered_depth: np.ndarray  #: ToF depth after median + JATF (h, w)
    d_cmax: float               #: Eq. 7.11 (inf when unlimited)
    d_sub: float                #: the subject distance used
    timings: dict = field(default_factory=dict)  #: seconds per step


def single_shot_mask(tof_depth, tof_amplitude, calib, *, d_off: float, i_sub: float, out_shape=None,
                     d_sub: float | None = None, i_max: float = 255.0, filter_params: dict | None = None,
                     diffusion_params: dict | None = None, min_amplitude: float = 10.0, color=None,
                     image=None) -> SingleShotResult:
    """The single-shot chain of Sect. 7.4, from one ToF frame to the flash mask.

    Parameters
    ----------
    tof_depth, tof_amplitude : ndarray, shape (h, w)
        The ToF frame (m, electrons).
    calib : Calibration
        Device calibration (:mod:`stages.acquire.calibration`).
    d_off, i_sub, i_max : see :func:`depth_compensation`, :func:`max_compensation_depth`.
    out_shape : (H, W), optional
        Mask size; defaults to the flash's resolution (1024 x 768 → (768, 1024)).
    d_sub : float, optional
        Subject distance (m); default the median depth in the flash view.
    filter_params, diffusion_params : dict, optional
        Keyword arguments of :func:`stages.acquire.tof_filter.filter_tof` and
        :func:`shallow_edge_diffusion` (``{"max_shift": 0}`` leaves the edges in place).
    min_amplitude : float
        ToF pixels with a lower amplitude (electrons) are treated as no return
        and left out of the mesh (their flash pixels get the plain-flash value
        I_sub / I_max). Our addition: at 10 electrons the depth noise of
        Eq. 7.1 is 0.38 m at 20 MHz, and most such pixels are outliers.
    color : (3,), optional
        Colour filter (:func:`color_filter`).
    image : ndarray, optional
        Image filter (:func:`image_filter`); applied after ``color``.

    Returns
    -------
    SingleShotResult
        Warns :class:`CompensationRangeWarning` when the scene lies beyond d_cmax.
    """
    timings = {}
    t0 = time.perf_counter()
    filtered = filter_tof(tof_depth, tof_amplitude, **(filter_params or {}))
    t1 = time.perf_counter()
    timings["filter"] = t1 - t0
    K, shape = scaled_intrinsics(calib["flash"], out_shape)
    meshed = np.where(np.asarray(tof_amplitude) >= min_amplitude, filtered, np.nan)
    z = reproject_depth(meshed, calib, source="tof", target="flash", out_shape=shape)
    t2 = time.perf_counter()
    timings["reproject"] = t2 - t1
    z = shallow_edge_diffusion(z, **(diffusion_params or {}), out=z)  # z is ours: in place
    t3 = time.perf_counter()
    timings["edge_diffusion"] = t3 - t2
    if d_sub is None:
        fin = z[np.isfinite(z)]
        d_sub = float(np.median(fin)) if fin.size else 1.0
    mask, _, far = _compensation(z, K, d_off=d_off, d_sub=d_sub, i_sub=i_sub, i_max=i_max,
                                 dist=calib["flash"].dist, want_distance=False)
    d_cmax = max_compensation_depth(d_off=d_off, d_sub=d_sub, i_sub=i_sub, i_max=i_max)
    if far > d_cmax:
        dist = z * ray_lengths(K, calib["flash"].dist, z.shape)
        check_compensation_range(dist, d_off=d_off, d_sub=d_sub, i_sub=i_sub, i_max=i_max)
    if color is not None:
        mask = color_filter(mask, color)
    if image is not None:
        rgb = image_filter(np.ones(mask.shape[:2], np.float32), image)
        mask = (mask if mask.ndim == 3 else mask[..., None]) * rgb
    timings["mask"] = time.perf_counter() - t3
    timings["total"] = time.perf_counter() - t0
    return SingleShotResult(mask, z, filtered, d_cmax, float(d_sub), timings)


def _check_virtual_source(d_off, d_sub, i_sub):
    if not np.isfinite(d_off) or d_off > 0:
        raise ValueError(f"d_off = {d_off!r} m must be <= 0: the virtual light source sits behind the "
                         "photographer (negative) or at the flash (0)")
    if not np.isfinite(d_sub) or d_sub <= 0:
        raise ValueError(f"d_sub = {d_sub!r} m must be > 0 (the subject's distance, e.g. the focus distance)")
    if not np.isfinite(i_sub) or i_sub < 0:
        raise ValueError(f"i_sub = {i_sub!r} must be >= 0 (flash intensity at the subject, LCD units 0-255)")
