"""The stage contract: what a stage module declares and what the engine gives it.

Every stage module declares one module-level ``STAGE = Stage(...)``. The
engine (``pipeline/``) reads it; the stage never imports the engine, zarr or
dask. A stage is three things:

* ``params`` — a frozen dataclass with a default for every field. Its JSON
  Schema lives in ``data_schema/params/<name>.schema.json``; lengths there
  carry ``"x-unit": "m"`` (angles ``"x-unit": "rad"``) so the engine converts
  ``"633 nm"`` or ``"30 deg"`` to SI floats before validation and hashing.
* ``plan(inputs, params) -> Plan`` — output array specs and the tile grid,
  computed from the inputs' metadata (attrs, shapes) without heavy work.
* ``kernel(tile, inputs, params) -> dict[str, ndarray]`` — one tile of every
  output array, pure and deterministic (seeds are parameters).

Tiles
-----
The plan's ``tiles`` is the shape of the tile grid, e.g. ``(4, 4)``. Every
output array names, in ``tile_axes``, the array axis split along each tile
grid dimension; its chunk along that axis is the tile size and the number of
chunks along it must equal the grid's size; every other axis is one chunk.
So a tile is exactly one chunk of every output array, and no two tiles share
a chunk. A plan with ``tiles == ()`` has one tile covering every array.

Inputs
------
``inputs`` maps each declared input name to a :class:`NodeView`-like object
with ``attrs`` (the upstream node's attrs, a dict) and ``arrays`` (a mapping
from array name to a read-only lazy array: ``.shape``, ``.dtype``,
``.chunks``, ``.attrs`` and ``__getitem__`` with slices returning numpy).
Kernels slice only what they need. Tests pass :class:`NodeView` objects built
from plain numpy arrays.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

class ExternalFault(RuntimeError):
    """A failure outside the code and the user's data: a device that stopped answering.

    A kernel raises it (or a subclass) after its own retries are spent. The
    engine reports it in one line, stores nothing for the tile, and the next
    run tries again.
    """


#: How an array is stored; the engine picks the codec from it.
ARRAY_KINDS = ("wavefield", "image", "depth", "data")


@dataclass(frozen=True)
class ArraySpec:
    """One output array of a node.

    Parameters
    ----------
    shape, chunks : tuple of int
        Array shape and chunk shape (``chunks[a] == shape[a]`` on every axis
        not in ``tile_axes``).
    dtype : str
        NumPy dtype name, e.g. ``"complex64"``, ``"float32"``.
    kind : {"wavefield", "image", "depth", "data"}
        Storage kind: wavefields are stored uncompressed (they compress only
        ~1.1x), images and depth maps compressed.
    tile_axes : tuple of int
        The array axis split along each tile-grid dimension, in grid order.
    attrs : dict
        JSON-serialisable metadata stored with the array (units: SI).
    fill_value : scalar
        Value of never-written elements.
    """

    shape: tuple[int, ...]
    dtype: str
    chunks: tuple[int, ...]
    kind: str = "data"
    tile_axes: tuple[int, ...] = ()
    attrs: dict = field(default_factory=dict)
    fill_value: Any = 0

    def __post_init__(self):
        object.__setattr__(self, "shape", tuple(int(n) for n in self.shape))
        object.__setattr__(self, "chunks", tuple(int(n) for n in self.chunks))
        object.__setattr__(self, "tile_axes", tuple(int(a) for a in self.tile_axes))
        object.__setattr__(self, "dtype", np.dtype(self.dtype).name)
        if self.kind not in ARRAY_KINDS:
            raise ValueError(f"ArraySpec.kind {self.kind!r} must be one of {ARRAY_KINDS}")


@dataclass(frozen=True)
class Plan:
    """Output arrays of a node, its tile grid and node-level attrs."""

    arrays: dict[str, ArraySpec]
    tiles: tuple[int, ...] = ()
    attrs: dict = field(default_factory=dict)

    def tile_indices(self):
        """All tile indices of the grid, in C order."""
        return list(np.ndindex(*self.tiles)) if self.tiles else [()]

    def tile(self, index: tuple[int, ...]) -> "Tile":
        """The :class:`Tile` at ``index``: each array's region as slices."""
        index = tuple(int(i) for i in index)
        if len(index) != len(self.tiles) or any(not 0 <= i < n for i, n in zip(index, self.tiles)):
            raise IndexError(f"tile {index} outside the grid {self.tiles}")
        regions = {}
        for name, spec in self.arrays.items():
            sl = [slice(0, n) for n in spec.shape]
            for grid_dim, axis in enumerate(spec.tile_axes):
                c = spec.chunks[axis]
                i = index[grid_dim]
                sl[axis] = slice(i * c, min((i + 1) * c, spec.shape[axis]))
            regions[name] = tuple(sl)
        return Tile(index=index, regions=regions, grid=self.tiles, attrs=self.attrs)

    def alignment_errors(self) -> list[str]:
        """Reasons why some array is not exactly one chunk per tile (empty if aligned)."""
        errors = []
        for name, spec in self.arrays.items():
            if len(spec.shape) != len(spec.chunks):
                errors.append(f"array {name!r}: shape {spec.shape} and chunks {spec.chunks} differ in rank")
                continue
            if len(spec.tile_axes) != len(self.tiles):
                errors.append(
                    f"array {name!r}: tile_axes {spec.tile_axes} must name one axis per tile-grid "
                    f"dimension {self.tiles}")
                continue
            for axis in range(len(spec.shape)):
                if axis in spec.tile_axes:
                    n_tiles = self.tiles[spec.tile_axes.index(axis)]
                    n_chunks = math.ceil(spec.shape[axis] / max(spec.chunks[axis], 1))
                    if n_chunks != n_tiles:
                        errors.append(
                            f"array {name!r}: axis {axis} has {n_chunks} chunks of {spec.chunks[axis]} "
                            f"but the tile grid has {n_tiles} tiles along it")
                elif spec.chunks[axis] != spec.shape[axis]:
                    errors.append(
                        f"array {name!r}: axis {axis} is not a tile axis, so its chunk "
                        f"({spec.chunks[axis]}) must be the whole axis ({spec.shape[axis]})")
        return errors


