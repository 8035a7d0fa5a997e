"""Stage ``propagate``: move a stored wavefield to another plane (thesis Sect. 3.3.5–3.3.6).

Input ``field``: a node with array ``field`` [..., y, x] complex (hologram
nodes: [k, c, y, x]) and attrs ``pitch`` (m, scalar or [py, px]) and
``wavelengths`` (m, one per c = axis −3, or one for a 2-D field). Output: the
same array on the target plane — tilted by ``tilt`` (spectrum rotation, first)
then moved ``distance`` along its normal, centred at ``offset`` — one tile
per [y, x] plane (the leading axes are tiled).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage
from stages.optics import sampling
from stages.optics._validate import pitch_pair
from stages.optics.propagate import METHODS, propagate, propagate_tilted


@dataclass(frozen=True)
class Params:
    """Parameters of the ``propagate`` stage (SI units).

    distance : m, z of the target plane relative to the input plane (< 0: back).
    method : {"rs", "asm", "fourier_shift", "fresnel"} (see stages.optics.propagate).
    padding : FFT size / field size (>= 2 for rs).
    offset : (x0, y0) m, lateral centre of the target grid (rs, fourier_shift).
    tilt : (about_x, about_y) rad, rotation of the target plane, applied first.
    dtype : output precision.
    """

    distance: float = 0.0
    method: str = "rs"
    padding: float = 2.0
    offset: tuple = (0.0, 0.0)
    tilt: tuple = (0.0, 0.0)
    dtype: str = "complex64"

    def __post_init__(self):
        object.__setattr__(self, "offset", tuple(float(v) for v in self.offset))
        object.__setattr__(self, "tilt", tuple(float(v) for v in self.tilt))
        if self.method not in METHODS:
            raise ValueError(f"propagate.params.method={self.method!r} must be one of {METHODS}")
        if self.dtype not in ("complex64", "complex128"):
            raise ValueError(f"propagate.params.dtype={self.dtype!r} must be complex64 or complex128")
        if len(self.offset) != 2 or len(self.tilt) != 2:
            raise ValueError("propagate.params.offset and .tilt must be pairs [x0, y0] / [about_x, about_y]")
        if self.padding < 1:
            raise ValueError(f"propagate.params.padding={self.padding!r} must be >= 1")


def _wavelengths(attrs, shape):
    if "pitch" not in attrs or "wavelengths" not in attrs:
        raise ValueError("propagate: the input node needs attrs 'pitch' and 'wavelengths' (metres)")
    wl = [float(w) for w in np.atleast_1d(attrs["wavelengths"])]
    n_c = shape[-3] if len(shape) >= 3 else 1
    if len(wl) != n_c:
        raise ValueError(
            f"propagate: attrs wavelengths has {len(wl)} entries but the field has {n_c} "
            f"wavelength planes (axis -3 of shape {tuple(shape)})")
    return wl


def _check_sampling(attrs, shape, params):
    """Refuse, before any tile runs, a grid that cannot carry the propagation."""
    pitch = pitch_pair(attrs["pitch"]) if "pitch" in attrs else None
    for wavelength in _wavelengths(attrs, shape):
        padded = sampling.padded_shape(shape[-2:], params.padding, method=params.method)
        if not params.distance and not any(params.offset):
            continue
        if params.method == "rs":
            sampling.check_rs(shape[-2:], pitch, wavelength, params.distance, params.offset)
        elif params.method == "fourier_shift":
            sampling.check_fourier_shift(shape[-2:], padded, pitch, wavelength, params.distance,
                                         params.offset, params.padding)


def plan(inputs, params: Params) -> Plan:
    """One tile per [y, x] plane; output attrs are the input's with the new plane's z/centre."""
    node = inputs["field"]
    if "field" not in node.arrays:
        raise ValueError(f"propagate: input has arrays {sorted(node.arrays)}, needs 'field'")
    arr = node.arrays["field"]
    shape = tuple(arr.shape)
    if len(shape) < 2:
        raise ValueError(f"propagate: field must be [..., y, x]; got shape {shape}")
    _check_sampling(node.attrs, shape, params)
    lead = shape[:-2]
    attrs = dict(node.attrs)
    attrs["z"] = float(attrs.get("z", 0.0)) + params.distance
    cx, cy = attrs.get("center", (0.0, 0.0))
    attrs["center"] = [float(cx) + params.offset[0], float(cy) + params.offset[1]]
    if any(params.tilt):
        attrs["tilt"] = list(params.tilt)
    spec = ArraySpec(shape=shape, dtype=params.dtype, chunks=(1,) * len(lead) + shape[-2:],
                     kind="wavefield", tile_axes=tuple(range(len(lead))))
    return Plan(arrays={"field": spec}, tiles=lead, attrs=attrs)


def kernel(tile, inputs, params: Params) -> dict:
    """Propagate the tile's one [y, x] plane with its wavelength."""
    node = inputs["field"]
    arr = node.arrays["field"]
    wl = _wavelengths(node.attrs, arr.shape)
    index = tile.index
    plane = np.asarray(arr[index] if index else arr[...])
    wavelength = wl[index[-1]] if len(arr.shape) >= 3 else wl[0]
    pitch = node.attrs["pitch"]
    out = plane.astype(params.dtype)
    if any(params.tilt):
        out = propagate_tilted(out, pitch=pitch, wavelength=wavelength, rotation=params.tilt,
                               padding=max(params.padding, 1.0), dtype=params.dtype)
    if params.distance or any(params.offset):
        out = propagate(out, pitch=pitch, wavelength=wavelength, distance=params.distance,
                        method=params.method, padding=params.padding, offset=params.offset,
                        dtype=params.dtype)
    return {"field": out.reshape(tile.shape("field"))}


STAGE = Stage(
    name="propagate",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    inputs=(Input("field"),),
    description="Propagate a wavefield to a parallel, offset or tilted plane "
                "(RS, ASM, Fourier shift, Fresnel)",
)
