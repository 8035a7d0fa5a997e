"""Tiny light fields for the hologram and render tests (3x3 views of 16x16 unless stated)."""

import numpy as np

from stages.contract import NodeView


def lf_attrs(grid=(3, 3), resolution=(16, 16), baseline=0.01, focal_length_px=20.0, focus_distance=1.0,
             disparity_range=(-0.5, 0.5)):
    return {"grid": list(grid), "resolution": list(resolution), "baseline": baseline,
            "focal_length_px": focal_length_px, "focus_distance": focus_distance,
            "disparity_range": list(disparity_range), "channels": 3}


def plane_lightfield(attrs, *, disparity=0.0, colour=None, seed=0):
    """A fronto-parallel plane at the depth of ``disparity`` (px per view step), textured or flat.

    The texture is defined on centre-view pixels and sheared into each view by the disparity,
    so corresponding rays carry the same colour (exact for integer disparities).
    """
    nv, nu = attrs["grid"]
    h, w = attrs["resolution"]
    f, b, zf = attrs["focal_length_px"], attrs["baseline"], attrs["focus_distance"]
    z = 1.0 / (disparity / (f * b) + 1.0 / zf)
    rng = np.random.default_rng(seed)
    pad = int(np.ceil(abs(disparity) * max(nv, nu))) + 1
    tex = rng.uniform(0.2, 1.0, (h + 2 * pad, w + 2 * pad, 3)) if colour is None else None
    lf = np.empty((nv, nu, h, w, 3), np.float32)
    for v in range(nv):
        for u in range(nu):
            if colour is not None:
                lf[v, u] = colour
                continue
            dt = int(round(disparity * (v - (nv - 1) / 2)))
            ds = int(round(disparity * (u - (nu - 1) / 2)))
            lf[v, u] = tex[pad + dt:pad + dt + h, pad + ds:pad + ds + w]
    depth = np.full((nv, nu, h, w), z, np.float32)
    disp = np.full((nv, nu, h, w), disparity, np.float32)
    return NodeView.from_numpy({"lightfield": lf, "depth": depth, "disparity": disp}, attrs)


def point_lightfield(attrs, t, s, *, disparity=0.0):
    """A single bright scene point seen at centre-view pixel (t, s), black elsewhere."""
    nv, nu = attrs["grid"]
    h, w = attrs["resolution"]
    f, b, zf = attrs["focal_length_px"], attrs["baseline"], attrs["focus_distance"]
    z = 1.0 / (disparity / (f * b) + 1.0 / zf)
    lf = np.zeros((nv, nu, h, w, 3), np.float32)
    for v in range(nv):
        for u in range(nu):
            lf[v, u, int(round(t + disparity * ((nv - 1) / 2 - v))), int(round(s + disparity * ((nu - 1) / 2 - u)))] = 1
    depth = np.full((nv, nu, h, w), z, np.float32)
    disp = np.full((nv, nu, h, w), disparity, np.float32)
    return NodeView.from_numpy({"lightfield": lf, "depth": depth, "disparity": disp}, attrs)
