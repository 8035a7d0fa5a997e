"""The single-shot chain against its former implementation (commit ad7f030), kept here as the reference.

The speed work on Sect. 7.4 (JATF window sum and Eq. 7.8 in numba with a
polynomial float32 exp, branch-free hole filling and mask, Eq. 7.8's d_imin
from the window instead of ``cv2.erode``, in-place diffusion in the chain)
must not change results beyond float32 rounding. ``reference_single_shot``
is the former code path (numpy loop over window offsets, ``math.exp``
per weight, erode, copy); ``tests/benchmarks/bench_single_shot.py`` times it
in the same run and prints the differences.
"""

import cv2
import numba
import numpy as np
import pytest

from stages.acquire.calibration import default_calibration
from stages.acquire.flash import shallow_edge_diffusion, single_shot_mask
from stages.acquire.reproject import backproject, project, rasterize_depth, ray_lengths, scaled_intrinsics, transform
from stages.acquire.tof_filter import (bilateral_filter, median_low_amplitude, sigma_a, sigma_d,
                                       trilateral_filter)


def reference_trilateral(depth, amplitude, *, size=5, sigma_p=2.5, sigma_d_init=0.02, sigma_a_init=300.0,
                         sigma_a_min=40.0, tau_a=4000.0, iterations=2, use_amplitude=True, fixed_sigma_d=None):
    """The former numpy JATF / bilateral: one pass of whole-frame operations per window offset."""
    d = np.asarray(depth, np.float32)
    a = np.asarray(amplitude, np.float32)
    if fixed_sigma_d is None:
        inv_d = (-0.5 / sigma_d(a, sigma_d_init=sigma_d_init, tau_a=tau_a) ** 2).astype(np.float32)
    else:
        inv_d = np.full(d.shape, -0.5 / fixed_sigma_d**2, np.float32)
    sa = sigma_a(a, sigma_a_init=sigma_a_init, sigma_a_min=sigma_a_min, tau_a=tau_a)
    inv_a = (-0.5 / sa**2).astype(np.float32)
    for _ in range(iterations):
        d = _reference_windowed(d, a if use_amplitude else None, size=size, sigma_p=sigma_p, inv_d=inv_d, inv_a=inv_a)
    return d


def _reference_windowed(d, a, *, size, sigma_p, inv_d, inv_a):
    r = size // 2
    h, w = d.shape
    dp = np.pad(d, r, mode="edge")
    vp = np.pad(np.ones((h, w), np.float32), r)
    ap = np.pad(a, r, mode="edge") if a is not None else None
    num = np.zeros((h, w), np.float32)
    den = np.zeros((h, w), np.float32)
    e = np.empty((h, w), np.float32)
    tmp = np.empty((h, w), np.float32)
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            sl = (slice(r + dy, r + dy + h), slice(r + dx, r + dx + w))
            di = dp[sl]
            np.subtract(d, di, out=e)
            np.multiply(e, e, out=e)
            np.multiply(e, inv_d, out=e)
            if ap is not None:
                np.subtract(a, ap[sl], out=tmp)
                np.multiply(tmp, tmp, out=tmp)
                np.multiply(tmp, inv_a, out=tmp)
                np.add(e, tmp, out=e)
            np.exp(e, out=e)
            np.multiply(e, vp[sl], out=e)
            np.multiply(e, np.float32(np.exp(-(dx * dx + dy * dy) / (2.0 * sigma_p**2))), out=e)
            np.add(den, e, out=den)
            np.multiply(e, di, out=e)
            np.add(num, e, out=num)
    return num / den


def reference_edge_diffusion(depth, *, edge_threshold=0.1, width=2.0, max_shift=3, sigma_s=2.0, sigma_h=0.1):
    """The former :func:`shallow_edge_diffusion` (erode for d_imin, per-weight exp, fresh arrays)."""
    d = np.ascontiguousarray(depth, np.float32)
    if not np.isfinite(d).any():
        return d.copy()
    work = np.empty_like(d)
    _ref_fill_holes(d, work)
    mm = 1000.0
    dx = cv2.Sobel(work, cv2.CV_16S, 1, 0, ksize=3, scale=mm / 8)
    dy = cv2.Sobel(work, cv2.CV_16S, 0, 1, ksize=3, scale=mm / 8)
    edges = cv2.Canny(dx, dy, 0.5 * edge_threshold * mm, edge_threshold * mm, L2gradient=True)
    out = d.copy()
    r = int(max_shift)
    dmin = cv2.erode(work, np.ones((2 * r + 1, 2 * r + 1), np.uint8), borderType=cv2.BORDER_REPLICATE)
    _ref_diffuse(d, work, dmin, out, edges, dx, dy, np.float32(width / mm), r, np.float32(sigma_s),
                 np.float32(sigma_h))
    return out


