"""Modbus TCP link to the rig's devices: timeouts, retries with backoff, reconnects.

Every device operation (a register read or write, a whole frame read) runs
through :meth:`ModbusLink.attempt`, which tries it ``1 + retries`` times. A
failed attempt closes the connection (so a late answer can never be taken
for the next request's), waits ``backoff * backoff_factor**k`` seconds
(capped at ``backoff_max``), reconnects and starts the operation again.
When every attempt failed, one :class:`DeviceError` with a one-line message
says what, where and why.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Callable, TypeVar

import numpy as np

from stages.contract import ExternalFault

from .registers import MAX_READ_COUNT, MAX_WRITE_COUNT

T = TypeVar("T")

#: Modbus exception codes a device may clear by itself (retried); others are final.
TRANSIENT_EXCEPTION_CODES = {4: "device failure", 5: "acknowledge (busy, try later)",
                             6: "device busy", 11: "gateway target failed to respond"}
_EXCEPTION_NAMES = {1: "illegal function", 2: "illegal data address", 3: "illegal data value",
                    4: "device failure", 5: "acknowledge", 6: "device busy",
                    8: "memory parity error", 10: "gateway path unavailable",
                    11: "gateway target failed to respond"}


class DeviceError(ExternalFault):
    """A device operation that failed after every configured attempt."""


class DeviceConnectionError(DeviceError):
    """The device could not be reached or dropped the connection."""


class DeviceTimeoutError(DeviceError):
    """The device did not answer within the timeout."""


class DeviceExceptionError(DeviceError):
    """The device answered with a Modbus exception code."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


class TornFrameError(DeviceError):
    """A frame changed while it was being read (frame counter or checksum disagree)."""


class _Attempt(Exception):
    """One failed attempt: ``final`` ones are not retried."""

    def __init__(self, kind: type[DeviceError], reason: str, *, final: bool = False, code: int = 0):
        super().__init__(reason)
        self.kind, self.reason, self.final, self.code = kind, reason, final, code


@dataclass(frozen=True)
class LinkPolicy:
    """How hard a link tries: all times in seconds.

    Parameters
    ----------
    timeout : float
        Longest wait for one answer (and for a TCP connect).
    retries : int
        Attempts after the first, per operation.
    backoff, backoff_factor, backoff_max : float
        Wait before retry k (k = 0, 1, ...): ``min(backoff * backoff_factor**k, backoff_max)``.
    """

    timeout: float = 0.5
    retries: int = 3
    backoff: float = 0.05
    backoff_factor: float = 2.0
    backoff_max: float = 1.0

    def __post_init__(self):
        for name in ("timeout", "backoff", "backoff_max"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0) or (name == "timeout" and v == 0):
                raise ValueError(f"LinkPolicy.{name} = {v!r} must be a finite number of seconds "
                                 f"{'> 0' if name == 'timeout' else '>= 0'}")
        if int(self.retries) != self.retries or self.retries < 0:
            raise ValueError(f"LinkPolicy.retries = {self.retries!r} must be an integer >= 0")
        if not self.backoff_factor >= 1:
            raise ValueError(f"LinkPolicy.backoff_factor = {self.backoff_factor!r} must be >= 1")

    def delay(self, k: int) -> float:
        """Wait before retry ``k`` (0-based), seconds."""
        return min(self.backoff * self.backoff_factor ** k, self.backoff_max)


