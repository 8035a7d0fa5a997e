"""Modbus TCP link to the rig's devices: timeouts, retries with backoff, reconnects.

Every device operation (a register read or write, a whole frame read) runs
through :meth:`ModbusLink.attempt`, which tries it ``1 + retries`` times. A
failed attempt closes the connection (so a late answer can never be taken
for the next request's), waits ``backoff * backoff_factor**k`` seconds
(capped at ``backoff_max``), reconnects and starts the operation again.
When every attempt failed, one :class:`DeviceError` with a one-line message
says what, where and why.

Single reads and writes go through a pymodbus ``ModbusTcpClient``. Bulk
reads (:meth:`ModbusLink.read_spans`, used for ToF frames) with
``connections > 1`` spread their 125-register reads (function code 3) over
that many sockets of their own, one request in flight per socket, all
served from one thread by a selector; the answers are framed and checked
here (transaction id, unit id, function code, byte count, exception codes)
and decoded with numpy. Two measured reasons (pymodbus 3.16.1, loopback):
pymodbus's client runs one request at a time per connection
(``TransactionManager.execute`` holds a lock) and decodes an answer
register by register (~50 us per 125 registers), and its server cannot
take several requests in flight on one connection (it keeps only the last
parsed request and clears its receive buffer on every answer: of two
pipelined reads only one is answered), so pipelining on one connection is
not an option.
"""

from __future__ import annotations

import logging
import selectors
import socket
import struct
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


_REFUSED = "connection refused (is the device or `holoflow device simulate` running?)"
#: Modbus TCP read request: transaction id, protocol 0, length 6, unit, function 3, address, count.
_MBAP_READ = struct.Struct(">HHHBBHH")


def _exception(code: int) -> _Attempt:
    """The attempt failure of a Modbus exception answer (transient codes are retried)."""
    return _Attempt(DeviceExceptionError, f"Modbus exception {code} ({_EXCEPTION_NAMES.get(code, 'unknown')})",
                    final=code not in TRANSIENT_EXCEPTION_CODES, code=code)


