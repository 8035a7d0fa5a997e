"""The Modbus register map of the rig, read from ``data_schema/modbus_registers.json``.

One description of every register (address, type, unit, scale, range) that
the drivers and the simulator both use: drivers check a value against its
documented range *before* anything is written, and convert raw register
values to SI units; the simulator lays out its memory from the same map.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

#: The register map file (documented there once: units, ranges, scaling).
REGISTER_MAP_PATH = Path(__file__).resolve().parents[3] / "data_schema" / "modbus_registers.json"

#: Most registers one Modbus read may ask for (protocol limit, pymodbus refuses more).
MAX_READ_COUNT = 125
#: Most registers one Modbus write-multiple may carry.
MAX_WRITE_COUNT = 123

_WIDTH = {"uint16": 1, "int16": 1, "uint32": 2, "int32": 2}


class RegisterRangeError(ValueError):
    """A value outside a register's documented range (nothing was written)."""


@dataclass(frozen=True)
class Register:
    """One register (or a 32-bit pair, or a string) of one device.

    ``value = raw * scale`` in SI units (``unit``); ``minimum``/``maximum``
    bound the SI value accepted by :meth:`encode`.
    """

    device: str
    name: str
    address: int
    type: str
    access: str
    scale: float = 1.0
    unit: str = ""
    minimum: float | None = None
    maximum: float | None = None
    default: float | None = None
    count: int = 1
    bits: dict = field(default_factory=dict)
    enum: dict = field(default_factory=dict)
    description: str = ""

    @property
    def width(self) -> int:
        """Number of 16-bit registers it occupies."""
        return self.count if self.type == "string" else _WIDTH[self.type]

    @property
    def writable(self) -> bool:
        return "w" in self.access

    def raw_limits(self) -> tuple[int, int]:
        """Smallest and largest raw integer the register type holds."""
        return {"uint16": (0, 0xFFFF), "int16": (-0x8000, 0x7FFF),
                "uint32": (0, 0xFFFFFFFF), "int32": (-0x80000000, 0x7FFFFFFF)}[self.type]

    def encode(self, value) -> list[int]:
        """SI value (or enum name) -> register words, refusing values out of range.

        Raises
        ------
        RegisterRangeError
            ``value`` outside [minimum, maximum] or not representable, naming
            the register, the value and the accepted range.
        """
        if self.type == "string":
            data = str(value).encode("utf-8")
            if len(data) > 2 * self.count:
                raise RegisterRangeError(
                    f"{self.device}.{self.name}: {value!r} is {len(data)} bytes, at most {2 * self.count} fit")
            data = data.ljust(2 * self.count, b"\0")
            return [int.from_bytes(data[i:i + 2], "big") for i in range(0, len(data), 2)]
        if isinstance(value, str):
            if value not in self.enum:
                raise RegisterRangeError(
                    f"{self.device}.{self.name}: {value!r} is not one of {sorted(self.enum)}")
            value = self.enum[value]
        value = float(value)
        if not np.isfinite(value):
            raise RegisterRangeError(f"{self.device}.{self.name}: {value} is not a finite number")
        lo = self.minimum if self.minimum is not None else self.raw_limits()[0] * self.scale
        hi = self.maximum if self.maximum is not None else self.raw_limits()[1] * self.scale
        tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
        if not lo - tol <= value <= hi + tol:
            unit = f" {self.unit}" if self.unit else ""
            raise RegisterRangeError(
                f"{self.device}.{self.name}: {value:g}{unit} is outside its range "
                f"[{lo:g}, {hi:g}]{unit}; choose a value inside it (see {REGISTER_MAP_PATH.name})")
        raw = int(round(value / self.scale))
        rlo, rhi = self.raw_limits()
        raw = min(max(raw, rlo), rhi)
        return to_words(raw, self.type)

    def decode(self, words) -> float | int | str:
        """Register words -> SI value (ints stay ints when the scale is 1)."""
        if self.type == "string":
            data = b"".join(int(w).to_bytes(2, "big") for w in words)
            return data.rstrip(b"\0").decode("utf-8")
        raw = from_words(words, self.type)
        return raw if self.scale == 1.0 else raw * self.scale


@dataclass(frozen=True)
class Block:
    """A frame-sized run of registers (read in chunks of at most 125)."""

    device: str
    name: str
    address: int
    count: int
    type: str
    scale: float
    unit: str
    shape: tuple[int, ...]
    description: str = ""


@dataclass(frozen=True)
class DeviceMap:
    """All registers and blocks of one device."""

    name: str
    device_id: int
    registers: dict[str, Register]
    blocks: dict[str, Block]
    description: str = ""

    def __getitem__(self, name: str) -> Register:
        try:
            return self.registers[name]
        except KeyError:
            raise KeyError(f"device {self.name!r} has no register {name!r}; "
                           f"known: {sorted(self.registers)}") from None

    def extent(self) -> int:
        """One past the highest address used by any register or block."""
        ends = [r.address + r.width for r in self.registers.values()]
        ends += [b.address + b.count for b in self.blocks.values()]
        return max(ends)


def to_words(raw: int, type_: str) -> list[int]:
    """Integer -> 16-bit words (two's complement, high word first)."""
    n = _WIDTH[type_]
    raw = int(raw) & ((1 << (16 * n)) - 1)
    return [(raw >> (16 * (n - 1 - i))) & 0xFFFF for i in range(n)]


def from_words(words, type_: str) -> int:
    """16-bit words (high word first) -> integer of ``type_``."""
    n = _WIDTH[type_]
    raw = 0
    for w in list(words)[:n]:
        raw = (raw << 16) | (int(w) & 0xFFFF)
    if type_.startswith("int") and raw >= 1 << (16 * n - 1):
        raw -= 1 << (16 * n)
    return raw


def frame_checksum(*blocks) -> int:
    """CRC-32 of uint16 register blocks, each register as two big-endian bytes."""
    crc = 0
    for block in blocks:
        crc = zlib.crc32(np.ascontiguousarray(block, dtype=">u2").tobytes(), crc)
    return crc & 0xFFFFFFFF


@lru_cache(maxsize=4)
def load_register_map(path: str | None = None) -> dict[str, DeviceMap]:
    """Read the register map: ``{"tof": DeviceMap, "flash": ..., "camera": ...}``."""
    path = Path(path) if path else REGISTER_MAP_PATH
    doc = json.loads(path.read_text())
    devices = {}
    for dev_name, dev in doc["devices"].items():
        regs = {}
        for name, r in dev["registers"].items():
            regs[name] = Register(
                device=dev_name, name=name, address=int(r["address"]), type=r["type"],
                access=r["access"], scale=float(r.get("scale", 1.0)), unit=r.get("unit", ""),
                minimum=r.get("min"), maximum=r.get("max"), default=r.get("default"),
                count=int(r.get("count", 1)), bits=dict(r.get("bits", {})),
                enum=dict(r.get("enum", {})), description=r.get("description", ""))
        blocks = {
            name: Block(device=dev_name, name=name, address=int(b["address"]), count=int(b["count"]),
                        type=b["type"], scale=float(b.get("scale", 1.0)), unit=b.get("unit", ""),
                        shape=tuple(b["shape"]), description=b.get("description", ""))
            for name, b in dev.get("blocks", {}).items()}
        devices[dev_name] = DeviceMap(dev_name, int(dev["device_id"]), regs, blocks,
                                      dev.get("description", ""))
    return devices
