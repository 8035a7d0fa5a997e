"""Exports: arrays of sealed nodes to PNG / TIFF / EXR / PFM / NPY files or an HCI folder.

One export is a mapping (workflow ``exports:`` entry, or ``holoflow export``
options)::

    {array: disparity, to: out/disparity.png, select: [2, 2], colormap: true}

* ``select`` indexes the leading axes (``[2, 2]`` on LF[v, u, t, s, c] picks the
  centre view of a 5x5 grid);
* ``{0}``, ``{1}``, ... in ``to`` iterate over the leading axes left after
  ``select`` (``out/views/view_{0}_{1}.png`` writes one file per view);
* complex arrays are written as ``part``: intensity |U|² (default),
  amplitude |U|, phase arg U (radians), real or imag;
* ``normalize`` scales to [0, 1] (x / max when x >= 0, else (x - min) / (max - min));
* ``colormap`` maps a scalar image to RGB (:func:`stages.imageio.colormap`);
* ``bits`` (8 or 16) sets PNG/TIFF depth (default 8 with a colormap, else 16);
* ``format: hci`` writes ``to`` as a light-field folder with
  :func:`stages.acquire.lightfield.write_hci` (the whole array and the node attrs).

Every file is written atomically, so a reader never sees half an image.
"""

from __future__ import annotations

import os
import re
import uuid
from pathlib import Path

import numpy as np

from stages.imageio import colormap, write_image

from .errors import UserError
from .fsutil import PARTIAL, replace_dir

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".exr", ".pfm")
SUFFIXES = IMAGE_SUFFIXES + (".npy",)
PARTS = ("intensity", "amplitude", "phase", "real", "imag")
_FIELD = re.compile(r"\{(\d+)\}")


def _axes_in(to: str) -> int:
    found = [int(m) for m in _FIELD.findall(to)]
    return max(found) + 1 if found else 0


def check_export(exp: dict, arrays: dict, *, where: str) -> None:
    """Check an export against the node's arrays (name -> object with ``.shape``) before any work."""
    name, to = exp["array"], exp["to"]
    if name not in arrays:
        raise UserError(f"{where}.array: {name!r} is not an array of this stage; its arrays: "
                        f"{', '.join(arrays)}")
    shape = tuple(arrays[name].shape)
    select = list(exp.get("select") or [])
    if len(select) > len(shape):
        raise UserError(f"{where}.select: {select} indexes {len(select)} axes of {name} {shape}")
    for axis, i in enumerate(select):
        if not -shape[axis] <= i < shape[axis]:
            raise UserError(f"{where}.select[{axis}]: index {i} outside axis {axis} of {name} (size {shape[axis]})")
    if exp.get("format") == "hci":
        return
    suffix = Path(to).suffix.lower()
    if suffix not in SUFFIXES:
        raise UserError(f"{where}.to: {to!r} has no known suffix; use one of {', '.join(SUFFIXES)} (or format: hci)")
    rest = shape[len(select) + _axes_in(to):]
    if suffix != ".npy" and not _image_shape(rest, colormapped=bool(exp.get("colormap"))):
        raise UserError(
            f"{where}: {name} {shape} leaves {rest} per file, not an image (H, W) or (H, W, C<=4); "
            f"add select: [...] for the leading axes or {{0}}, {{1}} placeholders in 'to'")


def _image_shape(shape, *, colormapped: bool) -> bool:
    if colormapped:
        return len(shape) == 2 or (len(shape) == 3 and shape[2] == 1)
    return len(shape) == 2 or (len(shape) == 3 and 1 <= shape[2] <= 4)


def to_real(data: np.ndarray, part: str = "intensity") -> np.ndarray:
    """A real array from ``data``: complex arrays by ``part``, real ones as they are."""
    if part not in PARTS:
        raise UserError(f"export part {part!r}: use one of {', '.join(PARTS)}")
    if not np.iscomplexobj(data):
        return data
    return {"intensity": lambda z: np.abs(z) ** 2, "amplitude": np.abs, "phase": np.angle,
            "real": np.real, "imag": np.imag}[part](data).astype(np.float32)


def normalized(data: np.ndarray) -> np.ndarray:
    """``data`` scaled to [0, 1]: x / max when every finite x >= 0, else (x - min) / (max - min)."""
    data = data.astype(np.float32)
    finite = data[np.isfinite(data)]
    if finite.size == 0:
        return data
    lo, hi = float(finite.min()), float(finite.max())
    if lo >= 0:
        return data / hi if hi > 0 else data
    return (data - lo) / (hi - lo) if hi > lo else data - lo


def export_array(array, attrs: dict, exp: dict, *, where: str = "export") -> list[Path]:
    """Write one export of ``array`` (lazy or numpy); returns the files (or folder) written."""
    check_export(exp, {exp["array"]: array}, where=where)
    to, select = exp["to"], tuple(exp.get("select") or ())
    if exp.get("format") == "hci":
        return [_write_hci(Path(to), np.asarray(array[select] if select else array[...]), attrs)]
    data = np.asarray(array[select] if select else array[...])
    n_iter = _axes_in(to)
    written = []
    for index in np.ndindex(*data.shape[:n_iter]):
        path = Path(_FIELD.sub(lambda m: str(index[int(m.group(1))]), to))
        written.append(_write_one(path, data[index], exp))
    return written


def _write_one(path: Path, data: np.ndarray, exp: dict) -> Path:
    data = to_real(data, exp.get("part", "intensity"))
    if exp.get("normalize"):
        data = normalized(data)
    if exp.get("colormap"):
        data = colormap(data[..., 0] if data.ndim == 3 else data)
    bits = exp.get("bits") or (8 if exp.get("colormap") else None)
    if path.suffix.lower() in (".pfm", ".exr"):
        data = data.astype(np.float32)
    elif path.suffix.lower() != ".npy" and data.dtype == np.bool_:
        data = data.astype(np.float32)
    return write_image(path, data, bits=bits)


def _write_hci(path: Path, lightfield: np.ndarray, attrs: dict) -> Path:
    try:
        from stages.acquire.lightfield import write_hci
    except ImportError as exc:
        raise UserError(f"export format hci needs stages.acquire.lightfield.write_hci, which is not "
                        f"available ({exc})") from None
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{uuid.uuid4().hex[:8]}{PARTIAL}")
    write_hci(tmp, lightfield, attrs)
    replace_dir(tmp, path)
    return path


def write_exports(wf, store, resolved, events) -> list[str]:
    """Write every stage's ``exports:`` from its sealed node; returns the paths written.

    Stages whose node is not sealed are skipped (after a failed run, the
    stages that did finish still get their files).
    """
    from .store import SEALED
    from .views import StoredNode

    written = []
    for sid, r in resolved.items():
        path = store.node_path(r.spec.stage.name, r.key)
        if not r.spec.exports or not (path / SEALED).is_file():
            continue
        node = StoredNode(path)
        for i, exp in enumerate(r.spec.exports):
            paths = export_array(node.arrays[exp["array"]], node.attrs, exp, where=f"stages.{sid}.exports[{i}]")
            for p in paths:
                events.emit("export", node=sid, array=exp["array"], path=str(p))
                written.append(os.fspath(p))
    return written
