"""Calibration of the colour camera, the ToF camera and the flash unit's projector (Sect. 7.3.2).

Every device is an OpenCV pinhole camera (x right, y down, z along the
optical axis) with camera matrix K, distortion (k1, k2, p1, p2, k3) and
extrinsics (R, t) mapping reference-frame points into its own frame,
X_dev = R X_ref + t. The reference frame is the colour camera's, so the
colour camera has R = I, t = 0.

The ``calibration`` stage stores these as small arrays (device order
:data:`DEVICES`); the acquire stage's reprojection reads them back with
:meth:`Calibration.from_arrays`. Estimation from checkerboard images:
:func:`calibrate_camera`, :func:`calibrate_stereo`, :func:`calibrate_projector`;
test images are rendered exactly by
:func:`stages.acquire.checkerboard.render_plane`.
"""

from __future__ import annotations

import glob
from dataclasses import dataclass, field

import cv2
import numpy as np

from stages.contract import ArraySpec, Plan, Stage

#: Device order of the stored arrays.
DEVICES = ("color", "tof", "flash")

#: World <-> reference: the simulator's colour camera sits at the world origin looking
#: along -z with up +y, so X_ref = FLIP @ X_world (and back).
FLIP = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class DeviceCalibration:
    """One device: K (3, 3) pixels, dist (5,), R (3, 3), t (3,) metres, resolution (h, w), rms (px)."""

    K: np.ndarray
    dist: np.ndarray
    R: np.ndarray
    t: np.ndarray
    resolution: tuple[int, int]
    rms: float = float("nan")

    def __post_init__(self):
        object.__setattr__(self, "K", np.asarray(self.K, np.float64).reshape(3, 3))
        object.__setattr__(self, "dist", np.asarray(self.dist, np.float64).ravel()[:5])
        object.__setattr__(self, "R", np.asarray(self.R, np.float64).reshape(3, 3))
        object.__setattr__(self, "t", np.asarray(self.t, np.float64).reshape(3))
        object.__setattr__(self, "resolution", tuple(int(n) for n in self.resolution))

    @property
    def center(self) -> np.ndarray:
        """Optical centre in the reference frame (m): -R^T t."""
        return -self.R.T @ self.t


@dataclass(frozen=True)
class Calibration:
    """Intrinsics and extrinsics of the colour camera, the ToF camera and the flash (projector)."""

    color: DeviceCalibration
    tof: DeviceCalibration
    flash: DeviceCalibration
    attrs: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> DeviceCalibration:
        if name not in DEVICES:
            raise KeyError(f"unknown device {name!r}; the devices are {DEVICES}")
        return getattr(self, name)

    def relative(self, source: str, target: str):
        """(R, t) mapping ``source``-frame points to ``target``-frame points: X_t = R X_s + t."""
        s, d = self[source], self[target]
        R = d.R @ s.R.T
        return R, d.t - R @ s.t

    def to_arrays(self) -> dict:
        """Arrays of the calibration node: K (3,3,3), dist (3,5), R (3,3,3), t (3,3), resolution (3,2), rms (3,)."""
        devs = [self[n] for n in DEVICES]
        return {"K": np.stack([d.K for d in devs]), "dist": np.stack([d.dist for d in devs]),
                "R": np.stack([d.R for d in devs]), "t": np.stack([d.t for d in devs]),
                "resolution": np.array([d.resolution for d in devs], np.int32),
                "rms": np.array([d.rms for d in devs], np.float64)}

    @classmethod
    def from_arrays(cls, arrays, attrs=None) -> "Calibration":
        """Inverse of :meth:`to_arrays`; ``arrays`` may be a node's lazy arrays."""
        a = {k: np.asarray(arrays[k][...]) for k in ("K", "dist", "R", "t", "resolution", "rms")}
        devs = {n: DeviceCalibration(a["K"][i], a["dist"][i], a["R"][i], a["t"][i], a["resolution"][i],
                                     float(a["rms"][i])) for i, n in enumerate(DEVICES)}
        return cls(**devs, attrs=dict(attrs or {}))

    def camera(self, name: str) -> dict:
        """World-frame pose of a device for ``stages.scene.PinholeCamera``.

        Returns ``{"position", "look_at", "up", "focal_length_px", "resolution" (h, w),
        "principal_point" (cx, cy)}``; world = FLIP @ reference (see :data:`FLIP`).
        """
        d = self[name]
        pos = FLIP @ d.center
        return {"position": tuple(pos), "look_at": tuple(pos + FLIP @ (d.R.T @ [0.0, 0.0, 1.0])),
                "up": tuple(FLIP @ (d.R.T @ [0.0, -1.0, 0.0])), "focal_length_px": float(d.K[0, 0]),
                "resolution": d.resolution, "principal_point": (float(d.K[0, 2]), float(d.K[1, 2]))}


