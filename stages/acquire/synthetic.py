"""The synthetic light-field source: a named scene ray-cast from a grid of pinhole cameras.

The embedded default data of the demo and the tests: LF[v, u, t, s, c] with
exact ground-truth disparity and depth per view, one tile per view.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stages.contract import ArraySpec, Plan, Stage
from stages.scene import scenes
from stages.scene.lightfield import (default_setup, depth_to_disparity, lightfield_attrs, lightfield_depth,
                                     view_camera)
from stages.scene.render import render


@dataclass(frozen=True)
class Params:
    """Parameters of the ``synthetic_lightfield`` stage (SI units).

    Attributes
    ----------
    scene : str
        A name from :func:`stages.scene.scenes.names`.
    scene_options : dict
        Keyword options of that scene (e.g. ``{"depth": 1.8}`` for "plane").
    grid : (nv, nu)
        View rows and columns.
    resolution : (h, w)
        Pixels per view.
    baseline : float or None
        Camera spacing, metres; None: chosen so the largest |disparity| is
        about 1.8 px per view step (the scene's hint).
    focal_length_px : float or None
        Focal length in pixels; None: from the scene's field of view
        (about 48.5° across the width).
    focus_distance : float or None
        Depth of the zero-disparity plane, metres; None: the scene's hint.
    supersample : int
        Sub-pixel rays per pixel and axis (box-filter anti-aliasing of the
        colours; the ground truth is at pixel centres).
    seed : int
        Texture seed.
    """

    scene: str = "lambertian"
    scene_options: dict = field(default_factory=dict)
    grid: tuple = (9, 9)
    resolution: tuple = (128, 128)
    baseline: float | None = None
    focal_length_px: float | None = None
    focus_distance: float | None = None
    supersample: int = 2
    seed: int = 0

    def __post_init__(self):
        for name in ("grid", "resolution"):
            value = tuple(getattr(self, name))
            if len(value) != 2 or any(int(n) != n or n < 1 for n in value):
                raise ValueError(f"synthetic_lightfield.{name}={list(value)!r} must be two integers >= 1")
            object.__setattr__(self, name, tuple(int(n) for n in value))
        for name in ("baseline", "focal_length_px", "focus_distance"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"synthetic_lightfield.{name}={value!r} must be > 0 (or null for the scene default)")
        if int(self.supersample) != self.supersample or self.supersample < 1:
            raise ValueError(f"synthetic_lightfield.supersample={self.supersample!r} must be an integer >= 1")
        if self.scene not in scenes.names():
            raise ValueError(f"synthetic_lightfield.scene={self.scene!r} is unknown; choose one of {scenes.names()}")
        if "seed" in self.scene_options:
            raise ValueError("synthetic_lightfield.scene_options must not hold 'seed': use the seed parameter")
        try:
            scenes.get(self.scene, **self.scene_options)
        except ValueError as exc:
            raise ValueError(f"synthetic_lightfield.scene_options={self.scene_options!r}: {exc}") from None


def _setup(params: Params):
    scene = scenes.get(params.scene, seed=params.seed, **params.scene_options)
    b, f, zf = default_setup(scene, params.resolution, baseline=params.baseline,
                             focal_length_px=params.focal_length_px, focus_distance=params.focus_distance)
    return scene, dict(grid=params.grid, baseline=b, focal_length_px=f, resolution=params.resolution,
                       focus_distance=zf)


def plan(inputs, params: Params) -> Plan:
    """One tile per view; the attrs' disparity range is exact (a geometry-only pass over all views)."""
    scene, cams = _setup(params)
    depth = lightfield_depth(scene, **cams)
    disp = depth_to_disparity(depth, baseline=cams["baseline"], focal_length_px=cams["focal_length_px"],
                              focus_distance=cams["focus_distance"]).astype(np.float32)
    attrs = lightfield_attrs(**cams, disparity_range=(disp.min(), disp.max()), channels=3, scene=params.scene,
                             supersample=int(params.supersample), seed=int(params.seed))
    (nv, nu), (h, w) = params.grid, params.resolution
    arrays = {
        "lightfield": ArraySpec((nv, nu, h, w, 3), "float32", (1, 1, h, w, 3), kind="image", tile_axes=(0, 1),
                                attrs={"axes": ["v", "u", "t", "s", "c"], "units": "linear RGB [0, 1]"}),
        "disparity": ArraySpec((nv, nu, h, w), "float32", (1, 1, h, w), kind="depth", tile_axes=(0, 1),
                               attrs={"axes": ["v", "u", "t", "s"], "units": "px per view step"}),
        "depth": ArraySpec((nv, nu, h, w), "float32", (1, 1, h, w), kind="depth", tile_axes=(0, 1),
                           attrs={"axes": ["v", "u", "t", "s"], "units": "m"}),
    }
    return Plan(arrays=arrays, tiles=(nv, nu), attrs=attrs)


def kernel(tile, inputs, params: Params) -> dict:
    """Render view (v, u) = ``tile.index``."""
    scene, cams = _setup(params)
    v, u = tile.index
    r = render(scene, view_camera(v, u, **cams), supersample=int(params.supersample))
    disp = depth_to_disparity(r.depth, baseline=cams["baseline"], focal_length_px=cams["focal_length_px"],
                              focus_distance=cams["focus_distance"]).astype(np.float32)
    return {"lightfield": r.rgb[None, None], "disparity": disp[None, None], "depth": r.depth[None, None]}


STAGE = Stage(
    name="synthetic_lightfield",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    description="Ray-cast a named synthetic scene from a grid of pinhole cameras (light field + exact disparity)",
)
