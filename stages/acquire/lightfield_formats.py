"""Light-field file formats: the HCI benchmark layout, image folders with a YAML sidecar, camera raw frames.

Every reader returns LF[v, u, t, s, c] float32 linear RGB in [0, 1] with the
light-field attrs of the team brief (grid, resolution, baseline, focal length
in pixels, focus distance, disparity range; SI units). The ``lightfield``
source stage (:mod:`stages.acquire.lightfield`) reads the same layouts one
view per tile.

Layouts
-------
hci
    ``input_Cam000.png`` … (8-bit sRGB, row-major: file k is view
    (k // nu, k % nu)), ``parameters.cfg`` and optionally
    ``gt_disp_lowres.pfm`` (centre-view disparity) or per-view
    ``gt_disp_lowres_Cam000.pfm`` … (Honauer et al. 2016,
    doi:10.1007/978-3-319-54187-7_2).
folder / raw
    Images (PNG 8/16 bit, TIFF, EXR, PFM) or camera raw frames (DNG, CR2,
    NEF, … through rawpy) plus a sidecar ``lightfield.yaml``::

        grid: [9, 9]              # view rows, columns (required)
        order: row-major          # or column-major: how the file list maps to views
        files: [a.png, b.png]     # optional; default every image/raw file, natural sort
        baseline: 10 mm           # camera spacing (number = metres, or "<number> <m|cm|mm|um>")
        focal_length_px: 500
        focus_distance: 2 m       # depth of zero disparity
        disparity_range: [-2, 2]  # or depth_range: [near, far]
        encoding: srgb            # srgb | linear; default srgb for 8/16-bit files, linear for float

    View (v, u) of row-major order is the camera at x = (u − uc)·b,
    y = −(v − vc)·b (u to the right, v downwards), as everywhere in holoflow.
"""

from __future__ import annotations

import configparser
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stages.imageio import ImageFileError, read_image, read_pfm, write_image, write_pfm
from stages.scene.lightfield import lightfield_attrs
from stages.units import parse_quantity

SIDECAR_NAMES = ("lightfield.yaml", "lightfield.yml")
IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".exr", ".pfm", ".jpg", ".jpeg")
RAW_SUFFIXES = (".dng", ".cr2", ".cr3", ".nef", ".arw", ".raf", ".orf", ".rw2", ".pef", ".srw", ".raw")
DEMOSAIC = ("linear", "vng", "ppg", "ahd", "dcb", "dht", "aahd")
#: Sensor width written to parameters.cfg by :func:`write_hci` (the HCI scenes' value), mm.
HCI_SENSOR_MM = 35.0


class LightFieldFileError(ValueError):
    """A light-field file or folder that cannot be read: the message names the file and what was expected."""


@dataclass
class LightField:
    """A light field read from files.

    Attributes
    ----------
    lightfield : ndarray (nv, nu, h, w, c) float32
        Linear RGB (c = 3) or grey (c = 1) in [0, 1].
    attrs : dict
        Light-field node attrs (SI units).
    disparity : ndarray (nv, nu, h, w) float32 or None
        Ground-truth disparity (pixels per view step, HCI sign), NaN for
        views without it (the HCI layout usually gives the centre view only).
    files : list of Path
        Every file read.
    """

    lightfield: np.ndarray
    attrs: dict
    disparity: np.ndarray | None = None
    files: list = field(default_factory=list)


@dataclass
class Layout:
    """Where a light field's files are and what they mean (read without decoding pixels)."""

    format: str
    views: list
    grid: tuple
    camera: dict
    disparity_range: tuple | None
    encoding: str | None = None
    disparity_files: dict = field(default_factory=dict)
    meta_files: list = field(default_factory=list)
    resolution: tuple | None = None

    @property
    def files(self) -> list:
        return list(self.meta_files) + list(self.views) + list(self.disparity_files.values())


def srgb_to_linear(x):
    """IEC 61966-2-1 sRGB decoding of values in [0, 1]."""
    x = np.asarray(x, dtype=np.float32)
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb(x):
    """IEC 61966-2-1 sRGB encoding of linear values in [0, 1]."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def _length(value, what, source):
    """A length from a sidecar: a number (metres) or a string "<number> <unit>"."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    try:
        return parse_quantity(str(value), "m", where=f"{source}: {what}")
    except ValueError as exc:
        raise LightFieldFileError(str(exc)) from None


