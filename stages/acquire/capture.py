"""The ``acquire`` stage: ToF depth, adaptive flash mask and a light field, captured over Modbus.

Thesis ch. 7. One capture is one node: the ToF frame (depth, amplitude),
its filtered depth, the flash-view depth and LCD mask, and the colour
images of a grid of camera positions — a light field LF[v, u, t, s, c] —
all lit by the same adaptive flash (Sect. 7.8.2). ``mode: single-shot``
computes the mask from the ToF frame alone (Sect. 7.4,
:func:`stages.acquire.flash.single_shot_mask`); ``mode: multi-shot`` first
records an exposure series and a flash/no-flash pilot pair at the centre
view (Sect. 7.5, :func:`stages.acquire.multishot.multi_shot_mask`) and
adds their ``pilot_noflash``, ``pilot_flash`` and ``color_depth``. With ``device:
simulated`` the stage starts its own device simulator on a free port of
127.0.0.1 and stops it afterwards; with ``device: modbus`` it connects to
``host:port``. The whole capture is one tile: the hardware fires once per
node. Any device failure raises (after the configured retries), so the
engine stores nothing and the next run captures afresh.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage

MODES = ("single-shot", "multi-shot")
FLASH_MODES = ("adaptive", "plain", "off")
DEVICES = ("simulated", "modbus")
#: Parameters that do not change what a simulated capture records (left out of its capture id).
_NOT_RECORDED = ("capture_id", "host", "port", "timeout", "retries", "backoff", "connections", "capture_timeout")


@dataclass(frozen=True)
class Params:
    """Parameters of ``acquire`` (schema: ``data_schema/params/acquire.schema.json``; SI units).

    Parameters
    ----------
    device : {"simulated", "modbus"}
        ``simulated`` starts a :class:`~stages.acquire.devices.simulator.DeviceSimulator`
        (seeded with ``seed``, serving ``scene``) on a free port for this capture;
        ``modbus`` connects to the rig at ``host``:``port``.
    capture_id : str
        Keys the node; ``"auto"`` is resolved by the engine (see :func:`simulated_capture_id`).
    mode : {"single-shot", "multi-shot"}
        Sect. 7.4 (ToF depth only) or Sect. 7.5 (plus exposure series and pilot pair).
    grid : (nv, nu)
        Light-field camera positions, x = (u - uc) baseline, y = -(v - vc) baseline.
    baseline, focus_distance : float
        Metres; the lens shift puts ``focus_distance`` at zero disparity.
    resolution : (h, w); focal_length_px : float
        Colour camera pixels.
    exposure : float
        Colour exposure time, s (scales the ambient light only; the flash burst is shorter).
    format : {"png16", "dng"}
        Colour frame files.
    flash : {"adaptive", "plain", "off"}
        The Eq. 7.9-7.10 mask, a uniform mask I_sub / 255, or no flash.
    d_off, d_sub : float
        Virtual source position (m, <= 0: behind the flash) and subject distance (m), Eq. 7.9.
    I_sub : float
        Flash intensity at the subject, LCD units 0-255.
    max_power : float
        Lamp output, fraction of full power.
    tof_exposure, modulation_frequency : float
        ToF integration time (s) and f_mod (Hz).
    median_threshold : float
        tau_m (amplitude units), Sect. 7.4.1.
    exposure_series : tuple of float
        Multi-shot: exposure factors of the no-flash series for the camera response.
    depth_range : (near, far)
        Expected scene depth (m), for the ``disparity_range`` attr.
    timeout, retries, backoff : float, int, float
        Modbus link policy (s, attempts after the first, s before the first retry, doubling).
    connections : int
        TCP connections used in parallel for the bulk ToF image reads (1 = one
        request at a time through pymodbus; a device that accepts fewer gets fewer).
    capture_timeout : float
        Longest wait for one ToF or colour frame, s.
    """

    device: str = "simulated"
    host: str = "127.0.0.1"
    port: int = 5020
    capture_id: str = "auto"
    mode: str = "single-shot"
    seed: int = 0
    scene: str = "patches"
    grid: tuple = (1, 1)
    baseline: float = 0.01
    focus_distance: float = 2.0
    resolution: tuple = (480, 640)
    focal_length_px: float = 560.0
    exposure: float = 1.0 / 60.0
    format: str = "png16"
    flash: str = "adaptive"
    d_off: float = -2.0
    d_sub: float = 2.0
    I_sub: float = 128.0
    max_power: float = 1.0
    tof_exposure: float = 0.005
    modulation_frequency: float = 20e6
    median_threshold: float = 40.0
    exposure_series: tuple = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
    depth_range: tuple = (1.0, 7.0)
    timeout: float = 1.0
    retries: int = 3
    backoff: float = 0.05
    connections: int = 4
    capture_timeout: float = 120.0

    def __post_init__(self):
        for name in ("grid", "resolution", "depth_range", "exposure_series"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        _choice("device", self.device, DEVICES)
        _choice("mode", self.mode, MODES)
        _choice("flash", self.flash, FLASH_MODES)
        _choice("format", self.format, ("png16", "dng"))
        if len(self.grid) != 2 or min(self.grid) < 1 or any(int(n) != n for n in self.grid):
            raise ValueError(f"acquire.grid = {list(self.grid)} must be [nv, nu], two integers >= 1")
        if self.mode == "multi-shot" and len(self.exposure_series) < 2:
            raise ValueError(f"acquire.exposure_series = {list(self.exposure_series)} needs at least two "
                             "exposure factors to recover the camera response (multi-shot)")
        if len(self.depth_range) != 2 or not 0 < self.depth_range[0] < self.depth_range[1]:
            raise ValueError(f"acquire.depth_range = {list(self.depth_range)} must be [near, far] metres, "
                             "0 < near < far")
        for name in ("baseline", "focus_distance", "d_sub", "timeout"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0) and not (name == "baseline" and v == 0):
                raise ValueError(f"acquire.{name} = {v!r} must be a positive number of metres/seconds")
        if not (np.isfinite(self.d_off) and self.d_off <= 0):
            raise ValueError(f"acquire.d_off = {self.d_off!r} m must be <= 0 (virtual source behind the flash)")
        if not 0 <= self.I_sub <= 255:
            raise ValueError(f"acquire.I_sub = {self.I_sub!r} must lie in [0, 255] (LCD units)")
        if self.format == "dng" and (len(self.resolution) != 2 or any(n % 2 or n < 22 for n in self.resolution)):
            raise ValueError(f"acquire.resolution = {list(self.resolution)}: DNG frames (format: dng) need an "
                             "even height and width of at least 22 pixels (a whole RGGB mosaic LibRaw reads)")
        if self.device == "simulated":
            from stages.scene import scenes

            if self.scene not in scenes.names():
                raise ValueError(f"acquire.scene = {self.scene!r} is not a named scene; choose one of "
                                 f"{scenes.names()}")
        from stages.acquire.devices.registers import load_register_map

        regs = load_register_map()
        h, w = self.resolution if len(self.resolution) == 2 else (0, 0)
        nv, nu = self.grid
        half = 0.5 * max(nv - 1, nu - 1) * self.baseline
        for dev, reg, value, what in (
                ("camera", "EXPOSURE", self.exposure, "exposure"), ("camera", "HEIGHT", h, "resolution[0]"),
                ("camera", "WIDTH", w, "resolution[1]"), ("camera", "FOCAL_LENGTH_PX", self.focal_length_px,
                                                           "focal_length_px"),
                ("camera", "POSITION_X", half, "grid and baseline (outermost camera position)"),
                ("camera", "SENSOR_SHIFT_X", self.focal_length_px * half / self.focus_distance,
                 "grid, baseline and focus_distance (lens shift of the outermost view)"),
                ("flash", "MAX_POWER", self.max_power, "max_power"),
                ("camera", "EXPOSURE", self.exposure * max(self.exposure_series, default=1.0),
                 "exposure_series (longest exposure)"),
                ("camera", "EXPOSURE", self.exposure * min(self.exposure_series, default=1.0),
                 "exposure_series (shortest exposure)"),
                ("tof", "EXPOSURE", self.tof_exposure, "tof_exposure"),
                ("tof", "MODULATION_FREQUENCY", self.modulation_frequency, "modulation_frequency")):
            try:
                regs[dev][reg].encode(value)
            except ValueError as exc:
                raise ValueError(f"acquire.{what}: {exc}") from None

    def views(self):
        """(v, u, x, y, sensor shift (px, +column), sensor shift (px, +row)) of every view, C order.

        Camera (v, u) sits at x = (u - uc) b, y = -(v - vc) b; the lens shift
        f x / Z_f (columns) and -f y / Z_f (rows) puts the focus plane at zero
        disparity (team brief light-field convention).
        """
        nv, nu = self.grid
        uc, vc = (nu - 1) / 2, (nv - 1) / 2
        f, b, zf = self.focal_length_px, self.baseline, self.focus_distance
        for v in range(nv):
            for u in range(nu):
                x, y = (u - uc) * b, -(v - vc) * b
                yield v, u, x, y, f * x / zf, -f * y / zf


def simulated_capture_id(params: Params) -> str:
    """Capture id of a simulated capture: a hash of everything it records (configuration and seed).

    Two runs against the simulator with the same parameters record the same
    capture, so they may share the id (and node keys); the engine should use
    this instead of a fresh id when ``device == "simulated"`` and
    ``capture_id == "auto"`` (it does, through ``STAGE.capture_id``).
    """
    recorded = {k: v for k, v in dataclasses.asdict(params).items() if k not in _NOT_RECORDED}
    text = json.dumps(recorded, sort_keys=True, default=list, separators=(",", ":"))
    return "sim-" + hashlib.sha256(text.encode()).hexdigest()[:16]


def _choice(name, value, options):
    if value not in options:
        raise ValueError(f"acquire.{name} = {value!r} must be one of {list(options)}")


def _lf_attrs(params: Params) -> dict:
    f, b, zf = params.focal_length_px, params.baseline, params.focus_distance
    near, far = params.depth_range
    return {"grid": list(params.grid), "resolution": list(params.resolution), "baseline": b,
            "focal_length_px": f, "focus_distance": zf,
            "disparity_range": [f * b * (1 / far - 1 / zf), f * b * (1 / near - 1 / zf)], "channels": 3}


def _plan(inputs, params: Params) -> Plan:
    from stages.acquire.devices.registers import load_register_map
    from stages.acquire.devices.rig import Rig
    from stages.acquire.flash import max_compensation_depth

    regs = load_register_map()
    tof_shape = regs["tof"].blocks["DEPTH"].shape
    lcd = (int(regs["flash"]["MASK_HEIGHT"].default), int(regs["flash"]["MASK_WIDTH"].default))
    nv, nu = params.grid
    h, w = params.resolution
    arrays = {
        "tof_depth": ArraySpec(tof_shape, "float32", tof_shape, kind="depth",
                               attrs={"unit": "m", "description": "ToF depth along its optical axis"}),
        "tof_amplitude": ArraySpec(tof_shape, "float32", tof_shape, kind="data", attrs={"unit": "electrons"}),
        "filtered_depth": ArraySpec(tof_shape, "float32", tof_shape, kind="depth",
                                    attrs={"unit": "m", "description": "median (A < tau_m) + JATF, Sect. 7.4.1"}),
        "flash_depth": ArraySpec(lcd, "float32", lcd, kind="depth",
                                 attrs={"unit": "m", "description": "depth in the flash view after edge diffusion"}),
        "mask": ArraySpec(lcd, "float32", lcd, kind="data",
                          attrs={"description": "LCD transmission in [0, 1] the flash fired through"}),
        "lightfield": ArraySpec((nv, nu, h, w, 3), "float32", (nv, nu, h, w, 3), kind="image"),
    }
    i_max = 255.0
    d_cmax = max_compensation_depth(d_off=params.d_off, d_sub=params.d_sub, i_sub=params.I_sub, i_max=i_max)
    attrs = dict(_lf_attrs(params), capture_id=params.capture_id, device=params.device, mode=params.mode,
                 flash=params.flash, d_off=params.d_off, d_sub=params.d_sub, I_sub=params.I_sub,
                 d_cmax=d_cmax if np.isfinite(d_cmax) else None, source="acquire (Modbus devices)",
                 calibration="input node" if inputs.get("calibration") is not None else Rig().as_attrs())
    if params.mode == "multi-shot":
        for name in ("pilot_noflash", "pilot_flash"):
            arrays[name] = ArraySpec((h, w, 3), "float32", (h, w, 3), kind="image",
                                     attrs={"description": "linear pilot image of the centre view (Sect. 7.5)"})
        arrays["color_depth"] = ArraySpec((h, w), "float32", (h, w), kind="depth", attrs={
            "unit": "m", "description": "depth in the centre view after joint bilateral upsampling (Eq. 7.12)"})
    return Plan(arrays, tiles=(), attrs=attrs)


def _kernel(tile, inputs, params: Params) -> dict:
    from stages.acquire.devices.session import capture

    calib = None
    if "calibration" in inputs and inputs["calibration"] is not None:
        from stages.acquire.calibration import Calibration

        node = inputs["calibration"]
        calib = Calibration.from_arrays(node.arrays, node.attrs)
    return capture(params, calibration=calib)


def _reproducible_capture_id(params: Params) -> str | None:
    """The engine's hook: simulated captures are reproducible, hardware ones are not."""
    return simulated_capture_id(params) if params.device == "simulated" else None


STAGE = Stage(name="acquire", version="1", params=Params, plan=_plan, kernel=_kernel,
              inputs=(Input("calibration", optional=True),), hardware=True,
              capture_id=_reproducible_capture_id,
              description="ToF + adaptive flash + colour light field over Modbus (thesis ch. 7)")