class ModbusLink:
    """A Modbus TCP client connection to one server (all devices share it by unit id).

    Parameters
    ----------
    host : str
        Server address, e.g. ``"127.0.0.1"``.
    port : int
        TCP port.
    policy : LinkPolicy
        Timeouts, retries and backoff.
    sleep : callable
        ``sleep(seconds)``; tests may pass a recorder.
    """

    def __init__(self, host: str, port: int, *, policy: LinkPolicy = LinkPolicy(),
                 sleep: Callable[[float], None] = time.sleep):
        if not isinstance(port, int) or not 0 < port < 65536:
            raise ValueError(f"port = {port!r} must be an integer in 1..65535")
        self.host, self.port, self.policy, self._sleep = host, port, policy, sleep
        self._client = None
        self.attempts = 0  # total attempts made (for tests and logs)
        logging.getLogger("pymodbus").setLevel(logging.CRITICAL)

    def __repr__(self):
        return f"ModbusLink({self.host}:{self.port})"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Close the TCP connection (it is reopened by the next operation)."""
        if self._client is not None:
            self._client.close()
            self._client = None

    def _connected(self):
        if self._client is None:
            from pymodbus.client import ModbusTcpClient

            client = ModbusTcpClient(self.host, port=self.port, timeout=self.policy.timeout,
                                     retries=0, reconnect_delay=0.0)
            if not client.connect():
                client.close()
                raise _Attempt(DeviceConnectionError, "connection refused (is the device or "
                               "`holoflow device simulate` running?)")
            self._client = client
        return self._client

    def _transact(self, what: str, request: Callable):
        from pymodbus.exceptions import ConnectionException, ModbusIOException

        client = self._connected()
        try:
            response = request(client)
        except ConnectionException:
            raise _Attempt(DeviceConnectionError, "connection dropped") from None
        except ModbusIOException:
            raise _Attempt(DeviceTimeoutError, f"no answer within {self.policy.timeout:g} s") from None
        if response.isError():
            code = int(getattr(response, "exception_code", 0))
            name = _EXCEPTION_NAMES.get(code, "unknown")
            raise _Attempt(DeviceExceptionError, f"Modbus exception {code} ({name})",
                           final=code not in TRANSIENT_EXCEPTION_CODES, code=code)
        return response

    def read(self, device_id: int, address: int, count: int) -> np.ndarray:
        """One read of ``count`` <= 125 holding registers -> uint16 array (one attempt)."""
        if not 0 < count <= MAX_READ_COUNT:
            raise ValueError(f"count = {count} must be in 1..{MAX_READ_COUNT} for one Modbus read")
        resp = self._transact("read", lambda c: c.read_holding_registers(
            address, count=count, device_id=device_id))
        regs = resp.registers
        if len(regs) != count:
            raise _Attempt(DeviceConnectionError, f"short answer: {len(regs)} of {count} registers")
        return np.asarray(regs, dtype=np.uint16)

    def read_block(self, device_id: int, address: int, count: int) -> np.ndarray:
        """``count`` registers in reads of at most 125 (one attempt, no retry)."""
        out = np.empty(count, dtype=np.uint16)
        for start in range(0, count, MAX_READ_COUNT):
            n = min(MAX_READ_COUNT, count - start)
            out[start:start + n] = self.read(device_id, address + start, n)
        return out

    def write(self, device_id: int, address: int, words) -> None:
        """Write registers (one attempt); ranges are checked by the caller."""
        words = [int(w) & 0xFFFF for w in words]
        if not 0 < len(words) <= MAX_WRITE_COUNT:
            raise ValueError(f"{len(words)} registers: one Modbus write takes 1..{MAX_WRITE_COUNT}")
        if len(words) == 1:
            self._transact("write", lambda c: c.write_register(address, words[0], device_id=device_id))
        else:
            self._transact("write", lambda c: c.write_registers(address, words, device_id=device_id))

    def attempt(self, what: str, operation: Callable[[], T]) -> T:
        """Run ``operation`` up to ``1 + retries`` times; one :class:`DeviceError` if all fail.

        ``operation`` uses :meth:`read`, :meth:`read_block`, :meth:`write` (or raises
        :class:`TornFrameError` itself); after each failure the connection is closed,
        the backoff delay waited and the operation started again from its beginning.
        """
        last = None
        for k in range(self.policy.retries + 1):
            if k:
                self._sleep(self.policy.delay(k - 1))
            self.attempts += 1
            try:
                return operation()
            except TornFrameError as exc:
                last = _Attempt(TornFrameError, str(exc))
            except _Attempt as exc:
                last = exc
                self.close()
                if exc.final:
                    break
        tries = k + 1
        retries = self.policy.retries
        plural = "retry" if retries == 1 else "retries"
        message = (f"{what} on {self.host}:{self.port} failed: {last.reason} "
                   f"({tries} attempt{'s' if tries > 1 else ''}{'' if last.final else f', {retries} {plural}'})")
        if last.kind is DeviceExceptionError:
            raise DeviceExceptionError(message, last.code) from None
        raise last.kind(message) from None