def pinhole(focal_length_px: float, resolution) -> np.ndarray:
    """K of a pinhole with square pixels and the principal point at the image centre ((w-1)/2, (h-1)/2)."""
    h, w = resolution
    return np.array([[focal_length_px, 0, (w - 1) / 2], [0, focal_length_px, (h - 1) / 2], [0, 0, 1]], float)


def device_at(position_world, focal_length_px, resolution) -> DeviceCalibration:
    """An undistorted device at a world position, looking along -z with up +y."""
    t = -FLIP @ np.asarray(position_world, float)
    return DeviceCalibration(pinhole(focal_length_px, resolution), np.zeros(5), np.eye(3), t, resolution)


def default_calibration() -> Calibration:
    """The simulator's known geometry (world frame: colour camera at the origin, looking along -z).

    * colour camera: 640 x 480, f = 560 px (59.5 deg horizontal field), at (0, 0, 0);
    * ToF camera: 176 x 144, f = 190 px (49.7 deg, SwissRanger-like), at (0.04, 0.10, 0) m;
    * flash unit (projector): 1024 x 768, f = 1150 px (48.0 deg), at (0, 0.10, 0) m — on the
      hot shoe, 10 cm above the lens, its lens 4 cm beside the ToF camera's (Sect. 7.3.1).

    All look along -z with up +y and have no distortion.
    """
    return Calibration(color=device_at((0, 0, 0), 560.0, (480, 640)),
                       tof=device_at((0.04, 0.10, 0), 190.0, (144, 176)),
                       flash=device_at((0, 0.10, 0), 1150.0, (768, 1024)),
                       attrs={"source": "default"})


class CalibrationError(ValueError):
    """A calibration image or image set that cannot be used, with the reason and what to do."""


def board_points(pattern_size, square_size) -> np.ndarray:
    """Inner corners of a printed checkerboard in its own frame (m): (nx*ny, 3), x fastest, z = 0."""
    nx, ny = (int(n) for n in pattern_size)
    j, i = np.mgrid[0:ny, 0:nx]
    return np.stack([i.ravel() * square_size, j.ravel() * square_size, np.zeros(nx * ny)], -1).astype(np.float32)


def projector_corners(pattern_size, square_px, resolution) -> np.ndarray:
    """Inner corners (u, v) of the projected checkerboard, centred in the projector image: (nx*ny, 2)."""
    nx, ny = (int(n) for n in pattern_size)
    h, w = resolution
    j, i = np.mgrid[0:ny, 0:nx]
    u = (w - 1) / 2 + (i.ravel() - (nx - 1) / 2) * square_px
    v = (h - 1) / 2 + (j.ravel() - (ny - 1) / 2) * square_px
    return np.stack([u, v], -1).astype(np.float32)


