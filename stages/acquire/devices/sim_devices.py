"""Behaviour of the simulated devices behind the Modbus registers.

The register memory is laid out from ``data_schema/modbus_registers.json``
(read-only registers refuse writes with exception 2, values outside a
register's range with exception 3, as a careful device firmware would).
Slow work (rendering a frame, loading a mask) runs in an executor thread so
the server keeps answering: the device shows BUSY meanwhile.
"""

from __future__ import annotations

import asyncio
import functools
import logging
from pathlib import Path

import numpy as np

from .registers import RegisterRangeError, frame_checksum, load_register_map, to_words
from .rig import Rig
from .sim_optics import SimulatedOptics

LOG = logging.getLogger(__name__)


def mask_path(directory, number: int) -> Path:
    """File of flash mask ``number`` in the flash's MASK_DIR."""
    return Path(directory) / f"mask_{int(number):05d}.png"


def frame_path(directory, number: int, fmt: str) -> Path:
    """File of camera frame ``number`` (``fmt`` "png16" or "dng") in FRAME_DIR."""
    return Path(directory) / f"frame_{int(number):05d}.{'dng' if fmt == 'dng' else 'png'}"


class SimulatedDevices:
    """Register memory and behaviour of the ToF camera, flash unit and colour camera."""

    def __init__(self, scene, *, frame_dir, seed: int = 0, rig: Rig = Rig(), **optics):
        self.map = load_register_map()
        self.frame_dir = Path(frame_dir)
        self.seed = int(seed)
        self.optics = SimulatedOptics(scene, rig=rig, **optics)
        self.rig = rig
        self.mask = None          # loaded LCD mask, float (h, w) or (h, w, 3) in [0, 1]
        self.regs: dict[str, list] = {}
        self.loop = None
        self._tasks: set = set()

    # --- layout ---------------------------------------------------------------------------

    def _initial(self, dev: str, name: str) -> list[int]:
        reg = self.map[dev][name]
        preset = {("tof", "WIDTH"): self.rig.tof_resolution[1], ("tof", "HEIGHT"): self.rig.tof_resolution[0],
                  ("tof", "FOCAL_LENGTH_PX"): self.rig.tof_focal_length_px,
                  ("flash", "MASK_WIDTH"): self.rig.flash_resolution[1],
                  ("flash", "MASK_HEIGHT"): self.rig.flash_resolution[0],
                  ("flash", "FOCAL_LENGTH_PX"): self.rig.flash_focal_length_px,
                  ("camera", "RESPONSE_GAMMA"): self.optics.response_gamma,
                  ("flash", "MASK_DIR"): str(self.frame_dir), ("camera", "FRAME_DIR"): str(self.frame_dir)}
        if name == "STATUS":  # the flash starts charged, the camera ready
            on = {"flash": ("CHARGED",), "camera": ("READY",)}.get(dev, ())
            preset[dev, name] = sum(1 << reg.bits[b] for b in on)
        value = preset.get((dev, name), reg.default)
        if value is None:
            return [0] * reg.width
        if reg.type == "string":
            return reg.encode(value)
        return to_words(int(round(float(value) / reg.scale)), reg.type)

    def sim_devices(self, action) -> list:
        """pymodbus SimDevice objects; ``action(device_name, ...)`` is the request hook."""
        from pymodbus.simulator import DataType, SimData, SimDevice

        out = []
        for dev, dmap in self.map.items():
            data = []
            for name, reg in dmap.registers.items():
                data.append(SimData(reg.address, values=self._initial(dev, name), datatype=DataType.REGISTERS,
                                    readonly=not reg.writable))
            for block in dmap.blocks.values():
                data.append(SimData(block.address, count=block.count, values=0, datatype=DataType.REGISTERS,
                                    readonly=True))
            out.append(SimDevice(id=dmap.device_id, simdata=data, action=functools.partial(action, dev)))
        return out

    def attach(self, server, loop) -> None:
        """Hold references to the live register lists of the running server."""
        self.loop = loop
        for dev, dmap in self.map.items():
            start, _, registers, _ = server.context.devices[dmap.device_id].block["x"]
            if start != 0:
                raise RuntimeError(f"{dev}: register memory must start at address 0")
            self.regs[dev] = registers

    # --- register helpers -----------------------------------------------------------------

    def get(self, dev: str, name: str):
        reg = self.map[dev][name]
        return reg.decode(self.regs[dev][reg.address:reg.address + reg.width])

    def set(self, dev: str, name: str, value) -> None:
        reg = self.map[dev][name]
        if reg.type == "string":
            words = reg.encode(value)
        else:
            words = to_words(int(round(float(value) / reg.scale)), reg.type)
        self.regs[dev][reg.address:reg.address + reg.width] = words

    def set_bits(self, dev: str, **bits) -> None:
        reg = self.map[dev]["STATUS"]
        word = self.regs[dev][reg.address]
        for name, on in bits.items():
            mask = 1 << reg.bits[name]
            word = word | mask if on else word & ~mask
        self.regs[dev][reg.address] = word

    def _spawn(self, coro) -> None:
        task = asyncio.ensure_future(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    # --- writes ---------------------------------------------------------------------------

    async def on_write(self, dev: str, address: int, values: list[int], log: list):
        """Validate a write like firmware would, then act on it; a Modbus exception code or None."""
        from pymodbus.constants import ExcCodes

        dmap = self.map[dev]
        touched = [r for r in dmap.registers.values()
                   if r.address < address + len(values) and address < r.address + r.width]
        for reg in touched:
            if reg.address < address or reg.address + reg.width > address + len(values):
                return ExcCodes.ILLEGAL_ADDRESS  # partial write of a multi-register value
            value = reg.decode(values[reg.address - address:reg.address - address + reg.width])
            try:
                if reg.type != "string":
                    reg.encode(value)
            except RegisterRangeError:
                return ExcCodes.ILLEGAL_VALUE
            log.append((dev, reg.name, value))
        for reg in touched:
            value = reg.decode(values[reg.address - address:reg.address - address + reg.width])
            handler = getattr(self, f"_on_{dev}_{reg.name.lower()}", None)
            if handler is not None:
                handler(value)
        return None

    def _on_tof_trigger(self, _value):
        self.set_bits("tof", READY=False, BUSY=True)
        self._spawn(self._acquire_tof_later())

    async def _acquire_tof_later(self):
        try:
            await self.loop.run_in_executor(None, self.optics.tof_truth)  # warm the geometry cache
            self.acquire_tof()
        except Exception:
            LOG.exception("simulated ToF camera: acquisition failed")
            self.set_bits("tof", ERROR=True, BUSY=False)
            raise

    def acquire_tof(self) -> None:
        """Integrate a new ToF frame into the data blocks (frame counter + 1, new checksum)."""
        self.set_bits("tof", ERROR=False)
        counter = (int(self.get("tof", "FRAME_COUNTER")) + 1) & 0xFFFF
        rng = np.random.default_rng([self.seed, counter])
        frame = self.optics.tof_frame(rng=rng, modulation_frequency=float(self.get("tof", "MODULATION_FREQUENCY")),
                                      exposure=float(self.get("tof", "EXPOSURE")))
        b_depth, b_amp = self.map["tof"].blocks["DEPTH"], self.map["tof"].blocks["AMPLITUDE"]
        depth = np.clip(np.rint(frame.depth / b_depth.scale), 0, 0xFFFF).astype(np.uint16).ravel()
        amp = np.clip(np.rint(frame.amplitude / b_amp.scale), 0, 0xFFFF).astype(np.uint16).ravel()
        regs = self.regs["tof"]
        regs[b_depth.address:b_depth.address + b_depth.count] = depth.tolist()
        regs[b_amp.address:b_amp.address + b_amp.count] = amp.tolist()
        self.set("tof", "CHECKSUM", frame_checksum(depth, amp))
        self.set("tof", "FRAME_COUNTER", counter)
        self.set_bits("tof", READY=True, BUSY=False)

    def _on_flash_mask_load(self, _value):
        self.set_bits("flash", MASK_LOADED=False)
        self._spawn(self._load_mask(int(self.get("flash", "MASK_NUMBER"))))

    async def _load_mask(self, number: int):
        from stages.imageio import ImageFileError, read_image

        path = mask_path(self.frame_dir, number)
        try:
            mask = await self.loop.run_in_executor(None, read_image, path)
        except ImageFileError:
            self.set_bits("flash", ERROR=True, MASK_LOADED=False)
            return
        if mask.shape[:2] != tuple(self.rig.flash_resolution):
            self.set_bits("flash", ERROR=True, MASK_LOADED=False)
            return
        self.mask = (mask[..., 0] if mask.shape[2] == 1 else mask[..., :3]).astype(np.float64)
        self.set("flash", "LOADED_MASK", number)
        self.set_bits("flash", ERROR=False, MASK_LOADED=True)

    def _on_flash_arm(self, value):
        self.set_bits("flash", ARMED=bool(value))

    def _on_flash_fire(self, _value):
        self.set("flash", "FIRE_COUNTER", (int(self.get("flash", "FIRE_COUNTER")) + 1) & 0xFFFF)

    def _on_camera_capture(self, _value):
        self.set_bits("camera", READY=False, BUSY=True, FRAME_READY=False)
        settings = {n: self.get("camera", n) for n in self.map["camera"].registers
                    if n not in ("STATUS", "CAPTURE", "FRAME_DIR")}
        armed = bool(int(self.get("flash", "STATUS")) & 1 << self.map["flash"]["STATUS"].bits["ARMED"])
        flash = {"armed": armed, "mask": self.mask if armed else None,
                 "power": float(self.get("flash", "MAX_POWER"))}
        if armed:
            self._on_flash_fire(1)
        self._spawn(self._capture(settings, flash))

    async def _capture(self, settings: dict, flash: dict):
        number = (int(settings["FRAME_NUMBER"]) + 1) & 0xFFFF
        fmt = {v: k for k, v in self.map["camera"]["FORMAT"].enum.items()}[int(settings["FORMAT"])]
        try:
            await self.loop.run_in_executor(None, self._render_frame, settings, flash, number, fmt)
        except Exception:
            LOG.exception("simulated colour camera: capture failed")
            self.set_bits("camera", ERROR=True, BUSY=False, READY=True)
            raise
        self.set("camera", "FRAME_NUMBER", number)
        self.set_bits("camera", ERROR=False, BUSY=False, READY=True, FRAME_READY=True)

    def _render_frame(self, s: dict, flash: dict, number: int, fmt: str) -> None:
        from stages.imageio import write_image

        w, h, f = int(s["WIDTH"]), int(s["HEIGHT"]), float(s["FOCAL_LENGTH_PX"])
        pp = ((w - 1) / 2 + float(s["SENSOR_SHIFT_X"]), (h - 1) / 2 + float(s["SENSOR_SHIFT_Y"]))
        cam = self.rig.camera("camera", position=(float(s["POSITION_X"]), float(s["POSITION_Y"]), 0.0),
                              focal_length_px=f, resolution=(h, w), principal_point=pp)
        mask = flash["mask"]
        if flash["armed"] and mask is None:
            mask = np.ones(self.rig.flash_resolution)  # armed without a mask: the plain flash
        e = self.optics.colour_exposure(cam, exposure=float(s["EXPOSURE"]), flash_mask=mask,
                                        flash_power=flash["power"], flash=flash["armed"])
        path = frame_path(self.frame_dir, number, fmt)
        if fmt == "dng":
            from stages.acquire.dng import write_dng

            write_dng(path, bayer_rggb(e))
        else:
            write_image(path, self.optics.response(e).astype(np.float32), bits=16)


def bayer_rggb(exposure) -> np.ndarray:
    """Linear exposure (h, w, 3) -> 16-bit RGGB mosaic (h, w) uint16, saturated at 65535."""
    e = np.clip(np.asarray(exposure, dtype=np.float64), 0.0, 1.0)
    raw = np.empty(e.shape[:2])
    raw[0::2, 0::2] = e[0::2, 0::2, 0]
    raw[0::2, 1::2] = e[0::2, 1::2, 1]
    raw[1::2, 0::2] = e[1::2, 0::2, 1]
    raw[1::2, 1::2] = e[1::2, 1::2, 2]
    return np.rint(raw * 65535).astype(np.uint16)