def _natural_key(path: Path):
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", path.name)]


def _disparity_range_from(cam, disparity_range, depth_range, source):
    if disparity_range is not None:
        lo, hi = (float(d) for d in disparity_range)
    elif depth_range is not None:
        near, far = (_length(z, "depth_range", source) for z in depth_range)
        fb, zf = cam["focal_length_px"] * cam["baseline"], cam["focus_distance"]
        lo, hi = sorted((fb * (1 / far - 1 / zf), fb * (1 / near - 1 / zf)))
    else:
        raise LightFieldFileError(f"{source}: give disparity_range [min, max] (px per view step) or "
                                  "depth_range [near, far] (metres)")
    if not lo <= hi:
        raise LightFieldFileError(f"{source}: disparity range [{lo}, {hi}] must have min <= max")
    return lo, hi


def hci_layout(path) -> Layout:
    """The files and camera parameters of an HCI benchmark folder."""
    path = Path(path)
    cfg_path = path / "parameters.cfg"
    if not cfg_path.is_file():
        raise LightFieldFileError(f"{cfg_path}: missing; an HCI light field folder holds parameters.cfg")
    parser = configparser.ConfigParser()
    try:
        parser.read(cfg_path)
        intr, extr = parser["intrinsics"], parser["extrinsics"]
        w, h = int(intr["image_resolution_x_px"]), int(intr["image_resolution_y_px"])
        nu, nv = int(extr["num_cams_x"]), int(extr["num_cams_y"])
        f_px = float(intr["focal_length_mm"]) / float(intr["sensor_size_mm"]) * max(w, h)
        camera = {"baseline": float(extr["baseline_mm"]) * 1e-3, "focal_length_px": f_px,
                  "focus_distance": float(extr["focus_distance_m"])}
        meta = parser["meta"] if parser.has_section("meta") else {}
        drange = (float(meta["disp_min"]), float(meta["disp_max"])) if "disp_min" in meta else None
    except (configparser.Error, KeyError, ValueError, UnicodeDecodeError) as exc:
        raise LightFieldFileError(f"{cfg_path}: not a valid HCI parameters.cfg ({exc!r}); expected sections "
                                  "[intrinsics] image_resolution_x_px, image_resolution_y_px, focal_length_mm, "
                                  "sensor_size_mm and [extrinsics] num_cams_x, num_cams_y, baseline_mm, "
                                  "focus_distance_m") from None
    views = [path / f"input_Cam{k:03d}.png" for k in range(nu * nv)]
    missing = [p.name for p in views if not p.is_file()]
    if missing:
        raise LightFieldFileError(f"{path}: {len(missing)} of {nu * nv} views missing ({', '.join(missing[:4])}"
                                  f"{' …' if len(missing) > 4 else ''}); parameters.cfg says {nv}×{nu} views")
    per_view = {k: path / f"gt_disp_lowres_Cam{k:03d}.pfm" for k in range(nu * nv)}
    if all(p.is_file() for p in per_view.values()):
        disp = per_view
    elif (path / "gt_disp_lowres.pfm").is_file():
        disp = {(nv // 2) * nu + nu // 2: path / "gt_disp_lowres.pfm"}
    else:
        disp = {}
    return Layout("hci", views, (nv, nu), camera, drange, "srgb", disp, [cfg_path], (h, w))


def folder_layout(path, format="auto") -> Layout:
    """The files and camera parameters of a folder with a ``lightfield.yaml`` sidecar."""
    import yaml

    path = Path(path)
    sidecar = next((path / n for n in SIDECAR_NAMES if (path / n).is_file()), None)
    if sidecar is None:
        raise LightFieldFileError(f"{path}: no {SIDECAR_NAMES[0]} sidecar (grid, order, baseline, "
                                  "focal_length_px, focus_distance, disparity_range)")
    try:
        spec = yaml.safe_load(sidecar.read_text()) or {}
    except yaml.YAMLError as exc:
        raise LightFieldFileError(f"{sidecar}: not valid YAML ({exc})") from None
    known = {"grid", "order", "files", "baseline", "focal_length_px", "focus_distance", "disparity_range",
             "depth_range", "encoding"}
    if not isinstance(spec, dict):
        raise LightFieldFileError(f"{sidecar}: holds {spec!r}; expected a mapping with keys {sorted(known)}")
    if set(spec) - known:
        raise LightFieldFileError(f"{sidecar}: unknown keys {sorted(set(spec) - known)}; allowed: {sorted(known)}")
    for key in ("grid", "baseline", "focal_length_px", "focus_distance"):
        if key not in spec:
            raise LightFieldFileError(f"{sidecar}: missing required key {key!r}")
    try:
        nv, nu = (int(n) for n in spec["grid"])
    except (TypeError, ValueError):
        nv = nu = 0
    if nv < 1 or nu < 1:
        raise LightFieldFileError(f"{sidecar}: grid={spec['grid']!r} must be [rows, columns] >= 1")
    order = spec.get("order", "row-major")
    if order not in ("row-major", "column-major"):
        raise LightFieldFileError(f"{sidecar}: order={order!r} must be 'row-major' or 'column-major'")
    encoding = spec.get("encoding")
    if encoding not in (None, "srgb", "linear"):
        raise LightFieldFileError(f"{sidecar}: encoding={encoding!r} must be 'srgb' or 'linear'")
    try:
        f_px = float(spec["focal_length_px"])
    except (TypeError, ValueError):
        raise LightFieldFileError(f"{sidecar}: focal_length_px={spec['focal_length_px']!r} must be a number "
                                  "(pixels)") from None
    camera = {"baseline": _length(spec["baseline"], "baseline", sidecar), "focal_length_px": f_px,
              "focus_distance": _length(spec["focus_distance"], "focus_distance", sidecar)}
    for key, value in camera.items():
        if not value > 0:
            raise LightFieldFileError(f"{sidecar}: {key}={value!r} must be > 0")
    suffixes = {"folder": IMAGE_SUFFIXES, "raw": RAW_SUFFIXES}.get(format, IMAGE_SUFFIXES + RAW_SUFFIXES)
    if "files" in spec:
        views = [path / str(name) for name in spec["files"]]
    else:
        views = sorted((p for p in path.iterdir() if p.suffix.lower() in suffixes and p.is_file()), key=_natural_key)
    kinds = {"raw" if p.suffix.lower() in RAW_SUFFIXES else "folder" for p in views}
    if len(kinds) > 1:
        raise LightFieldFileError(f"{path}: mixes raw frames and images; use one kind of file per light field")
    fmt = kinds.pop() if kinds else ("raw" if format == "raw" else "folder")
    if format in ("folder", "raw") and fmt != format:
        raise LightFieldFileError(f"{path}: format {format!r} expected, but the views are {fmt} files")
    if len(views) != nv * nu:
        raise LightFieldFileError(f"{path}: {len(views)} view files found, but {sidecar.name} says grid "
                                  f"{nv}×{nu} = {nv * nu} views")
    missing = [p.name for p in views if not p.is_file()]
    if missing:
        raise LightFieldFileError(f"{path}: view files listed in {sidecar.name} are missing: {missing[:4]}")
    if order == "column-major":
        views = [views[u * nv + v] for v in range(nv) for u in range(nu)]
    drange = _disparity_range_from(camera, spec.get("disparity_range"), spec.get("depth_range"), sidecar)
    return Layout(fmt, views, (nv, nu), camera, drange, encoding, {}, [sidecar])


def layout(path, format="auto") -> Layout:
    """Detect (``format="auto"``) or check the layout of a light-field folder."""
    path = Path(path)
    if not path.is_dir():
        raise LightFieldFileError(f"{path}: no such light-field folder")
    if format not in ("auto", "hci", "folder", "raw"):
        raise LightFieldFileError(f"format={format!r} must be one of 'auto', 'hci', 'folder', 'raw'")
    if format == "hci" or (format == "auto" and (path / "parameters.cfg").is_file()):
        return hci_layout(path)
    return folder_layout(path, format)


def _raw_postprocess_args(demosaic, white_balance, color_space):
    import rawpy

    if demosaic not in DEMOSAIC:
        raise ValueError(f"demosaic={demosaic!r} must be one of {DEMOSAIC}")
    args = dict(demosaic_algorithm=getattr(rawpy.DemosaicAlgorithm, demosaic.upper()), gamma=(1, 1),
                no_auto_bright=True, output_bps=16, user_flip=0, adjust_maximum_thr=0.0,
                highlight_mode=rawpy.HighlightMode.Clip)
    if white_balance == "camera":
        args["use_camera_wb"] = True
    elif white_balance == "auto":
        args["use_auto_wb"] = True
    elif white_balance == "none":
        args["user_wb"] = [1.0, 1.0, 1.0, 1.0]
    else:
        wb = [float(x) for x in np.atleast_1d(white_balance)] if not isinstance(white_balance, str) else []
        if len(wb) != 3 or not all(x > 0 for x in wb):
            raise ValueError(f"white_balance={white_balance!r} must be 'camera', 'auto', 'none' or three "
                             "multipliers [r, g, b] > 0")
        args["user_wb"] = [wb[0], wb[1], wb[2], wb[1]]
    if color_space not in ("srgb", "raw"):
        raise ValueError(f"color_space={color_space!r} must be 'srgb' (linear sRGB primaries) or 'raw' (camera RGB)")
    args["output_color"] = rawpy.ColorSpace.sRGB if color_space == "srgb" else rawpy.ColorSpace.raw
    return args


def read_view(lay: Layout, k: int, *, raw_args=None, expected=None) -> np.ndarray:
    """View file ``k`` (row-major index) as (h, w, c) float32 linear, checked against ``expected`` (h, w[, c])."""
    path = lay.views[k]
    if lay.format == "raw":
        import rawpy

        try:
            with rawpy.imread(str(path)) as raw:
                img = raw.postprocess(**raw_args).astype(np.float32) / 65535.0
        except Exception as exc:  # noqa: BLE001 - LibRaw raises many types
            raise LightFieldFileError(f"{path}: cannot be read as a camera raw frame ({exc})") from None
    else:
        try:
            native = read_image(path, dtype="native")
        except ImageFileError as exc:
            raise LightFieldFileError(f"{exc}; expected view {k} of the {lay.grid[0]}×{lay.grid[1]} grid") from None
        integer = np.issubdtype(native.dtype, np.integer)
        img = native.astype(np.float32) / np.float32(np.iinfo(native.dtype).max) if integer else native.astype(
            np.float32)
        if (lay.encoding or ("srgb" if integer else "linear")) == "srgb":
            img = srgb_to_linear(img)
    if img.shape[2] in (2, 4):
        img = img[..., :-1]  # drop alpha
    if expected is not None and img.shape[:len(expected)] != tuple(expected):
        raise LightFieldFileError(f"{path}: view is {img.shape[0]}×{img.shape[1]} pixels with {img.shape[2]} "
                                  f"channels, expected {'×'.join(str(n) for n in expected[:2])} pixels"
                                  f"{f' with {expected[2]} channels' if len(expected) > 2 else ''} like view 0 "
                                  f"({lay.views[0].name})")
    return img


def read_disparity(lay: Layout, k: int, expected) -> np.ndarray | None:
    """Ground-truth disparity of view ``k`` (h, w) float32, or None if the layout has none for it."""
    path = lay.disparity_files.get(k)
    if path is None:
        return None
    try:
        d = read_pfm(path)
    except ImageFileError as exc:
        raise LightFieldFileError(str(exc)) from None
    if d.shape != tuple(expected):
        raise LightFieldFileError(f"{path}: disparity map is {d.shape}, expected {tuple(expected)} like the views")
    return d


def load(lay: Layout, *, raw_args=None) -> LightField:
    """Read every view (and ground truth) of a layout."""
    nv, nu = lay.grid
    first = read_view(lay, 0, raw_args=raw_args)
    h, w, c = first.shape
    lf = np.empty((nv, nu, h, w, c), dtype=np.float32)
    lf[0, 0] = first
    for k in range(1, nv * nu):
        lf[k // nu, k % nu] = read_view(lay, k, raw_args=raw_args, expected=(h, w, c))
    disparity = None
    if lay.disparity_files:
        disparity = np.full((nv, nu, h, w), np.nan, dtype=np.float32)
        for k in lay.disparity_files:
            disparity[k // nu, k % nu] = read_disparity(lay, k, (h, w))
    drange = lay.disparity_range
    if drange is None:
        if disparity is None:
            raise LightFieldFileError(f"{lay.meta_files[0]}: no disparity range ([meta] disp_min, disp_max) "
                                      "and no ground-truth disparity to take it from")
        drange = (float(np.nanmin(disparity)), float(np.nanmax(disparity)))
    attrs = lightfield_attrs(grid=(nv, nu), resolution=(h, w), disparity_range=drange, channels=c,
                             format=lay.format, **lay.camera)
    return LightField(lf, attrs, disparity, lay.files)


def read_hci(path) -> LightField:
    """Read an HCI 4D light field benchmark folder (see the module docstring).

    Notes
    -----
    f_px = focal_length_mm / sensor_size_mm · max(width, height) and the
    baseline in metres, as in the benchmark's disparity ↔ depth conversion
    Z = b·f·W·Z_f / (d·Z_f·S + b·f·W), i.e. d = f_px·b·(1/Z − 1/Z_f). The
    PNGs are 8-bit sRGB-encoded renderings; they are decoded to linear RGB.
    """
    lay = layout(path, "hci")
    expected = lay.resolution
    lf = load(lay)
    if lf.lightfield.shape[2:4] != tuple(expected):
        raise LightFieldFileError(f"{lay.views[0]}: view is {'×'.join(map(str, lf.lightfield.shape[2:4]))}, "
                                  "parameters.cfg says "
                                  f"{expected[0]}×{expected[1]} (image_resolution_y_px × image_resolution_x_px)")
    return lf


def read_folder(path) -> LightField:
    """Read a folder of images with a ``lightfield.yaml`` sidecar (see the module docstring)."""
    return load(layout(path, "folder"))


def read_raw(paths, *, grid, baseline, focal_length_px, focus_distance, disparity_range, demosaic="ahd",
             white_balance="camera", color_space="srgb") -> LightField:
    """Read camera raw frames (one per view, row-major) through rawpy.

    Parameters
    ----------
    paths : sequence of path
        Raw files (DNG, CR2, NEF, …), view (v, u) at index v·nu + u.
    grid : (nv, nu)
    baseline, focal_length_px, focus_distance : float
        Metres, pixels, metres.
    disparity_range : (min, max)
        Pixels per view step.
    demosaic : {"linear", "vng", "ppg", "ahd", "dcb", "dht", "aahd"}
        LibRaw demosaic algorithm.
    white_balance : {"camera", "auto", "none"} or (r, g, b)
        As-shot multipliers, grey-world, none, or explicit multipliers.
    color_space : {"srgb", "raw"}
        Output primaries: linear sRGB (through the file's colour matrix) or camera RGB.

    Notes
    -----
    ``postprocess`` runs with gamma (1, 1), no auto-brightening, 16-bit output,
    no flip, ``adjust_maximum_thr=0`` and clipped highlights, so the output is
    linear in the raw values: (raw − black)/(white − black) × white balance.
    """
    paths = [Path(p) for p in paths]
    nv, nu = (int(n) for n in grid)
    if len(paths) != nv * nu:
        raise LightFieldFileError(f"read_raw: {len(paths)} files for a {nv}×{nu} grid ({nv * nu} expected)")
    for p in paths:
        if not p.is_file():
            raise LightFieldFileError(f"{p}: no such raw file (view {paths.index(p)} of the {nv}×{nu} grid)")
    camera = {"baseline": float(baseline), "focal_length_px": float(focal_length_px),
              "focus_distance": float(focus_distance)}
    lay = Layout("raw", paths, (nv, nu), camera, tuple(float(d) for d in disparity_range))
    return load(lay, raw_args=_raw_postprocess_args(demosaic, white_balance, color_space))


def write_hci(path, lightfield, attrs, disparity=None) -> Path:
    """Write a light field as an HCI benchmark folder (created; it must not exist or be empty).

    Parameters
    ----------
    path : str or Path
        Folder to create.
    lightfield : ndarray (nv, nu, h, w, c)
        Linear RGB (or grey) in [0, 1]; written as 8-bit sRGB PNGs ``input_Cam%03d.png``.
    attrs : dict
        Light-field attrs (grid, baseline, focal_length_px, focus_distance, disparity_range).
    disparity : ndarray (h, w) or (nv, nu, h, w), optional
        Centre-view disparity (``gt_disp_lowres.pfm``) or every view's
        (also ``gt_disp_lowres_Cam%03d.pfm``).

    Notes
    -----
    parameters.cfg gets sensor_size_mm = 35 and focal_length_mm =
    f_px·35/max(w, h), so :func:`read_hci` returns the same f_px.
    """
    path = Path(path)
    lf = np.asarray(lightfield)
    if lf.ndim != 5 or lf.shape[-1] not in (1, 3):
        raise ValueError(f"lightfield shape {lf.shape} must be (nv, nu, h, w, c) with c = 1 or 3")
    for key in ("baseline", "focal_length_px", "focus_distance", "disparity_range"):
        if key not in attrs:
            raise ValueError(f"write_hci: attrs lack {key!r}; light-field attrs carry grid, baseline, "
                             "focal_length_px, focus_distance, disparity_range")
    nv, nu, h, w, _ = lf.shape
    d = None if disparity is None else np.asarray(disparity, dtype=np.float32)
    if d is not None and d.shape not in ((h, w), (nv, nu, h, w)):
        raise ValueError(f"disparity shape {d.shape} must be (h, w) = {(h, w)} or (nv, nu, h, w)")
    if path.exists() and any(path.iterdir()):
        raise ValueError(f"{path}: folder exists and is not empty; write_hci writes a new folder")
    path.mkdir(parents=True, exist_ok=True)
    f_px, (dmin, dmax) = float(attrs["focal_length_px"]), attrs["disparity_range"]
    cfg = configparser.ConfigParser()
    cfg["intrinsics"] = {"focal_length_mm": repr(f_px * HCI_SENSOR_MM / max(w, h)),
                         "image_resolution_x_px": str(w), "image_resolution_y_px": str(h),
                         "sensor_size_mm": repr(HCI_SENSOR_MM), "fstop": "100.0"}
    cfg["extrinsics"] = {"num_cams_x": str(nu), "num_cams_y": str(nv),
                         "baseline_mm": repr(float(attrs["baseline"]) * 1e3),
                         "focus_distance_m": repr(float(attrs["focus_distance"])),
                         "center_cam_x_m": "0.0", "center_cam_y_m": "0.0", "center_cam_z_m": "0.0",
                         "center_cam_rx_rad": "0.0", "center_cam_ry_rad": "0.0", "center_cam_rz_rad": "0.0"}
    cfg["meta"] = {"disp_min": repr(float(dmin)), "disp_max": repr(float(dmax)),
                   "frustum_disp_min": repr(float(dmin)), "frustum_disp_max": repr(float(dmax)),
                   "depth_map_scale": "100.0", "scene": str(attrs.get("scene", "holoflow")),
                   "category": "holoflow", "date": "", "version": "1", "authors": "holoflow", "contact": ""}
    with open(path / "parameters.cfg", "w") as f:
        cfg.write(f)
    for k in range(nv * nu):
        code = np.rint(linear_to_srgb(np.nan_to_num(lf[k // nu, k % nu])) * 255.0).astype(np.uint8)
        write_image(path / f"input_Cam{k:03d}.png", code)
    if disparity is not None:
        if d.ndim == 2:
            write_pfm(path / "gt_disp_lowres.pfm", d)
        else:
            write_pfm(path / "gt_disp_lowres.pfm", d[nv // 2, nu // 2])
            for k in range(nv * nu):
                write_pfm(path / f"gt_disp_lowres_Cam{k:03d}.pfm", d[k // nu, k % nu])
    return path