def find_corners(image, pattern_size) -> np.ndarray:
    """Sub-pixel inner corners (nx*ny, 2) of a checkerboard in a grey image, first corner top-left.

    Raises
    ------
    CalibrationError
        If the pattern is not found.
    """
    img = np.asarray(image, np.float64)
    lo, hi = np.percentile(img, 1), np.percentile(img, 99)
    img8 = np.clip((img - lo) / max(hi - lo, 1e-12) * 255, 0, 255).astype(np.uint8)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    ok, c = cv2.findChessboardCorners(img8, tuple(int(n) for n in pattern_size), flags=flags)
    if not ok:
        raise CalibrationError(f"no {pattern_size[0]}x{pattern_size[1]} checkerboard found in a "
                               f"{img.shape[1]}x{img.shape[0]} image; check pattern_size and that the "
                               "whole board is in view")
    c = c.reshape(-1, 2)
    spacing = np.median(np.linalg.norm(np.diff(c[: int(pattern_size[0])], axis=0), axis=1))
    win = int(np.clip(spacing * 0.4, 2, 10))
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    c = cv2.cornerSubPix(img.astype(np.float32), c[:, None, :].copy(), (win, win), (-1, -1), crit).reshape(-1, 2)
    if c[0].sum() > c[-1].sum():
        c = c[::-1].copy()
    return c


def calibrate_camera(images, *, pattern_size=(9, 6), square_size=0.025, distortion: bool = True):
    """Intrinsics and distortion of a camera from checkerboard images.

    Parameters
    ----------
    images : sequence of ndarray (h, w) or (h, w, C)
        At least three views of the board at different orientations (the thesis uses six).
    pattern_size : (nx, ny)
        Inner corners per row and column.
    square_size : float
        Side of a printed square (m).
    distortion : bool
        Estimate the distortion (k1, k2, p1, p2, k3); False fixes it at zero
        (rectified images).

    Returns
    -------
    device : DeviceCalibration
        K, dist, R = I, t = 0 (its own frame), resolution, rms = RMS reprojection error (px).
    poses : list of (R, t)
        Board pose in each view, X_cam = R X_board + t.
    corners : list of ndarray (nx*ny, 2)
        Detected corners per view.
    """
    images = [np.asarray(im) for im in images]
    if len(images) < 3:
        raise CalibrationError(f"calibrate_camera needs at least 3 checkerboard images, got {len(images)}")
    grey = [im.mean(-1) if im.ndim == 3 else im for im in images]
    h, w = grey[0].shape
    corners = []
    for i, g in enumerate(grey):
        try:
            corners.append(find_corners(g, pattern_size))
        except CalibrationError as e:
            raise CalibrationError(f"checkerboard image {i}: {e}") from None
    obj = board_points(pattern_size, square_size)
    flags = 0 if distortion else (cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3
                                  | cv2.CALIB_ZERO_TANGENT_DIST)
    rms, K, dist, rv, tv = cv2.calibrateCamera([obj] * len(corners), [c[:, None, :] for c in corners],
                                               (w, h), None, None, flags=flags)
    poses = [(cv2.Rodrigues(r)[0], np.ravel(tt)) for r, tt in zip(rv, tv)]
    return DeviceCalibration(K, dist.ravel()[:5], np.eye(3), np.zeros(3), (h, w), float(rms)), poses, corners


def calibrate_stereo(object_points, points_a, points_b, dev_a: DeviceCalibration, dev_b: DeviceCalibration):
    """Pose of device b relative to device a from corresponding views (intrinsics fixed).

    Returns
    -------
    R, t, rms : X_b = R X_a + t (m), and the RMS reprojection error (px) over both devices.
    """
    rms, _, _, _, _, R, T, _, _ = cv2.stereoCalibrate(
        [np.asarray(o, np.float32) for o in object_points], [np.asarray(p, np.float32)[:, None] for p in points_a],
        [np.asarray(p, np.float32)[:, None] for p in points_b], dev_a.K, dev_a.dist, dev_b.K, dev_b.dist,
        (dev_a.resolution[1], dev_a.resolution[0]), flags=cv2.CALIB_FIX_INTRINSIC)
    return R, T.ravel(), float(rms)