@numba.njit(nogil=True)
def _ref_fill_holes(d, out):
    far = -np.inf
    for v in d.ravel():
        if np.isfinite(v) and v > far:
            far = v
    flat = out.ravel()
    for i, v in enumerate(d.ravel()):
        flat[i] = v if np.isfinite(v) else far


@numba.njit(nogil=True)
def _ref_diffuse(orig, src, dmin, out, edges, dx, dy, width_mm, max_shift, sigma_s, sigma_h):
    H, W = src.shape
    inP = np.zeros((H, W), np.bool_)
    n_edges = 0
    for y in range(H):
        for x in range(W):
            if edges[y, x]:
                n_edges += 1
    py_list = np.empty(n_edges * (2 * max_shift + 2), np.int32)
    px_list = np.empty_like(py_list)
    n = 0
    for y in range(H):
        for x in range(W):
            if not edges[y, x]:
                continue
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
    _ref_eq_7_8(orig, src, dmin, out, py_list[:n], px_list[:n], max_shift, sigma_s, sigma_h)


@numba.njit(nogil=True, fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
def _ref_eq_7_8(orig, src, dmin_img, out, py_list, px_list, r, sigma_s, sigma_h):
    H, W = src.shape
    ws = np.empty((2 * r + 1, 2 * r + 1), np.float32)
    for a in range(-r, r + 1):
        for b in range(-r, r + 1):
            ws[a + r, b + r] = np.exp(-(a * a + b * b) / (2.0 * sigma_s * sigma_s))
    ih = np.float32(-0.5) / (sigma_h * sigma_h)
    cut = np.float32(-30.0)
    for k in range(len(py_list)):
        y, x = py_list[k], px_list[k]
        y0, y1, x0, x1 = max(y - r, 0), min(y + r, H - 1), max(x - r, 0), min(x + r, W - 1)
        dmin = dmin_img[y, x]
        num, den = np.float32(0.0), np.float32(0.0)
        for yy in range(y0, y1 + 1):
            for xx in range(x0, x1 + 1):
                v = src[yy, xx]
                e = (dmin - v) * (dmin - v) * ih
                if e > cut:
                    wgt = ws[yy - y + r, xx - x + r] * np.exp(e)
                    num += wgt * v
                    den += wgt
        v = num / den
        if v < orig[y, x] or not np.isfinite(orig[y, x]):
            out[y, x] = min(v, src[y, x])


def reference_mask(flash_depth, K, *, d_off, d_sub, i_sub, i_max=255.0, dist=None):
    """The former per-pixel numba loop of Eq. 7.9-7.10: mask and largest finite distance."""
    z = np.ascontiguousarray(flash_depth, np.float32)
    mask = np.empty(z.shape, np.float32)
    d = np.empty(z.shape, np.float32)
    far = _ref_mask(z, ray_lengths(K, dist, z.shape), mask, d, np.float32(d_off),
                    np.float32(i_sub * (d_sub - d_off) ** 2 / d_sub**2 / i_max), np.float32(min(i_sub / i_max, 1.0)))
    return mask, float(far)


@numba.njit(nogil=True)
def _ref_mask(z, lengths, out, dist, d_off, scale, fallback):
    far = -np.inf
    for i in range(z.shape[0]):
        for j in range(z.shape[1]):
            v = z[i, j] * lengths[i, j]
            dist[i, j] = v
            if np.isfinite(v):
                far = max(far, v)
                q = v / (v - d_off)
                out[i, j] = min(scale * q * q, 1.0)
            else:
                out[i, j] = fallback
    return far


def reference_reproject(depth, calib, shape):
    """The former reprojection: numpy backproject -> transform -> project, then the z-buffer raster.

    The raster kernel is the current one (its output is bit-identical to the former; only numba's
    zero-division checks were dropped).
    """
    src, dst = calib["tof"], calib["flash"]
    K, shape = scaled_intrinsics(dst, shape)
    R, t = calib.relative("tof", "flash")
    u, v, z = project(transform(backproject(depth, src.K, src.dist), R, t), K, dst.dist)
    return rasterize_depth(u, v, z, shape)


def reference_single_shot(tof_depth, tof_amplitude, calib, *, d_off, i_sub, d_sub, out_shape, min_amplitude=10.0):
    """The former chain with default filter and diffusion parameters: (filtered, flash depth, mask)."""
    filtered = reference_trilateral(median_low_amplitude(tof_depth, tof_amplitude), tof_amplitude)
    K, shape = scaled_intrinsics(calib["flash"], out_shape)
    meshed = np.where(np.asarray(tof_amplitude) >= min_amplitude, filtered, np.nan)
    z = reference_edge_diffusion(reference_reproject(meshed, calib, shape))
    mask, _ = reference_mask(z, K, d_off=d_off, d_sub=d_sub, i_sub=i_sub, dist=calib["flash"].dist)
    return filtered, z, mask


def _tof_frame(seed):
    from stages.acquire.tof_noise import expected_amplitude, simulate_tof
    from stages.scene import scenes
    from stages.scene.camera import PinholeCamera
    from stages.scene.render import render
    calib = default_calibration()
    c = calib.camera("tof")
    cam = PinholeCamera(position=c["position"], look_at=c["look_at"], up=c["up"],
                        focal_length_px=c["focal_length_px"], resolution=c["resolution"],
                        principal_point=c["principal_point"])
    r = render(scenes.get("patches"), cam)
    amp = expected_amplitude(np.where(r.hit, r.depth, np.inf), albedo=r.albedo.mean(-1), amplitude_at_1m=2000.0)
    return calib, simulate_tof(r.depth, amp, rng=np.random.default_rng(seed))


def test_jatf_and_bilateral_match_the_former_numpy_loop():
    # float32 rounding only: the sums run in the same order; exp differs by < 1 ulp, and weights
    # below e^-80 (now 0) change no sum that has the centre's unit weight. Measured 2.4e-6 m.
    _, f = _tof_frame(31)
    med = median_low_amplitude(f.depth, f.amplitude)
    np.testing.assert_allclose(trilateral_filter(med, f.amplitude), reference_trilateral(med, f.amplitude),
                               rtol=0, atol=2e-5)
    np.testing.assert_allclose(bilateral_filter(med, sigma_d=0.3),
                               reference_trilateral(med, f.amplitude, use_amplitude=False, fixed_sigma_d=0.3),
                               rtol=0, atol=2e-5)


def test_edge_diffusion_matches_the_former_kernel():
    # a rendered depth with holes and steps of 0.3-2 m; identical Canny edges and P, Eq. 7.8 to float32
    rng = np.random.default_rng(3)
    z = np.full((120, 160), 4.0, np.float32)
    z[30:90, 20:70] = 1.5
    z[50:110, 90:150] = 2.5 + 0.002 * np.arange(60)[None, :]
    z[10:25, 100:140] = np.inf
    z += rng.normal(0, 0.002, z.shape).astype(np.float32)
    for kw in ({}, {"max_shift": 5, "width": 4.0}):
        ref = reference_edge_diffusion(z, **kw)
        new = shallow_edge_diffusion(z, **kw)
        assert np.array_equal(np.isfinite(new), np.isfinite(ref))
        fin = np.isfinite(ref)
        np.testing.assert_allclose(new[fin], ref[fin], rtol=1e-5)
        assert np.count_nonzero(new != z) > 100                  # the edges did move
    inplace = z.copy()
    assert shallow_edge_diffusion(inplace, out=inplace) is inplace
    np.testing.assert_array_equal(inplace, shallow_edge_diffusion(z))
    with pytest.raises(ValueError, match="out"):
        shallow_edge_diffusion(z, out=np.empty((3, 3), np.float32))


def test_single_shot_chain_matches_the_former_path():
    # whole chain on a simulated ToF frame of the patches scene at a reduced flash size (256 x 192)
    calib, f = _tof_frame(32)
    kw = dict(d_off=-2.0, i_sub=60.0, d_sub=2.0, out_shape=(192, 256))
    filtered, z, mask = reference_single_shot(f.depth, f.amplitude, calib, **kw)
    res = single_shot_mask(f.depth, f.amplitude, calib, **kw)
    np.testing.assert_allclose(res.filtered_depth, filtered, rtol=0, atol=2e-5)
    assert np.array_equal(np.isfinite(res.flash_depth), np.isfinite(z))
    fin = np.isfinite(z)
    np.testing.assert_allclose(res.flash_depth[fin], z[fin], rtol=2e-5)
    np.testing.assert_allclose(res.mask, mask, rtol=0, atol=2e-5)


def test_hole_filling_on_float_bits_matches_the_former_loop():
    # holes are inf, -inf and nan; the farthest finite depth may be negative (all-negative input)
    from stages.acquire.edge_diffusion import _fill_holes
    rng = np.random.default_rng(5)
    for d in (rng.uniform(0.5, 6.0, (37, 53)), rng.uniform(-6.0, -0.5, (37, 53))):
        d = d.astype(np.float32)
        d.ravel()[rng.choice(d.size, 200, replace=False)] = rng.choice([np.inf, -np.inf, np.nan], 200)
        new, old = np.empty_like(d), np.empty_like(d)
        far = _fill_holes(d, new)
        _ref_fill_holes(d, old)
        np.testing.assert_array_equal(new, old)
        assert far == np.max(d[np.isfinite(d)])
    assert _fill_holes(np.full((3, 3), np.nan, np.float32), np.empty((3, 3), np.float32)) == -np.inf