def _decode_read(frame: bytes, tid: int, device_id: int, count: int) -> np.ndarray:
    """Registers of one Modbus TCP answer to a function-3 read; malformed answers refused."""
    got_tid, proto, length, unit, fc = struct.unpack_from(">HHHBB", frame)
    if got_tid != tid or proto != 0 or unit != device_id or len(frame) != 6 + length:
        raise _Attempt(DeviceConnectionError, f"malformed answer (transaction {got_tid}, unit {unit}, "
                       f"{len(frame)} bytes; expected transaction {tid}, unit {device_id})")
    if fc == 0x83 and length == 3:
        raise _exception(frame[8])
    if fc != 3 or length != 3 + 2 * count or frame[8] != 2 * count:
        raise _Attempt(DeviceConnectionError, f"short answer: {(len(frame) - 9) // 2} of {count} registers")
    return np.frombuffer(frame, dtype=">u2", count=count, offset=9)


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
    connections : int
        Sockets :meth:`read_spans` keeps one request in flight on each (1: the
        bulk reads go one after the other through the pymodbus client, as
        single reads do). They are opened on the first bulk read, besides the
        pymodbus connection; if the device refuses some, the link uses the
        ones it accepted. For a device that accepts only one client, pass 1.

    Notes
    -----
    On loopback a 125-register round trip costs 0.15-0.3 ms, most of it in
    the server and in waking processes; with one request in flight at a
    time client and server take turns. Several requests in flight on
    separate sockets let one wake-up serve several answers
    (``tests/benchmarks/bench_modbus_frame.py`` measures both).
    """

    def __init__(self, host: str, port: int, *, policy: LinkPolicy = LinkPolicy(),
                 sleep: Callable[[float], None] = time.sleep, connections: int = 4):
        if not isinstance(port, int) or not 0 < port < 65536:
            raise ValueError(f"port = {port!r} must be an integer in 1..65535")
        if not isinstance(connections, int) or isinstance(connections, bool) or not 1 <= connections <= 16:
            raise ValueError(f"connections = {connections!r} must be an integer in 1..16 "
                             f"(TCP connections used at once for bulk reads)")
        self.host, self.port, self.policy, self._sleep = host, port, policy, sleep
        self.connections = connections
        self._client = None
        self._socks: list[socket.socket] = []   # bulk-read sockets
        self._tid = 0
        self.attempts = 0  # total attempts made (for tests and logs)
        logging.getLogger("pymodbus").setLevel(logging.CRITICAL)

    def __repr__(self):
        return f"ModbusLink({self.host}:{self.port})"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Close every TCP connection (they are reopened by the next operation)."""
        if self._client is not None:
            self._client.close()
            self._client = None
        for sock in self._socks:
            sock.close()
        self._socks = []

    def _connected(self):
        if self._client is None:
            from pymodbus.client import ModbusTcpClient

            client = ModbusTcpClient(self.host, port=self.port, timeout=self.policy.timeout,
                                     retries=0, reconnect_delay=0.0)
            if not client.connect():
                client.close()
                raise _Attempt(DeviceConnectionError, _REFUSED)
            self._client = client
        return self._client

    def _transact(self, what: str, request: Callable):
        from pymodbus.exceptions import ConnectionException, ModbusIOException

        client = self._connected()
        try:
            response = request(client)
        except ConnectionException:
            raise _Attempt(DeviceConnectionError, "connection dropped") from None
        except (ModbusIOException, TimeoutError):
            raise _Attempt(DeviceTimeoutError, f"no answer within {self.policy.timeout:g} s") from None
        except OSError:  # reset by peer (RST) while reading
            raise _Attempt(DeviceConnectionError, "connection dropped") from None
        if response.isError():
            raise _exception(int(getattr(response, "exception_code", 0)))
        return response

    def _read_into(self, out: np.ndarray, device_id: int, address: int, count: int) -> None:
        resp = self._transact("read", lambda c: c.read_holding_registers(
            address, count=count, device_id=device_id))
        regs = resp.registers
        if len(regs) != count:
            raise _Attempt(DeviceConnectionError, f"short answer: {len(regs)} of {count} registers")
        out[:] = regs

    def read(self, device_id: int, address: int, count: int) -> np.ndarray:
        """One read of ``count`` <= 125 holding registers -> uint16 array (one attempt)."""
        if not 0 < count <= MAX_READ_COUNT:
            raise ValueError(f"count = {count} must be in 1..{MAX_READ_COUNT} for one Modbus read")
        out = np.empty(count, dtype=np.uint16)
        self._read_into(out, device_id, address, count)
        return out

    def read_block(self, device_id: int, address: int, count: int) -> np.ndarray:
        """``count`` registers in reads of at most 125, in address order on one connection.

        One attempt, no retry. Unlike :meth:`read_spans` the reads are strictly
        sequential, so the moment each register was read is well defined.
        """
        out = np.empty(count, dtype=np.uint16)
        for start in range(0, count, MAX_READ_COUNT):
            n = min(MAX_READ_COUNT, count - start)
            self._read_into(out[start:start + n], device_id, address + start, n)
        return out

    def read_spans(self, device_id: int, spans) -> list[np.ndarray]:
        """Several register spans, read with up to ``connections`` requests in flight (one attempt).

        Parameters
        ----------
        device_id : int
            Unit id.
        spans : sequence of (address, count)
            Register ranges; each is read in requests of at most 125 registers.

        Returns
        -------
        list of ndarray, uint16
            One array per span, in the order given.

        Notes
        -----
        With ``connections > 1`` the requests go out in address order over
        the bulk sockets, the next one on whichever socket answered, so they
        are answered in no defined order: callers that need a consistent
        snapshot check it afterwards (the ToF driver reads the frame counter
        before and after, plus a CRC-32). Any failure (no answer within the
        policy's timeout, a dropped connection, an exception code, a
        malformed answer) ends the call; :meth:`attempt` then closes every
        socket, so a late answer can never be taken for a later request's.
        """
        outs, reads = [], []
        for address, count in spans:
            if int(count) <= 0:
                raise ValueError(f"span ({address}, {count}): count must be > 0")
            out = np.empty(int(count), dtype=np.uint16)
            outs.append(out)
            for start in range(0, int(count), MAX_READ_COUNT):
                n = min(MAX_READ_COUNT, int(count) - start)
                reads.append((out[start:start + n], int(address) + start, n))
        if self.connections == 1 or len(reads) == 1:
            for view, address, n in reads:
                self._read_into(view, device_id, address, n)
        else:
            try:
                self._read_multiplexed(device_id, reads)
            except OSError:  # reset by peer, broken pipe
                raise _Attempt(DeviceConnectionError, "connection dropped") from None
        return outs

    def _bulk_sockets(self) -> list[socket.socket]:
        if not self._socks:
            for i in range(self.connections):
                try:
                    sock = socket.create_connection((self.host, self.port), timeout=self.policy.timeout)
                except OSError:
                    if i == 0:
                        raise _Attempt(DeviceConnectionError, _REFUSED) from None
                    break  # the device takes fewer clients: use the ones it accepted
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                sock.setblocking(False)
                self._socks.append(sock)
        return self._socks

    def _read_multiplexed(self, device_id: int, reads: list) -> None:
        """Function code 3 reads, one in flight per bulk socket, answers checked and decoded."""
        timeout = self.policy.timeout
        todo = list(range(len(reads) - 1, -1, -1))   # pop() -> address order
        flight: dict = {}                             # socket -> [read index, tid, deadline, bytes]
        with selectors.DefaultSelector() as sel:
            def issue(sock):
                i = todo.pop()
                _, address, n = reads[i]
                self._tid = self._tid % 0xFFFF + 1
                if sock.send(_MBAP_READ.pack(self._tid, 0, 6, device_id, 3, address, n)) != 12:
                    raise _Attempt(DeviceConnectionError, "connection dropped (request not sent)")
                flight[sock] = [i, self._tid, time.monotonic() + timeout, b""]

            for sock in self._bulk_sockets()[:len(reads)]:
                issue(sock)
                sel.register(sock, selectors.EVENT_READ)
            while flight:
                wait = min(st[2] for st in flight.values()) - time.monotonic()
                events = sel.select(max(wait, 0.0))
                if not events and time.monotonic() >= min(st[2] for st in flight.values()):
                    raise _Attempt(DeviceTimeoutError, f"no answer within {timeout:g} s")
                for key, _ in events:
                    sock, st = key.fileobj, flight[key.fileobj]
                    try:
                        chunk = sock.recv(4096)
                    except BlockingIOError:
                        continue
                    if not chunk:
                        raise _Attempt(DeviceConnectionError, "connection dropped")
                    st[3] += chunk
                    if len(st[3]) < 6 or len(st[3]) < 6 + int.from_bytes(st[3][4:6], "big"):
                        continue  # answer incomplete
                    view, _, n = reads[st[0]]
                    view[:] = _decode_read(st[3], st[1], device_id, n)
                    del flight[sock]
                    if todo:
                        issue(sock)
                    else:
                        sel.unregister(sock)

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
