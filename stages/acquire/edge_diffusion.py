"""Conservative shallow edge diffusion (Sect. 7.4.2, Eq. 7.8) of the flash-view depth.

Depth edges reprojected from the low-resolution ToF camera are misaligned
by up to about half a ToF pixel; moving every edge towards its far side
makes the error fall on the shallow side (the flash dims rather than
overexposes). Part of the single-shot chain of :mod:`stages.acquire.flash`.
"""

from __future__ import annotations

import threading

import cv2
import numba
import numpy as np

from stages.acquire.tof_filter import exp_f32


def shallow_edge_diffusion(depth, *, edge_threshold: float = 0.1, width: float = 2.0, max_shift: int = 3,
                           sigma_s: float = 2.0, sigma_h: float = 0.1, out=None) -> np.ndarray:
    """Move depth edges towards the far side, so that misaligned edges err on the shallow side, Eq. 7.8.

    Parameters
    ----------
    depth : ndarray, shape (H, W)
        Depth in the flash view (m); ``inf`` where nothing was rendered.
    edge_threshold : float
        Canny's high threshold on the depth gradient (m per pixel); the low
        threshold is half of it.
    width : float
        Contour shift per metre of depth step (pixels / m): an edge with a
        local jump of Delta d moves by min(width * Delta d, max_shift) pixels.
    max_shift : int
        Largest shift (pixels); also the radius of the filter support. The
        default 3 is half a ToF pixel in the default flash view (1 ToF pixel
        ~ 6 flash pixels), the order of the misalignment the ToF resolution causes.
    sigma_s, sigma_h : float
        Widths of the spatial Gaussian g (pixels) and of h_p (m).
    out : ndarray, float32, shape (H, W), optional
        Where to write the result; may be ``depth`` itself (C-contiguous
        float32) to work in place, which saves a copy of the map. Default: a
        new array.

    Returns
    -------
    ndarray, float32, shape (H, W)
        Depth with the near side of each edge grown into the far side by the
        shift; never larger than the input (conservative), equal to it away
        from edges.

    Notes
    -----
    Thesis Eq. 7.8, Sect. 7.4.2. The thesis simplifies the Canny edges to a
    contour and moves its vertices along the gradient by "width x local
    gradient", filling the polygon P between the contours. We do the same per
    edge pixel: P is swept by stepping from every Canny pixel along the
    gradient direction (towards larger depth); the local gradient is the
    Sobel estimate, whose magnitude times two approximates the jump Delta d.
    On P, d_m = sum_i d_i g(|m - i|) h_p(|d_imin - d_i|) / k_c over the
    (2 max_shift + 1)^2 window, d_imin its shallowest depth, then min(d_m, d)
    so that no depth grows.

    Cost (1024 x 768, ~20 000 pixels in P): Eq. 7.8 is evaluated on P only,
    each window's weights at once with a vectorised float32 exp
    (:func:`stages.acquire.tof_filter.exp_f32`); weights below e^-30 are
    dropped. Scratch maps are kept per thread between calls (``_scratch``).
    Against the former per-weight ``math.exp`` kernel with ``cv2.erode`` for
    d_imin, results agree to float32 rounding
    (``tests/acquire/test_flash_reference.py``).
    """
    d = np.ascontiguousarray(depth, np.float32)
    if d.ndim != 2:
        raise ValueError(f"depth must be a 2-D flash-view depth map (H, W), got shape {d.shape}")
    if out is None:
        out = np.empty_like(d)
    elif not (isinstance(out, np.ndarray) and out.shape == d.shape and out.dtype == np.float32
              and out.flags.c_contiguous):
        raise ValueError(f"out must be a C-contiguous float32 array of the depth's shape {d.shape}")
    ws = _scratch(d.shape)
    work = ws["work"]
    if _fill_holes(d, work) == -np.inf:  # no depth at all
        out[...] = d
        return out
    mm = 1000.0  # Canny on int16 gradients in mm / pixel
    dx = cv2.Sobel(work, cv2.CV_16S, 1, 0, dst=ws["dx"], ksize=3, scale=mm / 8)
    dy = cv2.Sobel(work, cv2.CV_16S, 0, 1, dst=ws["dy"], ksize=3, scale=mm / 8)
    edges = cv2.Canny(dx, dy, 0.5 * edge_threshold * mm, edge_threshold * mm, edges=ws["edges"], L2gradient=True)
    if out is not d:
        out[...] = d
    # in place is safe: Eq. 7.8 reads the window from `work` and `d` only at the pixel it writes
    _diffuse(d, work, out, edges, dx, dy, np.float32(width / mm), int(max_shift), np.float32(sigma_s),
             np.float32(sigma_h), ws["inP"], ws["idx"])
    return out


_SCRATCH = threading.local()


def _scratch(shape):
    """Per-thread scratch maps of :func:`shallow_edge_diffusion`, kept between calls (~13 bytes a pixel).

    Fresh multi-megabyte arrays cost a page fault per 4 kB page on first touch (about as much
    as the filter pass that fills them); reused ones are already mapped. ``inP`` is all False
    between calls (:func:`_diffuse` clears what it set).
    """
    ws = getattr(_SCRATCH, "maps", None)
    if ws is None or ws["work"].shape != shape:
        ws = {"work": np.empty(shape, np.float32), "dx": np.empty(shape, np.int16), "dy": np.empty(shape, np.int16),
              "edges": np.empty(shape, np.uint8), "inP": np.zeros(shape, np.bool_),
              "idx": np.empty(shape[0] * shape[1], np.int32)}
        _SCRATCH.maps = ws
    return ws


