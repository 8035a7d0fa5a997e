"""Stage "compress": non-linear quantization of a hologram at b bits per complex sample (Sect. 6.4).

Input ``hologram`` (``field`` [k, c, y, x]). Each tile (a block of rows) fits its own levels
per (set, channel) — block-adaptive quantization, so no tile needs the whole hologram —
and writes

* ``codes`` [k, c, y, x, 2] uint8/uint16: level indices of the real and imaginary parts
  (the compressed representation, b bits per complex sample);
* ``levels`` [tiles, k, c, 2^(b/2)] float32: each tile's codebook;
* ``field`` [k, c, y, x] complex64: the decoded hologram, so a workflow renders it like any
  other hologram node.

attrs: the input's, plus ``bits``, ``scheme``, ``bits_per_sample_with_codebook``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage
from stages.inverse_ops.quantize import SCHEMES, check_bits, decode, encode, fit_levels


@dataclass(frozen=True)
class Params:
    """b bits per complex sample, quantizer scheme and tile height (rows)."""

    bits: int = 8
    scheme: str = "lloyd"
    rows_per_tile: int = 512

    def __post_init__(self):
        check_bits(self.bits)
        if self.scheme not in SCHEMES:
            raise ValueError(f"compress.scheme={self.scheme!r} must be one of {SCHEMES}")
        if self.rows_per_tile < 1:
            raise ValueError(f"compress.rows_per_tile={self.rows_per_tile} must be >= 1")


def plan(inputs, params) -> Plan:
    holo = inputs["hologram"]
    field = holo.arrays["field"]
    k, c, ny, nx = field.shape
    rows = min(params.rows_per_tile, ny)
    tiles = math.ceil(ny / rows)
    n_levels = 2 ** (params.bits // 2)
    code_dtype = "uint8" if n_levels <= 256 else "uint16"
    overhead = tiles * k * c * n_levels * 32 / (k * c * ny * nx)
    attrs = dict(holo.attrs)
    attrs.update(bits=params.bits, scheme=params.scheme, bits_per_sample_with_codebook=params.bits + overhead)
    return Plan(arrays={
        "field": ArraySpec((k, c, ny, nx), "complex64", (k, c, rows, nx), kind="wavefield", tile_axes=(2,)),
        "codes": ArraySpec((k, c, ny, nx, 2), code_dtype, (k, c, rows, nx, 2), kind="data", tile_axes=(2,)),
        "levels": ArraySpec((tiles, k, c, n_levels), "float32", (1, k, c, n_levels), kind="data", tile_axes=(0,)),
    }, tiles=(tiles,), attrs=attrs)


def kernel(tile, inputs, params):
    field = inputs["hologram"].arrays["field"]
    rows = tile.regions["field"][2]
    block = field[:, :, rows.start:rows.stop, :]
    k, c = block.shape[:2]
    n_levels = 2 ** (params.bits // 2)
    levels = np.zeros((1, k, c, n_levels), np.float32)
    codes = np.zeros(block.shape + (2,), np.uint8 if n_levels <= 256 else np.uint16)
    decoded = np.zeros(block.shape, np.complex64)
    for i in range(k):
        for j in range(c):
            lv = fit_levels(block[i, j], params.bits, scheme=params.scheme)
            levels[0, i, j] = lv
            codes[i, j] = encode(block[i, j], lv)
            decoded[i, j] = decode(codes[i, j], lv)
    return {"field": decoded, "codes": codes, "levels": levels}


STAGE = Stage(
    name="compress",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    inputs=(Input("hologram"),),
    description="Quantize a hologram's complex samples to b bits (Lloyd-Max per tile; Sect. 6.4)",
)
