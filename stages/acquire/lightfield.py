"""The ``lightfield`` source stage: reads a light field from files, one view per tile.

The file formats (HCI benchmark folder, image folder with a ``lightfield.yaml``
sidecar, camera raw frames) and their readers live in
:mod:`stages.acquire.lightfield_formats`; the public readers and ``write_hci``
are re-exported here, so ``stages.acquire.lightfield.read_hci`` etc. keep working.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stages.acquire.lightfield_formats import (Layout, _raw_postprocess_args, layout, read_disparity,
                                               read_view)
from stages.acquire.lightfield_formats import (LightField, LightFieldFileError, read_folder,  # noqa: F401
                                               read_hci, read_raw, write_hci)
from stages.contract import ArraySpec, Plan, Stage
from stages.scene.lightfield import lightfield_attrs

__all__ = ["LightField", "LightFieldFileError", "Params", "STAGE", "kernel", "plan", "read_folder", "read_hci",
           "read_raw", "sources", "write_hci"]


@dataclass(frozen=True)
class Params:
    """Parameters of the ``lightfield`` source stage.

    Attributes
    ----------
    path : str
        The light-field folder.
    format : {"auto", "hci", "folder", "raw"}
        Layout; "auto": HCI if parameters.cfg exists, else the sidecar's folder
        of images or raw frames.
    demosaic, white_balance, color_space
        Raw frames only; see :func:`read_raw`.
    """

    path: str = ""
    format: str = "auto"
    demosaic: str = "ahd"
    white_balance: object = "camera"
    color_space: str = "srgb"

    def __post_init__(self):
        if not isinstance(self.white_balance, str):
            object.__setattr__(self, "white_balance", tuple(float(x) for x in self.white_balance))
        if self.format not in ("auto", "hci", "folder", "raw"):
            raise ValueError(f"lightfield.format={self.format!r} must be one of auto, hci, folder, raw")
        try:
            _raw_postprocess_args(self.demosaic, self.white_balance, self.color_space)
        except ValueError as exc:
            raise ValueError(f"lightfield.{exc}") from None


def _stage_layout(params: Params) -> Layout:
    if not params.path:
        raise ValueError("lightfield.path is empty: set it to the light-field folder")
    return layout(params.path, params.format)


def sources(params: Params) -> list[str]:
    """Every file the stage reads (the engine hashes them into the node key)."""
    return [str(p) for p in _stage_layout(params).files]


def _raw_args(lay: Layout, params: Params):
    return _raw_postprocess_args(params.demosaic, params.white_balance, params.color_space) \
        if lay.format == "raw" else None


def plan(inputs, params: Params) -> Plan:
    """One tile per view; reads view 0 (and any ground truth) for the shape and disparity range."""
    lay = _stage_layout(params)
    h, w, c = read_view(lay, 0, raw_args=_raw_args(lay, params), expected=lay.resolution).shape
    (nv, nu) = lay.grid
    drange = lay.disparity_range
    if drange is None:
        maps = [read_disparity(lay, k, (h, w)) for k in lay.disparity_files]
        if not maps:
            raise LightFieldFileError(f"{lay.meta_files[0]}: no disparity range and no ground-truth disparity")
        drange = (float(min(np.nanmin(m) for m in maps)), float(max(np.nanmax(m) for m in maps)))
    attrs = lightfield_attrs(grid=(nv, nu), resolution=(h, w), disparity_range=drange, channels=c,
                             format=lay.format, source=str(Path(params.path).resolve()), **lay.camera)
    arrays = {"lightfield": ArraySpec((nv, nu, h, w, c), "float32", (1, 1, h, w, c), kind="image",
                                      tile_axes=(0, 1), attrs={"axes": ["v", "u", "t", "s", "c"]})}
    if lay.disparity_files:
        for name, units in (("disparity", "px per view step"), ("depth", "m")):
            arrays[name] = ArraySpec((nv, nu, h, w), "float32", (1, 1, h, w), kind="depth", tile_axes=(0, 1),
                                     fill_value=float("nan"), attrs={"axes": ["v", "u", "t", "s"], "units": units,
                                                                     "missing": "NaN where not given"})
    return Plan(arrays=arrays, tiles=(nv, nu), attrs=attrs)


def kernel(tile, inputs, params: Params) -> dict:
    """Read view (v, u) = ``tile.index`` (and its ground truth, NaN where the layout has none)."""
    lay = _stage_layout(params)
    v, u = tile.index
    k = v * lay.grid[1] + u
    shape = tile.shape("lightfield")
    out = {"lightfield": read_view(lay, k, raw_args=_raw_args(lay, params), expected=shape[2:5])[None, None]}
    if "disparity" in tile.regions:
        d = read_disparity(lay, k, shape[2:4])
        d = np.full(shape[2:4], np.nan, np.float32) if d is None else d
        fb, zf = lay.camera["focal_length_px"] * lay.camera["baseline"], lay.camera["focus_distance"]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = d / fb + 1.0 / zf
            depth = np.where(inv > 0, 1.0 / inv, np.where(np.isnan(inv), np.nan, np.inf))
        out["disparity"], out["depth"] = d[None, None], depth.astype(np.float32)[None, None]
    return out


STAGE = Stage(
    name="lightfield",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    sources=sources,
    description="Read a light field: HCI benchmark folder, image folder with lightfield.yaml, or camera raw frames",
)
