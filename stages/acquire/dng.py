"""A minimal DNG writer: one uncompressed 16-bit Bayer (CFA) image, numpy and ``struct`` only.

Enough of TIFF/EP and DNG 1.4 for LibRaw (``rawpy``) to read the mosaic back
bit-exactly with its CFA pattern, black and white levels, white balance
(AsShotNeutral) and colour matrix: the device simulator's raw frames and the
raw light-field reader's tests use it. Thesis Sect. 6.1.2 (light-field
capture with a colour camera).
"""

from __future__ import annotations

import os
import struct
from fractions import Fraction
from pathlib import Path

import numpy as np

#: XYZ (D65) -> linear sRGB; as ColorMatrix1 it makes the camera's RGB linear sRGB.
XYZ_TO_SRGB = ((3.2404542, -1.5371385, -0.4985314),
               (-0.9692660, 1.8760108, 0.0415560),
               (0.0556434, -0.2040259, 1.0572252))

#: LibRaw treats images narrower or lower than this as "not a raw file".
MIN_SIZE = 22

_CFA_COLOURS = {"R": 0, "G": 1, "B": 2}
_BYTE, _ASCII, _SHORT, _LONG, _RATIONAL, _SRATIONAL = 1, 2, 3, 4, 5, 10


def _rational(x, signed=False) -> tuple[int, int]:
    f = Fraction(float(x)).limit_denominator(1_000_000)
    num, den = f.numerator, f.denominator
    limit = 2**31 - 1 if signed else 2**32 - 1
    while abs(num) > limit or den > limit:
        num, den = num // 2, max(den // 2, 1)
    return num, den


def _entry(tag, typ, values):
    if typ == _ASCII:
        data = values.encode("ascii") + b"\0"
        return tag, typ, len(data), data
    values = list(values)
    if typ in (_RATIONAL, _SRATIONAL):
        fmt = "<ii" if typ == _SRATIONAL else "<II"
        data = b"".join(struct.pack(fmt, *_rational(v, typ == _SRATIONAL)) for v in values)
    else:
        fmt = {_BYTE: "<B", _SHORT: "<H", _LONG: "<I"}[typ]
        data = b"".join(struct.pack(fmt, int(v)) for v in values)
    return tag, typ, len(values), data


def write_dng(path, bayer, *, cfa="RGGB", black_level=0, white_level=65535, as_shot_neutral=(1.0, 1.0, 1.0),
              color_matrix=XYZ_TO_SRGB, make="holoflow", model="simulated camera") -> Path:
    """Write a 16-bit Bayer mosaic as an uncompressed DNG, atomically.

    Parameters
    ----------
    path : str or Path
        Output file (``.dng``).
    bayer : ndarray (h, w), uint16
        The raw mosaic, row 0 at the top; h and w even and at least
        :data:`MIN_SIZE` (22, below which LibRaw does not read the file).
    cfa : str
        The 2×2 colour filter pattern in row-major order: "RGGB", "BGGR", "GRBG" or "GBRG".
    black_level, white_level : int
        Raw values of black and of saturation.
    as_shot_neutral : (r, g, b)
        Camera-space raw values of a neutral (white) surface, relative; LibRaw's
        camera white balance multipliers are their inverses (scaled so the
        smallest is 1 when it demosaics with highlight clipping).
    color_matrix : 3×3
        ColorMatrix1 (XYZ → camera RGB, D65 illuminant). The default makes the
        camera space linear sRGB.
    make, model : str
        Camera make and model (UniqueCameraModel is "make model").

    Returns
    -------
    Path
        ``rawpy.imread(path).raw_image_visible`` equals ``bayer``.

    Notes
    -----
    Tags as in the DNG 1.4 specification (Adobe, 2012): a single IFD, one strip,
    PhotometricInterpretation 32803 (CFA).
    """
    path = Path(path)
    bayer = np.asarray(bayer)
    if bayer.ndim != 2 or bayer.dtype != np.uint16:
        raise ValueError(f"bayer: shape {bayer.shape} dtype {bayer.dtype}; expected a 2-D uint16 mosaic")
    h, w = bayer.shape
    if h % 2 or w % 2 or h < MIN_SIZE or w < MIN_SIZE:
        raise ValueError(f"bayer shape {bayer.shape} must have even height and width >= {MIN_SIZE} "
                         "(a 2×2 CFA; LibRaw refuses smaller images)")
    cfa = str(cfa).upper()
    if sorted(cfa) != ["B", "G", "G", "R"] or cfa not in ("RGGB", "BGGR", "GRBG", "GBRG"):
        raise ValueError(f"cfa={cfa!r} must be one of 'RGGB', 'BGGR', 'GRBG', 'GBRG'")
    if not 0 <= black_level < white_level <= 65535:
        raise ValueError(f"black_level={black_level!r}, white_level={white_level!r} must satisfy "
                         "0 <= black_level < white_level <= 65535")
    neutral = [float(x) for x in as_shot_neutral]
    if len(neutral) != 3 or not all(x > 0 for x in neutral):
        raise ValueError(f"as_shot_neutral={as_shot_neutral!r} must be three values > 0")
    matrix = np.asarray(color_matrix, dtype=np.float64)
    if matrix.shape != (3, 3):
        raise ValueError(f"color_matrix has shape {matrix.shape}; expected 3×3")
    pixels = np.ascontiguousarray(bayer, dtype="<u2").tobytes()
    entries = [
        _entry(254, _LONG, [0]),
        _entry(256, _LONG, [w]),
        _entry(257, _LONG, [h]),
        _entry(258, _SHORT, [16]),
        _entry(259, _SHORT, [1]),
        _entry(262, _SHORT, [32803]),
        _entry(271, _ASCII, make),
        _entry(272, _ASCII, model),
        (273, _LONG, 1, None),  # StripOffsets, filled below
        _entry(274, _SHORT, [1]),
        _entry(277, _SHORT, [1]),
        _entry(278, _LONG, [h]),
        _entry(279, _LONG, [len(pixels)]),
        _entry(284, _SHORT, [1]),
        _entry(33421, _SHORT, [2, 2]),
        _entry(33422, _BYTE, [_CFA_COLOURS[c] for c in cfa]),
        _entry(50706, _BYTE, [1, 4, 0, 0]),
        _entry(50707, _BYTE, [1, 1, 0, 0]),
        _entry(50708, _ASCII, f"{make} {model}"),
        _entry(50714, _LONG, [black_level]),
        _entry(50717, _LONG, [white_level]),
        _entry(50721, _SRATIONAL, matrix.ravel()),
        _entry(50728, _RATIONAL, neutral),
        _entry(50778, _SHORT, [21]),
    ]
    ifd_size = 2 + 12 * len(entries) + 4
    extra_at = 8 + ifd_size
    extra = b""
    offsets = {}
    for tag, typ, count, data in entries:
        if data is not None and len(data) > 4:
            offsets[tag] = extra_at + len(extra)
            extra += data + (b"\0" if len(data) % 2 else b"")
    strip_at = extra_at + len(extra)
    ifd = struct.pack("<H", len(entries))
    for tag, typ, count, data in entries:
        if tag == 273:
            data = struct.pack("<I", strip_at)
        field = struct.pack("<I", offsets[tag]) if tag in offsets else data.ljust(4, b"\0")
        ifd += struct.pack("<HHI", tag, typ, count) + field
    ifd += struct.pack("<I", 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.partial{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            f.write(b"II*\0" + struct.pack("<I", 8) + ifd + extra + pixels)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
