"""Driver of the colour camera: exposure, gantry position, trigger, frame files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .device import Device
from .modbus import DeviceError


class CameraError(DeviceError):
    """The colour camera reported an error or its frame file is unusable."""


class ColourCamera(Device):
    """The colour camera with trigger on a two-axis gantry.

    A frame is too large for Modbus: the camera writes it to FRAME_DIR as
    ``frame_<n>.png`` (16 bit, through the response curve) or ``frame_<n>.dng``
    (linear RGGB raw) and raises FRAME_READY with FRAME_NUMBER = n; the driver
    then reads the file.

    Parameters
    ----------
    link : ModbusLink
    capture_timeout : float
        Longest wait, seconds, for a triggered frame (rendering a 1024x768
        frame of the simulator takes about a second on two cores).
    """

    kind = "camera"

    def __init__(self, link, *, capture_timeout: float = 60.0, poll_interval: float = 0.005):
        super().__init__(link, poll_interval=poll_interval)
        self.capture_timeout = float(capture_timeout)

    def configure(self, *, exposure=None, resolution=None, focal_length_px=None, fmt=None) -> None:
        """Set exposure (s), resolution (h, w), focal length (px), format ("png16"|"dng").

        Every value is range-checked before the first write.
        """
        values = {"EXPOSURE": exposure, "FOCAL_LENGTH_PX": focal_length_px, "FORMAT": fmt}
        if resolution is not None:
            values["HEIGHT"], values["WIDTH"] = (int(n) for n in resolution)
        values = {k: v for k, v in values.items() if v is not None}
        for name, v in values.items():
            self.map[name].encode(v)
        for name, v in values.items():
            self.write(name, v)

    def move_to(self, x: float, y: float, *, sensor_shift=(0.0, 0.0)) -> None:
        """Gantry position (m, world x/y) and lens shift (px, +column, +row); all checked first."""
        values = {"POSITION_X": x, "POSITION_Y": y,
                  "SENSOR_SHIFT_X": sensor_shift[0], "SENSOR_SHIFT_Y": sensor_shift[1]}
        for name, v in values.items():
            self.map[name].encode(v)
        for name, v in values.items():
            self.write(name, v)

    def capture(self, *, linear: bool = True) -> np.ndarray:
        """Expose one frame (an armed flash fires with it) -> RGB (h, w, 3) float32 in [0, 1].

        ``linear``: PNG frames are linearised with the published response curve
        (RESPONSE_GAMMA), values at saturation stay 1; ``False`` returns the
        pixel values z as stored (for recovering the response from an exposure
        series, Sect. 7.5.2). DNG frames are linear either way.
        """
        before = int(self.read("FRAME_NUMBER"))
        self.write("CAPTURE", 1)
        bits = self.map["STATUS"].bits

        def done():
            r = self.read_many("STATUS", "FRAME_NUMBER", "FORMAT")
            status = int(r["STATUS"])
            if status & 1 << bits["ERROR"]:
                raise CameraError(f"camera on {self.link.host}:{self.link.port}: capture failed (ERROR bit)")
            if status & 1 << bits["FRAME_READY"] and int(r["FRAME_NUMBER"]) != before:
                return r
            return None

        r = self.wait_until("colour capture", done, timeout=self.capture_timeout)
        return self.read_frame(int(r["FRAME_NUMBER"]), "dng" if int(r["FORMAT"]) == 1 else "png16", linear=linear)

    def read_frame(self, number: int, fmt: str, *, linear: bool = True) -> np.ndarray:
        """Frame file ``number`` of FRAME_DIR -> RGB (h, w, 3) float32 in [0, 1] (see :meth:`capture`)."""
        from stages.acquire.devices.sim_devices import frame_path

        path = frame_path(Path(self.read("FRAME_DIR")), number, fmt)
        if fmt == "dng":
            return read_dng_linear(path)
        from stages.imageio import ImageFileError, read_image

        try:
            z = read_image(path)
        except ImageFileError as exc:
            raise CameraError(f"camera frame {number}: {exc}") from None
        if not linear:
            return np.clip(z[..., :3], 0.0, 1.0).astype(np.float32)
        gamma = float(self.read("RESPONSE_GAMMA"))
        return (np.clip(z[..., :3], 0.0, 1.0) ** gamma).astype(np.float32)


def read_dng_linear(path) -> np.ndarray:
    """Linear RGB (h, w, 3) float32 of an RGGB DNG: bilinear demosaic of the raw values / white level."""
    try:
        import rawpy

        with rawpy.imread(str(path)) as raw:
            mosaic = raw.raw_image_visible.astype(np.float64)
            white = float(raw.white_level or 65535)
    except Exception as exc:  # noqa: BLE001 - rawpy raises several types
        raise CameraError(f"camera frame {path}: cannot be read as DNG ({exc})") from None
    return demosaic_rggb(mosaic / white)


def demosaic_rggb(mosaic) -> np.ndarray:
    """Bilinear demosaic of an RGGB mosaic (h, w) -> (h, w, 3) float32 (exact on constant colour)."""
    from scipy.ndimage import convolve

    m = np.asarray(mosaic, dtype=np.float64)
    h, w = m.shape
    masks = np.zeros((3, h, w))
    masks[0, 0::2, 0::2] = 1
    masks[1, 0::2, 1::2] = 1
    masks[1, 1::2, 0::2] = 1
    masks[2, 1::2, 1::2] = 1
    k = np.array([[0.25, 0.5, 0.25], [0.5, 1.0, 0.5], [0.25, 0.5, 0.25]])
    out = np.empty((h, w, 3))
    for c in range(3):
        num = convolve(m * masks[c], k, mode="mirror")
        den = convolve(masks[c], k, mode="mirror")
        out[..., c] = num / den
    return out.astype(np.float32)
