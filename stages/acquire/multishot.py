"""Multi-shot flash adjustment (Sect. 7.5): colour-guided depth upsampling and flash tone mapping.

A flash/no-flash pilot pair from the colour camera (same exposure; the
pilot flash at full power through a uniform mask) refines the depth at the
colour camera's resolution (joint bilateral upsampling, Eq. 7.12–7.13) and
tells how much flash each pixel can take before it saturates (flash tone
mapping, Eq. 7.14–7.19). The final mask is the single-shot compensation of
the refined depth, dimmed where the tone mapping asks for less light.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numba
import numpy as np

from stages.acquire.flash import check_compensation_range, compensation_mask, shallow_edge_diffusion
from stages.acquire.reproject import backproject, project, reproject_depth, scaled_intrinsics, transform
from stages.acquire.tof_filter import filter_tof


def joint_bilateral_upsample(depth, image, *, n: int, size: int = 5, sigma_s: float | None = None,
                             sigma_c: float = 0.1) -> np.ndarray:
    """Refine a trivially upsampled depth map with the colour image, Eq. 7.12–7.13.

    Parameters
    ----------
    depth : ndarray, shape (H, W)
        D~: the low-resolution depth reprojected into the colour camera's view
        (m); ``inf`` or NaN where there is none (zero weight).
    image : ndarray, shape (H, W, 3) or (H, W)
        I~: the colour image, values in [0, 1].
    n : int
        Stride: the ratio of the colour camera's to the depth camera's width in
        pixels; the kernel is evaluated on every n-th pixel, on the fixed grid
        p = (n - 1) // 2 + n i (where the depth samples land in a paraxial setup).
    size : int
        Odd number of taps along each axis, centred on the grid point nearest to m.
    sigma_s : float, optional
        Spatial Gaussian g~ in colour pixels; default n (size - 1) / 4.
    sigma_c : float
        Colour Gaussian h~_c on the Euclidean colour distance.

    Returns
    -------
    ndarray, float32, shape (H, W)
        Sum over p in the strided support of D~_p g~(|m - p|) h~_c(|I~_m - I~_p|) / k_c;
        ``inf`` where no tap has depth. A constant depth is returned unchanged.

    Notes
    -----
    Thesis Eq. 7.12–7.13, Sect. 7.5.1, after [KCLU07] (doi:10.1145/1276377.1276497).
    Taps on a grid fixed in the image (not at offsets n j from m) read the
    depth where the low-resolution samples are, away from the interpolated
    band a mesh reprojection leaves between them at an edge; with taps at
    m + n j the centre tap would keep that band's wrong depth.
    """
    d = np.asarray(depth, np.float32)
    im = np.asarray(image, np.float32)
    im = im[..., None] if im.ndim == 2 else im
    if d.ndim != 2 or im.shape[:2] != d.shape:
        raise ValueError(f"depth {d.shape} and image {im.shape} must have the same (H, W)")
    if int(n) != n or n < 1:
        raise ValueError(f"n = {n!r} must be a positive integer (colour / depth width ratio)")
    if int(size) != size or size < 1 or size % 2 == 0:
        raise ValueError(f"size = {size!r} must be an odd positive integer")
    n, r = int(n), int(size) // 2
    sigma_s = n * (size - 1) / 4 if sigma_s is None else sigma_s
    o = (n - 1) // 2  # the strided grid p = o + n i of Eq. 7.12
    out = np.empty(d.shape, np.float32)
    _jbu(np.ascontiguousarray(d), np.ascontiguousarray(im), out, n, r, o, np.float32(sigma_s), np.float32(sigma_c))
    return out


# fastmath without "nnan"/"ninf": inf marks pixels without depth
@numba.njit(cache=True, nogil=True, fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
def _jbu(d, im, out, n, r, o, sigma_s, sigma_c):
    h, w = d.shape
    nc = im.shape[2]
    gh, gw = (h - o + n - 1) // n, (w - o + n - 1) // n
    ic = np.float32(-0.5) / (sigma_c * sigma_c)
    isp = np.float32(-0.5) / (sigma_s * sigma_s)
    for y in range(h):
        cy = int(np.floor((y - o) / n + 0.5))
        for x in range(w):
            cx = int(np.floor((x - o) / n + 0.5))
            num, den = np.float32(0.0), np.float32(0.0)
            for iy in range(max(cy - r, 0), min(cy + r, gh - 1) + 1):
                py = o + n * iy
                for ix in range(max(cx - r, 0), min(cx + r, gw - 1) + 1):
                    px = o + n * ix
                    v = d[py, px]
                    if not np.isfinite(v):
                        continue
                    dc = np.float32(0.0)
                    for c in range(nc):
                        t = im[y, x, c] - im[py, px, c]
                        dc += t * t
                    ds = np.float32((py - y) ** 2 + (px - x) ** 2)
                    wgt = np.exp(dc * ic + ds * isp)
                    num += wgt * v
                    den += wgt
            out[y, x] = num / den if den > 0 else np.inf


def camera_response(images, exposure_times, *, samples: int = 70, smoothness: float = 10.0) -> np.ndarray:
    """Log inverse response g_r(z) = ln(E dt) of the colour camera from an exposure series, Eq. 7.14.

    Parameters
    ----------
    images : sequence of ndarray (H, W, 3)
        The same static scene at different exposure times, 8-bit values
        (uint8, or floats in [0, 1] scaled by 255).
    exposure_times : sequence of float
        Exposure times (s).
    samples, smoothness : see ``cv2.createCalibrateDebevec``.

    Returns
    -------
    ndarray, float64, shape (256, 3)
        g_r per channel, normalised to g_r(255) = 0: exp(g_r(z)) is the exposure
        relative to the one that saturates the sensor.

    Notes
    -----
    Debevec and Malik [DM97] (doi:10.1145/258734.258884) via OpenCV; g is
    determined up to an additive constant, fixed here by the normalisation.
    """
    imgs = [_levels(im) for im in images]
    times = np.asarray(exposure_times, np.float32)
    if len(imgs) != len(times) or len(imgs) < 2:
        raise ValueError(f"need >= 2 images with one exposure time each, got {len(imgs)} and {len(times)}")
    if np.any(times <= 0):
        raise ValueError(f"exposure_times = {times.tolist()} must all be > 0 (seconds)")
    resp = cv2.createCalibrateDebevec(samples, smoothness, False).process(imgs, times)
    g = np.log(np.maximum(resp.reshape(256, -1).astype(np.float64), 1e-12))
    return g - g[255]


def flash_increment(no_flash, flash, g) -> np.ndarray:
    """Exposure added by the flash per pixel and channel, Eq. 7.18: exp(g_r(I')) - exp(g_r(I)), (H, W, 3)."""
    z0, z1 = _levels(no_flash), _levels(flash)
    if z0.shape != z1.shape:
        raise ValueError(f"no-flash {z0.shape} and flash {z1.shape} pilots must have the same shape")
    e = np.exp(np.asarray(g, np.float64))
    ch = np.arange(z0.shape[2])
    return e[z1, ch] - e[z0, ch]


@dataclass
class ToneMap:
    """Result of :func:`flash_tone_mapping`: the curve factor k and the flash scaling per colour pixel."""

    k: float            #: g_n = k g_r (Eq. 7.19), in (0, 1]
    scale: np.ndarray   #: s_xy in [0, 1] (H, W): fraction of full flash power per pixel
    target: np.ndarray  #: exposure exp(g_n(z)) aimed at, (H, W, 3), relative to saturation


def flash_tone_mapping(no_flash, flash, g, *, reach: float = 0.01) -> ToneMap:
    """Flash tone mapping ("physical dodging and burning"), Eq. 7.15–7.19.

    Parameters
    ----------
    no_flash, flash : ndarray, shape (H, W, 3)
        Pilot images (8-bit levels), the flash one at full flash power.
    g : ndarray, shape (256, 3)
        Log inverse response, g(255) = 0 (:func:`camera_response`).
    reach : float
        Pixels whose full-flash increment is below ``reach`` times the largest
        are out of the flash's reach; they do not bound k and get s = 1.

    Returns
    -------
    ToneMap
        With X = exp(g_r(z)) the no-flash exposure and DF the full-flash
        increment (Eq. 7.18): g_l(z) = ln(X + min DF over pixels at level z)
        (Eq. 7.16–7.17), k = max_z g_l(z) / g_r(z) over unsaturated levels, the
        target exposure X^k = exp(k g_r(z)) and s = clip((X^k - X) / DF, 0, 1),
        the smallest over the channels. Then X + s DF <= X^k <= 1: no pixel is
        pushed into saturation, dark pixels gain the most.

    Notes
    -----
    Thesis Eq. 7.14–7.19, Sect. 7.5.2. We normalise g_r(255) = 0, so log
    exposures are <= 0 and g_n = k g_r with k <= 1 keeps saturation fixed and
    lifts the dark levels. The new curve must stay between g_r and the
    reachable g_l at every level, k g_r(z) <= g_l(z), hence k >= g_l / g_r
    for all z: the thesis's "min(g_l / g_r)" is this bound for log exposures
    of the opposite sign; we take the max of the ratio under our sign. The
    thesis then writes DF_imax = g_n - g_r, a difference of logs; we use the
    exposure difference exp(g_n) - exp(g_r), which is what the flash adds.
    Projector pixels are assumed to add light to their own camera pixels only
    (direct light, as in the thesis).
    """
    z0 = _levels(no_flash)
    g = np.asarray(g, np.float64)
    df = np.maximum(flash_increment(no_flash, flash, g), 0.0)
    x0 = np.exp(g)[z0, np.arange(z0.shape[2])]
    reached = df > reach * df.max() if df.max() > 0 else np.zeros(df.shape, bool)
    ratios = []
    for c in range(z0.shape[2]):
        lv, dfc = z0[..., c][reached[..., c]], df[..., c][reached[..., c]]
        dmin = np.full(256, np.inf)
        np.minimum.at(dmin, lv, dfc)
        z = np.nonzero(np.isfinite(dmin) & (g[:, c] < 0))[0]
        if z.size:
            gl = np.log(np.minimum(np.exp(g[z, c]) + dmin[z], 1.0))
            ratios.append(float(np.max(gl / g[z, c])))
    k = float(np.clip(max(ratios), 1e-6, 1.0)) if ratios else 1.0
    target = np.where(x0 > 0, x0**k, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(reached, np.clip((target - x0) / df, 0.0, 1.0), 1.0)
    return ToneMap(k, s.min(-1).astype(np.float32), target.astype(np.float32))


def color_to_flash(values, flash_depth, calib, *, out_shape=None) -> np.ndarray:
    """Carry a colour-camera image (H_c, W_c) into the flash view through the flash-view depth.

    Each flash pixel's surface point (from ``flash_depth``, m along the flash
    axis) is projected into the colour camera and ``values`` sampled there
    bilinearly; pixels without depth or outside the colour view get 1.
    Visibility from the colour camera is not checked.
    """
    K, shape = scaled_intrinsics(calib["flash"], out_shape if out_shape is not None else flash_depth.shape)
    z = np.where(np.isfinite(flash_depth), flash_depth, np.nan).astype(np.float32)
    R, t = calib.relative("flash", "color")
    col = calib["color"]
    u, v, _ = project(transform(backproject(z, K, calib["flash"].dist), R, t), col.K, col.dist)
    u = np.nan_to_num(u, nan=-1e6).astype(np.float32)
    v = np.nan_to_num(v, nan=-1e6).astype(np.float32)
    return cv2.remap(np.asarray(values, np.float32), u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=1.0)


@dataclass
class MultiShotResult:
    """What :func:`multi_shot_mask` returns (float32 arrays, metres)."""

    mask: np.ndarray           #: LCD transmission (H, W) in [0, 1]
    flash_depth: np.ndarray    #: refined depth in the flash view after edge diffusion
    color_depth: np.ndarray    #: depth in the colour view after joint bilateral upsampling
    filtered_depth: np.ndarray #: ToF depth after median + JATF
    tone: ToneMap | None       #: tone mapping (None without a response curve)
    d_cmax: float
    d_sub: float
    timings: dict = field(default_factory=dict)


def multi_shot_mask(tof_depth, tof_amplitude, no_flash, flash, calib, *, d_off: float, i_sub: float,
                    response=None, d_sub: float | None = None, i_max: float = 255.0, out_shape=None,
                    filter_params=None, upsample_params=None, diffusion_params=None,
                    min_amplitude: float = 10.0) -> MultiShotResult:
    """The multi-shot chain of Sect. 7.5, from a ToF frame and a pilot pair to the flash mask.

    Parameters
    ----------
    tof_depth, tof_amplitude : ndarray (h, w)
        ToF frame (m, electrons).
    no_flash, flash : ndarray (H_c, W_c, 3)
        Pilot images of the colour camera (values in [0, 1] or uint8), same
        exposure, the flash one at full power through a uniform mask.
    calib : Calibration
    d_off, i_sub, d_sub, i_max : see :func:`stages.acquire.flash.single_shot_mask`.
    response : ndarray (256, 3), optional
        g_r from :func:`camera_response`; without it no tone mapping is applied.
    upsample_params : dict, optional
        Keyword arguments of :func:`joint_bilateral_upsample` (``n`` defaults to
        the colour / ToF width ratio).

    Returns
    -------
    MultiShotResult
        mask = min(depth compensation of the refined depth, tone-mapping scale).
    """
    timings = {}
    t0 = time.perf_counter()
    filtered = filter_tof(tof_depth, tof_amplitude, **(filter_params or {}))
    meshed = np.where(np.asarray(tof_amplitude) >= min_amplitude, filtered, np.nan)
    guide = _levels(flash).astype(np.float32) / 255.0
    shape_c = guide.shape[:2]
    if shape_c != calib["color"].resolution:
        raise ValueError(f"pilot images {shape_c} must have the colour camera's calibrated resolution "
                         f"{calib['color'].resolution}")
    coarse = reproject_depth(meshed, calib, source="tof", target="color", out_shape=shape_c)
    up = dict(upsample_params or {})
    up.setdefault("n", max(1, int(round(shape_c[1] / np.asarray(tof_depth).shape[1]))))
    color_depth = joint_bilateral_upsample(coarse, guide, **up)
    t1 = time.perf_counter()
    timings["depth"] = t1 - t0
    K, shape = scaled_intrinsics(calib["flash"], out_shape)
    z = reproject_depth(np.where(np.isfinite(color_depth), color_depth, np.nan), calib, source="color",
                        target="flash", out_shape=shape)
    z = shallow_edge_diffusion(z, **(diffusion_params or {}))
    if d_sub is None:
        fin = z[np.isfinite(z)]
        d_sub = float(np.median(fin)) if fin.size else 1.0
    mask, dist = compensation_mask(z, K, d_off=d_off, d_sub=d_sub, i_sub=i_sub, i_max=i_max,
                                   dist=calib["flash"].dist)
    d_cmax = check_compensation_range(dist, d_off=d_off, d_sub=d_sub, i_sub=i_sub, i_max=i_max)
    t2 = time.perf_counter()
    timings["mask"] = t2 - t1
    tone = None
    if response is not None:
        tone = flash_tone_mapping(no_flash, flash, response)
        mask = np.minimum(mask, color_to_flash(tone.scale, z, calib, out_shape=shape))
    timings["tone_mapping"] = time.perf_counter() - t2
    timings["total"] = time.perf_counter() - t0
    return MultiShotResult(mask.astype(np.float32), z, color_depth, filtered, tone, d_cmax, float(d_sub), timings)


def _levels(image) -> np.ndarray:
    im = np.asarray(image)
    if im.ndim == 2:
        im = im[..., None]
    if im.dtype == np.uint8:
        return im
    if np.issubdtype(im.dtype, np.integer) or im.min() < 0 or im.max() > 1:
        raise ValueError(f"pilot images must be uint8 or floats in [0, 1], got {im.dtype} in "
                         f"[{im.min()}, {im.max()}]")
    return np.clip(np.rint(im * 255), 0, 255).astype(np.uint8)
