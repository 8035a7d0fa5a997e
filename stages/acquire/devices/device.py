"""What every driver shares: named, range-checked register access over a :class:`ModbusLink`."""

from __future__ import annotations

import time

from .modbus import DeviceTimeoutError, ModbusLink
from .registers import DeviceMap, load_register_map


class Device:
    """Base of the drivers: one device (unit id) on a :class:`ModbusLink`.

    Parameters
    ----------
    link : ModbusLink
        The connection (shared by the devices of one server).
    kind : {"tof", "flash", "camera"}
        Which device of the register map.
    poll_interval : float
        Seconds between status polls while waiting for the device.
    """

    kind = ""

    def __init__(self, link: ModbusLink, *, poll_interval: float = 0.002):
        self.link = link
        self.map: DeviceMap = load_register_map()[self.kind]
        self.poll_interval = float(poll_interval)

    @property
    def device_id(self) -> int:
        return self.map.device_id

    def _read_now(self, name: str):
        reg = self.map[name]
        return reg.decode(self.link.read(self.device_id, reg.address, reg.width))

    def read(self, name: str):
        """Value of register ``name`` in SI units (retried as the link's policy says)."""
        return self.link.attempt(f"{self.kind}: read {name}", lambda: self._read_now(name))

    def read_many(self, *names: str) -> dict:
        """Several registers in one read spanning them (one transaction)."""
        regs = [self.map[n] for n in names]
        lo = min(r.address for r in regs)
        hi = max(r.address + r.width for r in regs)

        def op():
            words = self.link.read_block(self.device_id, lo, hi - lo)
            return {r.name: r.decode(words[r.address - lo:r.address - lo + r.width]) for r in regs}

        return self.link.attempt(f"{self.kind}: read {', '.join(names)}", op)

    def write(self, name: str, value) -> None:
        """Write ``value`` (SI units or enum name) to ``name`` after checking its range.

        Raises
        ------
        RegisterRangeError
            Before anything is sent, if ``value`` is outside the documented range.
        ValueError
            If the register is read-only.
        """
        reg = self.map[name]
        if not reg.writable:
            raise ValueError(f"{self.kind}.{name} is read-only")
        words = reg.encode(value)
        self.link.attempt(f"{self.kind}: write {name} = {value}",
                          lambda: self.link.write(self.device_id, reg.address, words))

    def status(self) -> dict[str, bool]:
        """The STATUS bits by name."""
        reg = self.map["STATUS"]
        word = int(self.read("STATUS"))
        return {bit: bool(word >> pos & 1) for bit, pos in reg.bits.items()}

    def wait_until(self, what: str, predicate, *, timeout: float):
        """Poll ``predicate()`` (which reads registers) until it returns a truthy value.

        Raises
        ------
        DeviceTimeoutError
            After ``timeout`` seconds, naming ``what``.
        """
        deadline = time.monotonic() + timeout
        while True:
            result = predicate()
            if result:
                return result
            if time.monotonic() > deadline:
                raise DeviceTimeoutError(
                    f"{self.kind} on {self.link.host}:{self.link.port}: {what} not done "
                    f"within {timeout:g} s")
            time.sleep(self.poll_interval)
