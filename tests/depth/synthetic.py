"""Tiny analytic light fields with exact disparity: textured fronto-parallel planes.

The texture is a sum of random sinusoids (band-limited), so a sub-pixel shift
is exact: a point at centre pixel (t_c, s_c) with disparity d is seen in
view (v, u) at (t_c + d(vc − v), s_c + d(uc − u)).
"""

from __future__ import annotations

import numpy as np


def texture(seed, n_waves=24, max_freq=0.18, colour=True):
    """A callable tex(t, s) -> (..., 3) in [0, 1], band-limited below ``max_freq`` cycles/px."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(0.02, max_freq, n_waves)
    ang = rng.uniform(0, np.pi, n_waves)
    ph = rng.uniform(0, 2 * np.pi, n_waves)
    amp = rng.uniform(0.5, 1.0, n_waves)
    col = rng.uniform(0.3, 1.0, (n_waves, 3)) if colour else np.ones((n_waves, 3))
    ky, kx = f * np.sin(ang), f * np.cos(ang)

    def tex(t, s):
        t = np.asarray(t, float)[..., None]
        s = np.asarray(s, float)[..., None]
        waves = amp * np.cos(2 * np.pi * (ky * t + kx * s) + ph)
        val = 0.5 + 0.5 * (waves @ col) / (amp.sum())
        return np.clip(val, 0, 1)

    return tex


def plane_lf(d, *, grid=(5, 5), size=(32, 32), seed=0):
    """LF[v, u, t, s, 3] of one textured plane at disparity ``d`` and its true disparity."""
    nv, nu = grid
    vc, uc = (nv - 1) / 2, (nu - 1) / 2
    tex = texture(seed)
    t, s = np.meshgrid(np.arange(size[0]), np.arange(size[1]), indexing="ij")
    lf = np.empty((nv, nu, *size, 3), np.float32)
    for v in range(nv):
        for u in range(nu):
            lf[v, u] = tex(t - d * (vc - v), s - d * (uc - u))
    return lf, np.full((nv, nu, *size), d, np.float32)


def two_plane_lf(d_near, d_far, *, grid=(5, 5), size=(32, 32), box=None, seed=1, supersample=1):
    """A near textured square over a far textured plane, with exact occlusion and true disparity.

    ``box`` = (t0, t1, s0, s1) is the near square in centre-view pixels
    (default: the middle third). ``supersample`` = n averages n×n rays per
    pixel (box filter), so pixels on the square's edge are mixed colours, as
    in a rendered or photographed light field; the true disparity is that of
    the pixel's centre ray.
    """
    nv, nu = grid
    h, w = size
    vc, uc = (nv - 1) / 2, (nu - 1) / 2
    if box is None:
        box = (h / 3, 2 * h / 3, w / 3, 2 * w / 3)
    near, far = texture(seed), texture(seed + 100)
    t, s = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    lf = np.zeros((nv, nu, h, w, 3), np.float32)
    gt = np.empty((nv, nu, h, w), np.float32)

    def inside(qt, qs):
        return (qt >= box[0] - 0.5) & (qt < box[1] - 0.5) & (qs >= box[2] - 0.5) & (qs < box[3] - 0.5)

    for v in range(nv):
        for u in range(nu):
            for ot in offsets:
                for os_ in offsets:
                    qt, qs = t + ot - d_near * (vc - v), s + os_ - d_near * (uc - u)
                    far_img = far(t + ot - d_far * (vc - v), s + os_ - d_far * (uc - u))
                    lf[v, u] += np.where(inside(qt, qs)[..., None], near(qt, qs), far_img) / supersample**2
            gt[v, u] = np.where(inside(t - d_near * (vc - v), s - d_near * (uc - u)), d_near, d_far)
    return lf, gt
