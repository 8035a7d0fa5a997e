"""Image files in and out: PNG (8/16 bit), TIFF, EXR through OpenImageIO; PFM; colour maps.

One place for the file formats every source stage and every export uses.
Arrays are (H, W) or (H, W, C) with row 0 at the top of the image, except
where a format's own convention differs (PFM stores the bottom row first;
:func:`read_pfm` and :func:`write_pfm` convert).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

_INTEGER_FORMATS = {8: "uint8", 16: "uint16"}


class ImageFileError(ValueError):
    """An image file that cannot be read or written, with the path in the message."""


def _oiio():
    import OpenImageIO

    return OpenImageIO


def read_image(path, *, dtype="float32") -> np.ndarray:
    """Read an image file into an array of shape (H, W, C).

    Parameters
    ----------
    path : str or Path
        PNG, TIFF, EXR, JPEG or anything else OpenImageIO reads; ``.pfm`` is
        read by :func:`read_pfm`.
    dtype : {"float32", "native"}
        ``"float32"``: integer formats scaled to [0, 1] (8-bit /255, 16-bit
        /65535), float formats as stored. ``"native"``: the stored type.

    Raises
    ------
    ImageFileError
        Missing or unreadable file, naming it.
    """
    path = Path(path)
    if path.suffix.lower() == ".pfm":
        img = read_pfm(path)
        return img[..., None] if img.ndim == 2 else img
    if not path.is_file():
        raise ImageFileError(f"{path}: no such image file")
    oiio = _oiio()
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise ImageFileError(f"{path}: cannot be read as an image ({oiio.geterror()})")
    try:
        spec = inp.spec()
        fmt = str(spec.format)
        native = fmt if fmt in ("uint8", "uint16", "float", "half") else "float"
        data = inp.read_image(0, 0, 0, spec.nchannels, native)
        if data is None:
            raise ImageFileError(f"{path}: pixel data unreadable ({inp.geterror()})")
    finally:
        inp.close()
    data = np.asarray(data)
    if data.ndim == 2:
        data = data[..., None]
    if dtype == "native":
        return data
    if data.dtype == np.uint8:
        return data.astype(np.float32) / 255.0
    if data.dtype == np.uint16:
        return data.astype(np.float32) / 65535.0
    return data.astype(np.float32)


def write_image(path, image, *, bits=None) -> Path:
    """Write an image file atomically (temporary name, then ``os.replace``).

    Parameters
    ----------
    path : str or Path
        Format from the suffix: ``.png``/``.tif`` (integer), ``.exr`` (float32),
        ``.pfm`` (float32, via :func:`write_pfm`), ``.npy``.
    image : ndarray, shape (H, W) or (H, W, C)
        Float images are taken as linear values in [0, 1] for integer formats
        (clipped, rounded); integer arrays are written as they are.
    bits : {8, 16}, optional
        Bit depth for PNG/TIFF; default 8 for uint8 input, else 16.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    image = np.asarray(image)
    tmp = path.with_name(f".{path.name}.partial{os.getpid()}{suffix}")
    try:
        if suffix == ".pfm":
            write_pfm(tmp, image)
        elif suffix == ".npy":
            with open(tmp, "wb") as f:
                np.save(f, image)
                f.flush()
                os.fsync(f.fileno())
        else:
            _write_oiio(tmp, image, suffix, bits)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _write_oiio(path: Path, image: np.ndarray, suffix: str, bits):
    oiio = _oiio()
    if image.ndim == 2:
        # OpenImageIO scrambles 2-D input (DEPENDENCIES.md): always pass (H, W, C).
        image = image[..., None]
    if image.ndim != 3 or image.shape[2] not in (1, 2, 3, 4):
        raise ImageFileError(f"{path}: image shape {image.shape} is not (H, W) or (H, W, C<=4)")
    if suffix in (".exr", ".hdr"):
        data = np.ascontiguousarray(image, dtype=np.float32)
        fmt = "float"
    else:
        if bits is None:
            bits = 8 if image.dtype == np.uint8 else 16
        if bits not in _INTEGER_FORMATS:
            raise ImageFileError(f"{path}: bits={bits} must be 8 or 16")
        target = np.dtype(_INTEGER_FORMATS[bits])
        if np.issubdtype(image.dtype, np.integer):
            data = np.ascontiguousarray(image, dtype=target)
        else:
            top = np.iinfo(target).max
            finite = np.nan_to_num(image.astype(np.float64), nan=0.0, posinf=1.0, neginf=0.0)
            data = np.ascontiguousarray(np.round(np.clip(finite, 0.0, 1.0) * top), dtype=target)
        fmt = _INTEGER_FORMATS[bits]
    h, w, c = data.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise ImageFileError(f"{path}: no writer for this format ({oiio.geterror()})")
    try:
        if not out.open(str(path), spec) or not out.write_image(data):
            raise ImageFileError(f"{path}: write failed ({out.geterror()})")
    finally:
        out.close()