def split_channels(image, *, printed_channel="red", projected_channel="blue"):
    """The printed and the projected pattern of a colour-split calibration image (two grey images)."""
    idx = {"red": 0, "green": 1, "blue": 2}
    for name, ch in (("printed_channel", printed_channel), ("projected_channel", projected_channel)):
        if ch not in idx:
            raise ValueError(f"{name} = {ch!r} must be one of {tuple(idx)}")
    im = np.asarray(image)
    if im.ndim != 3 or im.shape[2] < 3:
        raise CalibrationError(f"a colour-split calibration image must be RGB (h, w, 3), got shape {im.shape}")
    return im[..., idx[printed_channel]], im[..., idx[projected_channel]]


def calibrate_projector(split_images, camera: DeviceCalibration, *, pattern_size=(9, 6), square_size=0.025,
                        projector_pattern_size=(8, 5), projector_square_px=100.0, projector_resolution=(768, 1024),
                        printed_channel="red", projected_channel="blue") -> DeviceCalibration:
    """The flash unit's projector from colour-split checkerboard images (one per plane position).

    Parameters
    ----------
    split_images : sequence of ndarray (h, w, 3)
        Camera images of the plane carrying the printed board with the projected board on top.
    camera : DeviceCalibration
        The camera that took them (intrinsics and its pose in the reference frame).

    Returns
    -------
    DeviceCalibration
        Projector K, dist, pose in the reference frame, resolution, rms = RMS
        reprojection error in projector pixels.

    Notes
    -----
    Sect. 7.3.2. The printed board gives the plane's pose in each image
    (solvePnP); the projected corners, seen in the other channel, are cast
    onto that plane, which gives their 3-D positions; the projector is then
    calibrated as an inverse camera (its corner pixels are known) and its
    pose relative to the camera found by cv2.stereoCalibrate. At least three
    plane positions with different tilts are needed for the intrinsics: the
    thesis's two positions [SM02] suffice only when the intrinsics are known.
    """
    if len(split_images) < 3:
        raise CalibrationError(f"calibrate_projector needs at least 3 plane positions, got {len(split_images)}")
    obj = board_points(pattern_size, square_size)
    pc = projector_corners(projector_pattern_size, projector_square_px, projector_resolution)
    objs, cam_pts = [], []
    for im in split_images:
        printed, projected = split_channels(im, printed_channel=printed_channel, projected_channel=projected_channel)
        c_print = find_corners(printed, pattern_size)
        c_proj = find_corners(projected, projector_pattern_size)
        ok, rv, tv = cv2.solvePnP(obj, c_print, camera.K, camera.dist)
        Rb, tb = cv2.Rodrigues(rv)[0], tv.ravel()
        xy = cv2.undistortPoints(c_proj[:, None, :].astype(np.float64), camera.K, camera.dist).reshape(-1, 2)
        d = np.concatenate([xy, np.ones((len(xy), 1))], 1)
        lam = (Rb[:, 2] @ tb) / (d @ Rb[:, 2])
        on_board = (d * lam[:, None] - tb) @ Rb
        on_board[:, 2] = 0.0
        objs.append(on_board.astype(np.float32))
        cam_pts.append(c_proj)
    ph, pw = projector_resolution
    rms, Kp, dp, _, _ = cv2.calibrateCamera(objs, [pc[:, None, :]] * len(objs), (pw, ph), None, None)
    proj = DeviceCalibration(Kp, dp.ravel()[:5], np.eye(3), np.zeros(3), (ph, pw), float(rms))
    R, t, _ = calibrate_stereo(objs, cam_pts, [pc] * len(objs), camera, proj)
    return DeviceCalibration(Kp, proj.dist, R @ camera.R, R @ camera.t + t, (ph, pw), float(rms))


