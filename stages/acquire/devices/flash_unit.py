"""Driver of the spatially adaptive flash unit (SAFU): mask upload, arm, fire."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .device import Device
from .modbus import DeviceError


class FlashUnitError(DeviceError):
    """The flash unit reported an error (e.g. it could not load a mask)."""


class FlashUnit(Device):
    """The SAFU: a flash lamp behind a 1024x768 LCD attenuation mask.

    A mask (transmission in [0, 1] per LCD pixel) is too large for Modbus
    registers: :meth:`load_mask` writes it as a 16-bit PNG into the unit's
    MASK_DIR and tells the unit its number; the unit confirms with
    LOADED_MASK and the MASK_LOADED status bit.

    Parameters
    ----------
    link : ModbusLink
    load_timeout : float
        Longest wait, seconds, for the unit to load a mask.
    """

    kind = "flash"

    def __init__(self, link, *, load_timeout: float = 5.0, poll_interval: float = 0.002):
        super().__init__(link, poll_interval=poll_interval)
        self.load_timeout = float(load_timeout)

    @property
    def resolution(self) -> tuple[int, int]:
        """LCD (height, width) in pixels."""
        r = self.read_many("MASK_WIDTH", "MASK_HEIGHT")
        return int(r["MASK_HEIGHT"]), int(r["MASK_WIDTH"])

    def set_max_power(self, power: float) -> None:
        """Lamp output as a fraction of full power (range-checked before writing)."""
        self.write("MAX_POWER", power)

    def load_mask(self, mask, *, number: int | None = None) -> int:
        """Upload ``mask`` (h, w) (or (h, w, 3) per colour LCD) transmission in [0, 1]; returns its number.

        Raises
        ------
        ValueError
            Wrong shape or values outside [0, 1] (nothing is written).
        FlashUnitError
            The unit could not load the file.
        """
        from stages.acquire.devices.sim_devices import mask_path
        from stages.imageio import write_image

        mask = np.asarray(mask, dtype=np.float32)
        shape = self.resolution
        if mask.shape[:2] != shape or mask.ndim not in (2, 3) or mask.shape[2:] not in ((), (3,)):
            raise ValueError(f"flash mask shape {mask.shape} must be the LCD's (height, width) = {shape}, "
                             f"optionally with 3 colour channels")
        if not np.all(np.isfinite(mask)) or mask.min() < 0 or mask.max() > 1:
            raise ValueError(f"flash mask values must lie in [0, 1] (got {mask.min():g}..{mask.max():g})")
        if number is None:
            number = (int(self.read("LOADED_MASK")) + 1) & 0xFFFF
        self.map["MASK_NUMBER"].encode(number)
        directory = Path(self.read("MASK_DIR"))
        write_image(mask_path(directory, number), mask, bits=16)
        self.write("MASK_NUMBER", number)
        self.write("MASK_LOAD", 1)
        error_bit = 1 << self.map["STATUS"].bits["ERROR"]
        loaded_bit = 1 << self.map["STATUS"].bits["MASK_LOADED"]

        def done():
            r = self.read_many("STATUS", "LOADED_MASK")
            if int(r["STATUS"]) & error_bit:
                raise FlashUnitError(f"flash on {self.link.host}:{self.link.port}: could not load mask "
                                     f"{number} from {directory}")
            return int(r["STATUS"]) & loaded_bit and int(r["LOADED_MASK"]) == number

        self.wait_until(f"loading flash mask {number}", done, timeout=self.load_timeout)
        return number

    def arm(self) -> None:
        """Fire through the loaded mask with every colour-camera exposure until :meth:`disarm`."""
        self.write("ARM", 1)

    def disarm(self) -> None:
        self.write("ARM", 0)

    def fire(self) -> None:
        """Fire once now (test flash)."""
        self.write("FIRE", 1)

    @property
    def fire_count(self) -> int:
        return int(self.read("FIRE_COUNTER"))
