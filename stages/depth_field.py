"""Stage "depth_field": a light field in, its depth field D[v, u, t, s] out (thesis Sect. 6.3.1).

Input ``lightfield``: a light-field node (attrs ``grid``, ``resolution``,
``baseline``, ``focal_length_px``, ``focus_distance``, ``disparity_range``;
array ``lightfield`` [v, u, t, s, c] float32). Outputs ``disparity`` (pixels
per view step, HCI sign) and ``depth`` (metres, Eq. 6.3), both [v, u, t, s]
float32, tiled over (t, s); each tile reads its pixels plus the margin the
shears reach from the lazy input, so tiled and untiled results agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage
from stages.depth.conversion import disparity_to_depth
from stages.depth.criteria import APODIZATIONS, CRITERIA
from stages.depth.reconstruct import check_range, estimate_region
from stages.depth.grey import principal_axis

VERSION = "2"


#: Search margin (px per view step) either side of a light field's single recorded disparity.
DEGENERATE_RANGE_MARGIN = 1.0


@dataclass(frozen=True)
class Params:
    """Parameters of the depth reconstruction (see :func:`stages.depth.reconstruct.estimate`)."""

    disparity_range: tuple = ()
    steps: int = 64
    criterion: str = "fmc"
    passes: int = 2
    occlusion: bool = True
    fmc_gain: float = 1.0
    apodization: str = "none"
    confidence: float = 0.3
    one_pass_confidence: float = 0.02
    window: int = 3
    variance_threshold: float = 1e-6
    min_visible: float = 0.1
    tile: int = 512

    def __post_init__(self):
        object.__setattr__(self, "disparity_range", tuple(float(x) for x in self.disparity_range))
        if self.disparity_range:
            check_range(self.disparity_range)
        if self.criterion not in CRITERIA:
            raise ValueError(f"depth_field.criterion={self.criterion!r} must be one of {CRITERIA}")
        if self.apodization not in APODIZATIONS:
            raise ValueError(f"depth_field.apodization={self.apodization!r} must be one of {APODIZATIONS}")
        if not isinstance(self.steps, int) or self.steps < 2:
            raise ValueError(f"depth_field.steps={self.steps!r} must be an integer >= 2")
        if not isinstance(self.passes, int) or self.passes < 1:
            raise ValueError(f"depth_field.passes={self.passes!r} must be an integer >= 1")
        if not isinstance(self.tile, int) or self.tile < 8:
            raise ValueError(f"depth_field.tile={self.tile!r} must be an integer >= 8 (pixels per tile side)")


def _geometry(inputs, params):
    node = inputs["lightfield"]
    if "lightfield" not in node.arrays:
        raise ValueError(f"depth_field: input 'lightfield' has arrays {sorted(node.arrays)}; "
                         "it needs a 'lightfield' array LF[v, u, t, s, c]")
    shape = tuple(node.arrays["lightfield"].shape)
    if len(shape) != 5:
        raise ValueError(f"depth_field: input lightfield has shape {shape}; expected LF[v, u, t, s, c] (rank 5)")
    attrs = node.attrs
    rng = params.disparity_range or tuple(attrs.get("disparity_range") or ())
    if not rng:
        raise ValueError("depth_field.disparity_range is empty and the light field has no "
                         "'disparity_range' attr: give disparity_range: [dmin, dmax] (pixels per view step)")
    if not params.disparity_range and len(rng) == 2 and float(rng[0]) == float(rng[1]):
        # A light field that records one disparity (a single fronto-parallel plane) would leave
        # nothing to search: search one pixel per view step either side of it instead.
        rng = (float(rng[0]) - DEGENERATE_RANGE_MARGIN, float(rng[1]) + DEGENERATE_RANGE_MARGIN)
    return shape, check_range(rng), attrs


def plan(inputs, params) -> Plan:
    """Outputs ``disparity`` and ``depth`` [v, u, t, s] float32, one tile per ``tile``² pixels."""
    (nv, nu, h, w, c), rng, attrs = _geometry(inputs, params)
    if nv * nu < 2:
        raise ValueError(f"depth_field: the light field has {nv}x{nu} views; at least 2 are needed")
    for name in ("baseline", "focal_length_px"):
        if not attrs.get(name):
            raise ValueError(f"depth_field: the light field attrs lack {name!r} (needed for the depth, Eq. 6.3)")
    th, ts = min(params.tile, h), min(params.tile, w)
    chunks = (nv, nu, th, ts)
    tiles = (math.ceil(h / th), math.ceil(w / ts))
    keep = ("grid", "resolution", "baseline", "focal_length_px", "focus_distance", "channels")
    node_attrs = {k: attrs[k] for k in keep if k in attrs}
    node_attrs.update(grid=[nv, nu], resolution=[h, w], disparity_range=list(rng), method={
        "criterion": params.criterion, "passes": params.passes, "steps": params.steps,
        "occlusion": params.occlusion, "fmc_gain": params.fmc_gain, "apodization": params.apodization})
    spec = dict(shape=(nv, nu, h, w), dtype="float32", chunks=chunks, kind="depth", tile_axes=(2, 3))
    return Plan(arrays={
        "disparity": ArraySpec(**spec, attrs={"unit": "pixels per view step", "sign": "HCI, positive nearer"}),
        "depth": ArraySpec(**spec, attrs={"unit": "m"}),
    }, tiles=tiles, attrs=node_attrs)


def kernel(tile, inputs, params) -> dict:
    """Depth field of one (t, s) tile from the tile's pixels plus the shears' margin."""
    (nv, nu, h, w, c), rng, attrs = _geometry(inputs, params)
    lf = inputs["lightfield"].arrays["lightfield"]
    region = tile.regions["disparity"]
    axis = principal_axis(lf[nv // 2, nu // 2])

    def load(v, u, a, b, s0, s1):
        return np.asarray(lf[v, u, a:b, s0:s1], dtype=np.float32)

    disparity = estimate_region(
        load, grid=(nv, nu), size=(h, w), axis=axis,
        region=(region[2].start, region[2].stop, region[3].start, region[3].stop),
        disparity_range=rng, steps=params.steps, criterion=params.criterion, passes=params.passes,
        occlusion=params.occlusion, fmc_gain=params.fmc_gain, apodization=params.apodization,
        confidence=params.confidence, window=params.window, variance_threshold=params.variance_threshold,
        min_visible=params.min_visible, one_pass_confidence=params.one_pass_confidence)
    zf = attrs.get("focus_distance") or math.inf
    depth = disparity_to_depth(disparity, baseline=float(attrs["baseline"]),
                               focal_length_px=float(attrs["focal_length_px"]), focus_distance=float(zf))
    return {"disparity": disparity, "depth": depth}


STAGE = Stage(name="depth_field", version=VERSION, params=Params, plan=plan, kernel=kernel,
              inputs=(Input("lightfield"),),
              description="Depth field D[v,u,t,s] of a light field by EPI shears and the FMC (Sect. 6.3.1)")