def calibrate_from_files(params) -> Calibration:
    """The whole Sect. 7.3.2 calibration from the image files named in the stage's params.

    ``color_images`` and ``tof_images`` are taken pairwise at the same board
    poses (ToF: amplitude images, where the board is visible in the infrared);
    ``split_images`` are colour-split images taken by the colour camera.
    """
    from stages.imageio import read_image  # noqa: PLC0415

    color_files, tof_files, split_files = (_files(p) for p in (params.color_images, params.tof_images,
                                                                params.split_images))
    if len(color_files) != len(tof_files):
        raise CalibrationError(f"calibration: {len(color_files)} colour and {len(tof_files)} ToF images; "
                               "they must be pairs taken at the same board poses")
    kw = {"pattern_size": params.pattern_size, "square_size": params.square_size}
    color, _, c_corners = calibrate_camera([read_image(f) for f in color_files], **kw)
    tof, _, t_corners = calibrate_camera([read_image(f) for f in tof_files], **kw)
    obj = board_points(params.pattern_size, params.square_size)
    R, t, _ = calibrate_stereo([obj] * len(c_corners), c_corners, t_corners, color, tof)
    tof = DeviceCalibration(tof.K, tof.dist, R, t, tof.resolution, tof.rms)
    flash = calibrate_projector([read_image(f) for f in split_files], color, **kw,
                                projector_pattern_size=params.projector_pattern_size,
                                projector_square_px=params.projector_square_px,
                                projector_resolution=params.projector_resolution,
                                printed_channel=params.printed_channel, projected_channel=params.projected_channel)
    return Calibration(color=color, tof=tof, flash=flash, attrs={"source": "images"})

# --------------------------------------------------------------------------- the stage

@dataclass(frozen=True)
class Params:
    """Parameters of the ``calibration`` stage (see ``data_schema/params/calibration.schema.json``)."""

    source: str = "default"
    color_images: tuple = ()
    tof_images: tuple = ()
    split_images: tuple = ()
    pattern_size: tuple = (9, 6)
    square_size: float = 0.025
    projector_pattern_size: tuple = (8, 5)
    projector_square_px: float = 100.0
    projector_resolution: tuple = (768, 1024)
    printed_channel: str = "red"
    projected_channel: str = "blue"

    def __post_init__(self):
        for name in ("color_images", "tof_images", "split_images", "pattern_size",
                     "projector_pattern_size", "projector_resolution"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.source not in ("default", "images"):
            raise ValueError(f"calibration.source = {self.source!r} must be 'default' or 'images'")


def _files(patterns):
    out = []
    for p in patterns:
        hits = sorted(glob.glob(p))
        if not hits:
            raise ValueError(f"calibration: no image matches {p!r}; give existing paths or glob patterns")
        out += hits
    return out


def _sources(params):
    if params.source == "default":
        return []
    return _files(params.color_images) + _files(params.tof_images) + _files(params.split_images)


def _plan(inputs, params):
    shapes = {"K": (3, 3, 3), "dist": (3, 5), "R": (3, 3, 3), "t": (3, 3), "resolution": (3, 2), "rms": (3,)}
    dtypes = {"resolution": "int32"}
    arrays = {k: ArraySpec(s, dtypes.get(k, "float64"), s, kind="data") for k, s in shapes.items()}
    return Plan(arrays, attrs={"devices": list(DEVICES), "source": params.source,
                               "reference": "colour camera, OpenCV frame (x right, y down, z forward)",
                               "extrinsics": "X_device = R X_reference + t (metres)"})


def _kernel(tile, inputs, params):
    if params.source == "default":
        return default_calibration().to_arrays()
    return calibrate_from_files(params).to_arrays()


STAGE = Stage(name="calibration", version="1", params=Params, plan=_plan, kernel=_kernel,
              sources=_sources, description="ToF, colour camera and flash-projector calibration (Sect. 7.3.2)")