def read_pfm(path) -> np.ndarray:
    """Read a PFM file into float32 (H, W) or (H, W, 3), top row first.

    PFM stores rows bottom first (the HCI benchmark convention); this flips
    them so row 0 is the top of the image, like every other array here.
    """
    path = Path(path)
    if not path.is_file():
        raise ImageFileError(f"{path}: no such PFM file")
    with open(path, "rb") as f:
        header = f.readline().strip()
        if header not in (b"PF", b"Pf"):
            raise ImageFileError(f"{path}: not a PFM file (header {header[:8]!r}, expected PF or Pf)")
        dims = f.readline()
        while dims.startswith(b"#"):
            dims = f.readline()
        m = re.match(rb"^\s*(\d+)\s+(\d+)\s*$", dims)
        if not m:
            raise ImageFileError(f"{path}: malformed PFM size line {dims!r}")
        width, height = int(m.group(1)), int(m.group(2))
        scale = float(f.readline().strip())
        channels = 3 if header == b"PF" else 1
        dtype = "<f4" if scale < 0 else ">f4"
        count = width * height * channels
        data = np.fromfile(f, dtype=dtype, count=count)
    if data.size != count:
        raise ImageFileError(f"{path}: truncated PFM ({data.size} of {count} values)")
    shape = (height, width, 3) if channels == 3 else (height, width)
    return np.ascontiguousarray(data.reshape(shape)[::-1]).astype(np.float32)


def write_pfm(path, image) -> None:
    """Write float32 (H, W) or (H, W, 3) as little-endian PFM, bottom row first."""
    image = np.asarray(image, dtype=np.float32)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[..., 0]
    if image.ndim == 2:
        header = b"Pf"
    elif image.ndim == 3 and image.shape[2] == 3:
        header = b"PF"
    else:
        raise ImageFileError(f"{path}: PFM holds (H, W) or (H, W, 3), not {image.shape}")
    h, w = image.shape[:2]
    with open(path, "wb") as f:
        f.write(header + b"\n" + f"{w} {h}\n".encode() + b"-1.0\n")
        f.write(np.ascontiguousarray(image[::-1]).astype("<f4").tobytes())
        f.flush()
        os.fsync(f.fileno())


def colormap(values, *, vmin=None, vmax=None, invalid=None) -> np.ndarray:
    """Map a scalar field to RGB in [0, 1] with a perceptually ordered palette.

    Parameters
    ----------
    values : ndarray, shape (H, W)
    vmin, vmax : float, optional
        Range mapped to the palette ends; default the 1st and 99th percentile
        of the finite values.
    invalid : ndarray of bool, optional
        Pixels drawn black (NaN and inf always are).

    Returns
    -------
    rgb : ndarray, shape (H, W, 3), float32
        A dark-blue → teal → yellow ramp (monotone in luminance), so that a
        grey-scale print still orders the values.
    """
    values = np.asarray(values, dtype=np.float64)
    bad = ~np.isfinite(values)
    if invalid is not None:
        bad |= np.asarray(invalid, dtype=bool)
    good = values[~bad]
    if vmin is None:
        vmin = float(np.percentile(good, 1)) if good.size else 0.0
    if vmax is None:
        vmax = float(np.percentile(good, 99)) if good.size else 1.0
    span = vmax - vmin if vmax > vmin else 1.0
    t = np.clip((np.where(bad, vmin, values) - vmin) / span, 0.0, 1.0)
    # Anchors of a viridis-like ramp (dark blue, blue, teal, green, yellow).
    anchors = np.array([
        [0.267, 0.005, 0.329], [0.230, 0.322, 0.546], [0.128, 0.567, 0.551],
        [0.369, 0.789, 0.383], [0.993, 0.906, 0.144]])
    pos = np.linspace(0.0, 1.0, len(anchors))
    rgb = np.stack([np.interp(t, pos, anchors[:, c]) for c in range(3)], axis=-1)
    rgb[bad] = 0.0
    return rgb.astype(np.float32)
