"""Stage "composite": a hologram view with its depth buffer merged with a rasterized RGB-D image.

Thesis Sect. 4.4.3 (end) and Fig. 4.15e: once the wave-based object is rendered with a depth
buffer (stage ``phase_depth``), "the compositing with rasterized objects ... can be performed
in real time" by a per-pixel depth test: the nearer surface wins.

Inputs: ``view`` (arrays ``image`` (h, w, 3) and ``depth`` (h, w), metres along the optical
axis, inf where empty), and optionally ``rgbd`` (a node with the same two arrays). Without
``rgbd`` the raster image is read from files: ``image`` (PNG, EXR, ...) and ``depth`` (PFM or
EXR in metres, or an integer PNG scaled by ``depth_scale`` metres at full scale); an EXR
``image`` with four or more channels and no ``depth`` file carries depth in its last channel.
Depth <= 0 or non-finite means "no surface" there.

Outputs: ``image`` (h, w, 3), ``depth`` (h, w), ``source`` (h, w) uint8: 0 hologram,
1 raster, 255 neither.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage
from stages.imageio import read_image

HOLOGRAM, RASTER, NONE = 0, 1, 255


@dataclass(frozen=True)
class Params:
    """Raster RGB-D files (used when no ``rgbd`` input is wired)."""

    image: str = ""
    depth: str = ""
    depth_scale: float = 1.0

    def __post_init__(self):
        if not self.depth_scale > 0:
            raise ValueError(f"composite.depth_scale={self.depth_scale} must be > 0 (metres at full scale)")


def sources(params):
    return [p for p in (params.image, params.depth) if p]


def read_rgbd(params):
    """(rgb (h, w, 3) float32, depth (h, w) float32 metres, inf = empty) from the parameter files."""
    if not params.image:
        raise ValueError("composite.image: give the raster image file (or wire an 'rgbd' input)")
    img = read_image(params.image)
    if params.depth:
        native = read_image(params.depth, dtype="native")
        depth = read_image(params.depth)[..., 0]
        if np.issubdtype(native.dtype, np.integer):
            depth = depth * params.depth_scale
    elif Path(params.image).suffix.lower() == ".exr" and img.shape[-1] >= 4:
        depth = img[..., -1]
    else:
        raise ValueError(f"composite.depth: {params.image} carries no depth channel; give a depth file "
                         "(PFM/EXR in metres or a 16-bit PNG with depth_scale)")
    rgb = img[..., :3] if img.shape[-1] >= 3 else np.repeat(img[..., :1], 3, axis=-1)
    depth = np.where(np.isfinite(depth) & (depth > 0), depth, np.inf).astype(np.float32)
    return rgb.astype(np.float32), depth


def depth_test(image_a, depth_a, image_b, depth_b):
    """Per pixel the nearer of two RGB-D images; ties go to ``a``.

    Returns (image, depth, source) with source 0 where ``a`` wins, 1 where ``b`` wins and
    255 where neither has a surface (both depths inf).
    """
    a_wins = depth_a <= depth_b
    image = np.where(a_wins[..., None], image_a, image_b)
    depth = np.minimum(depth_a, depth_b)
    source = np.where(a_wins, HOLOGRAM, RASTER).astype(np.uint8)
    source[~np.isfinite(depth)] = NONE
    image = np.where(np.isfinite(depth)[..., None], image, 0.0)
    return image.astype(np.float32), depth.astype(np.float32), source


def _raster(inputs, params):
    node = inputs.get("rgbd")
    if node is not None:
        rgb = np.asarray(node.arrays["image"][...], np.float32)
        depth = np.asarray(node.arrays["depth"][...], np.float32)
        return rgb, np.where(np.isfinite(depth) & (depth > 0), depth, np.inf).astype(np.float32)
    return read_rgbd(params)


def plan(inputs, params) -> Plan:
    view = inputs["view"]
    h, w = view.arrays["depth"].shape
    attrs = dict(view.attrs)
    attrs.update(composite_with=params.image if inputs.get("rgbd") is None else "rgbd input")
    return Plan(arrays={
        "image": ArraySpec((h, w, 3), "float32", (h, w, 3), kind="image"),
        "depth": ArraySpec((h, w), "float32", (h, w), kind="depth", fill_value=float("inf")),
        "source": ArraySpec((h, w), "uint8", (h, w), kind="data", fill_value=NONE),
    }, attrs=attrs)


def kernel(tile, inputs, params):
    view = inputs["view"]
    img = np.asarray(view.arrays["image"][...], np.float32)
    depth = np.asarray(view.arrays["depth"][...], np.float32)
    rgb, rdepth = _raster(inputs, params)
    if rgb.shape[:2] != depth.shape or rdepth.shape != depth.shape:
        raise ValueError(f"composite: the raster image {rgb.shape[:2]} / depth {rdepth.shape} must match the "
                         f"hologram view's {depth.shape}; render the view at that resolution or resize the raster")
    image, out_depth, source = depth_test(img, depth, rgb, rdepth)
    return {"image": image, "depth": out_depth, "source": source}


STAGE = Stage(
    name="composite",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    inputs=(Input("view"), Input("rgbd", optional=True)),
    sources=sources,
    description="Depth-test a hologram view (+ depth buffer) against a rasterized RGB-D image (Fig. 4.15e)",
)