@dataclass(frozen=True)
class Tile:
    """One tile: its grid index and the region it writes in each output array."""

    index: tuple[int, ...]
    regions: dict[str, tuple[slice, ...]]
    grid: tuple[int, ...] = ()
    attrs: dict = field(default_factory=dict)

    def shape(self, name: str) -> tuple[int, ...]:
        """Shape of this tile's block of output array ``name``."""
        return tuple(s.stop - s.start for s in self.regions[name])


@dataclass(frozen=True)
class Input:
    """A declared input slot of a stage (``optional`` ones may be left unwired)."""

    name: str
    optional: bool = False


@dataclass(frozen=True)
class Stage:
    """What a stage module declares as ``STAGE``.

    Parameters
    ----------
    name : str
        Stage name; nodes are stored under ``nodes/<name>/``.
    version : str
        Bumped by hand whenever the stage's results change.
    params : type
        Frozen dataclass of parameters, every field with a default.
    plan, kernel : callable
        See the module docstring.
    inputs : tuple of Input
        Named inputs, wired in the workflow's ``inputs:`` mapping.
    sources : callable, optional
        ``sources(params) -> list[str]``: raw input files read by a source
        stage; the engine hashes their contents into the key.
    hardware : bool
        True for a stage that triggers hardware: the engine keys it by its
        ``capture_id`` parameter, resolving ``"auto"`` to a fresh id for a
        new capture and reusing the id of an unfinished run when resuming.
    capture_id : callable, optional
        ``capture_id(params) -> str | None`` for a hardware stage: a
        deterministic id when the capture is reproducible (a seeded
        simulator), so that runs agree on it; ``None`` when every new capture
        needs a fresh id.
    description : str
        One line for ``holoflow show`` and ``--help``.
    """

    name: str
    version: str
    params: type
    plan: Callable[[Mapping[str, Any], Any], Plan]
    kernel: Callable[[Tile, Mapping[str, Any], Any], dict]
    inputs: tuple[Input, ...] = ()
    sources: Callable[[Any], list] | None = None
    hardware: bool = False
    capture_id: Callable[[Any], str | None] | None = None
    description: str = ""

    def __post_init__(self):
        if not dataclasses.is_dataclass(self.params):
            raise TypeError(f"stage {self.name!r}: params must be a dataclass")
        object.__setattr__(self, "inputs", tuple(
            i if isinstance(i, Input) else Input(i) for i in self.inputs))

    def default_params(self) -> dict:
        """Default parameter values as a plain dict."""
        return dataclasses.asdict(self.params())


class LazyArray:
    """A read-only numpy array with the lazy-array interface kernels expect."""

    def __init__(self, data, chunks=None, attrs=None):
        self._data = np.asarray(data)
        self._data.setflags(write=False)
        self.shape = self._data.shape
        self.dtype = self._data.dtype
        self.chunks = tuple(chunks) if chunks is not None else self.shape
        self.attrs = dict(attrs or {})

    def __getitem__(self, key):
        return np.array(self._data[key])

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self._data, dtype=dtype)


@dataclass
class NodeView:
    """An upstream node as a kernel sees it: attrs and lazily sliced arrays."""

    attrs: dict
    arrays: dict

    @classmethod
    def from_numpy(cls, arrays: Mapping[str, np.ndarray], attrs: Mapping | None = None):
        """Wrap plain numpy arrays (for tests and direct calls)."""
        return cls(dict(attrs or {}), {k: LazyArray(v) for k, v in arrays.items()})


def run_plan(stage: Stage, inputs: Mapping[str, NodeView], params=None) -> NodeView:
    """Evaluate every tile of a stage in memory and return the node it makes.

    For tests and interactive use on small data (the result can feed the next
    stage directly); the engine does the same tile by tile into the store.
    """
    params = stage.params() if params is None else params
    plan = stage.plan(inputs, params)
    errors = plan.alignment_errors()
    if errors:
        raise ValueError(f"stage {stage.name!r}: " + "; ".join(errors))
    out = {name: np.full(spec.shape, spec.fill_value, dtype=spec.dtype) for name, spec in plan.arrays.items()}
    for index in plan.tile_indices():
        tile = plan.tile(index)
        result = stage.kernel(tile, inputs, params)
        for name, region in tile.regions.items():
            out[name][region] = result[name]
    return NodeView(dict(plan.attrs), {
        name: LazyArray(out[name], spec.chunks, spec.attrs) for name, spec in plan.arrays.items()})