@numba.njit(cache=True, nogil=True)
def _fill_holes(d, out):
    # holes (no depth: inf, nan) count as the farthest depth for the edge detector; returns that
    # depth (-inf if there is none). On the float32 bits, so that both loops vectorise: finite
    # means exponent bits not all ones, and the integers b (b >= 0) / b ^ 0x7fffffff (b < 0)
    # order like the floats.
    bits = d.ravel().view(np.int32)
    flat = out.ravel()
    expo, low = np.int32(0x7F800000), np.int32(-0x7F800001)  # -0x7f800001: the key of -inf
    key = low
    for i in range(bits.size):
        b = bits[i]
        k = b if b >= 0 else b ^ np.int32(0x7FFFFFFF)
        key = max(key, k if (b & expo) != expo else low)
    far = np.array([key if key >= 0 else key ^ np.int32(0x7FFFFFFF)], np.int32).view(np.float32)[0]
    src = d.ravel()
    for i in range(flat.size):
        flat[i] = src[i] if (bits[i] & expo) != expo else far
    return far


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _diffuse(orig, src, out, edges, dx, dy, width_mm, max_shift, sigma_s, sigma_h, inP, idx):
    # inP: all False on entry and on return; idx: int32 scratch of H * W
    H, W = src.shape
    flat = edges.ravel()
    words = flat[:flat.size // 8 * 8].view(np.uint64)  # skip 8 non-edge pixels at once
    n_edges = 0
    for k in range(words.size):
        if words[k] != 0:
            for i in range(8 * k, 8 * k + 8):
                if flat[i]:
                    idx[n_edges] = i
                    n_edges += 1
    for i in range(words.size * 8, flat.size):
        if flat[i]:
            idx[n_edges] = i
            n_edges += 1
    py_list = np.empty(n_edges * (2 * max_shift + 2), np.int32)
    px_list = np.empty_like(py_list)
    n = 0
    for k in range(n_edges):  # sweep P: from each edge pixel along the gradient, by its shift
        y, x = idx[k] // W, idx[k] % W
        gxv, gyv = np.float32(dx[y, x]), np.float32(dy[y, x])
        g = np.sqrt(gxv * gxv + gyv * gyv)
        if g == 0:
            continue
        ux, uy = gxv / g, gyv / g
        shift = min(width_mm * 2.0 * g, max_shift)
        s = 0.0
        while s <= shift:
            py, px = int(round(y + s * uy)), int(round(x + s * ux))
            if 0 <= py < H and 0 <= px < W and not inP[py, px]:
                inP[py, px] = True
                py_list[n], px_list[n] = py, px
                n += 1
            s += 0.5
    _eq_7_8(orig, src, py_list[:n], px_list[:n], max_shift, sigma_s, sigma_h, out)
    for k in range(n):
        inP[py_list[k], px_list[k]] = False


# fastmath without "nnan"/"ninf": inf marks pixels without depth. error_model="numpy" (here and in the
# other single-shot kernels): no zero-division check per division (none can divide by zero: den holds the
# weight of the window's shallowest pixel, e^0 g > 0), which lets the loops vectorise
@numba.njit(cache=True, nogil=True, error_model="numpy",
            fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
def _eq_7_8(orig, src, py_list, px_list, r, sigma_s, sigma_h, out):
    # Eq. 7.8 on P: d_imin the window's shallowest depth (cv2.erode with a replicated border picks
    # the same minimum as the window clipped to the image), weights g h_p; the window is gathered
    # into a buffer and its exp taken at once (exp_f32, vectorised); weights below e^-30 are
    # dropped (they change nothing).
    H, W = src.shape
    n = 2 * r + 1
    ws = np.empty(n * n, np.float32)
    off = np.empty(n * n, np.int64)
    for a in range(-r, r + 1):
        for b in range(-r, r + 1):
            ws[(a + r) * n + b + r] = np.exp(-(a * a + b * b) / (2.0 * sigma_s * sigma_s))
            off[(a + r) * n + b + r] = a * W + b
    ih = np.float32(-0.5) / (sigma_h * sigma_h)
    cut = np.float32(-30.0)
    flat = src.ravel()
    val = np.empty(n * n, np.float32)
    gw = np.empty(n * n, np.float32)
    e = np.empty(n * n, np.float32)
    bits = np.empty(n * n, np.int32)
    for k in range(len(py_list)):
        y, x = py_list[k], px_list[k]
        dmin = np.float32(np.inf)
        if r <= y < H - r and r <= x < W - r:  # whole window inside
            m = n * n
            base = y * W + x
            for i in range(m):
                v = flat[base + off[i]]
                val[i] = v
                dmin = min(dmin, v)
            g = ws
        else:
            m = 0
            for yy in range(max(y - r, 0), min(y + r, H - 1) + 1):
                for xx in range(max(x - r, 0), min(x + r, W - 1) + 1):
                    v = src[yy, xx]
                    val[m] = v
                    dmin = min(dmin, v)
                    gw[m] = ws[(yy - y + r) * n + xx - x + r]
                    m += 1
            g = gw
        for i in range(m):
            t = dmin - val[i]
            q = t * t * ih
            e[i] = q if q > cut else np.float32(-100.0)  # exp_f32 gives 0 below -80
        exp_f32(e, bits, 0, m)
        num, den = np.float32(0.0), np.float32(0.0)
        for i in range(m):
            wt = g[i] * e[i]
            num += wt * val[i]
            den += wt
        v = num / den
        if v < orig[y, x] or not np.isfinite(orig[y, x]):
            out[y, x] = min(v, src[y, x])
