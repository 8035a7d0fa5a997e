"""Driver of the time-of-flight camera: configure, trigger, read checked frames."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .device import Device
from .modbus import DeviceError, TornFrameError
from .registers import frame_checksum

_HEADER = ("STATUS", "FRAME_COUNTER", "CHECKSUM", "WIDTH", "HEIGHT")


@dataclass(frozen=True)
class ToFFrame:
    """One ToF frame.

    Attributes
    ----------
    depth : ndarray, shape (h, w), float32
        Depth along the ToF optical axis, metres (0 where there was no return).
    amplitude : ndarray, shape (h, w), float32
        Signal amplitude, camera counts.
    counter : int
        The device's frame counter.
    reads : int
        Frame read attempts it took (more than 1 after a torn frame or a fault).
    """

    depth: np.ndarray
    amplitude: np.ndarray
    counter: int
    reads: int


class ToFCamera(Device):
    """The ToF camera (unit id and registers from ``data_schema/modbus_registers.json``).

    Parameters
    ----------
    link : ModbusLink
    frame_timeout : float
        Longest wait, seconds, for a triggered frame to be complete.
    """

    kind = "tof"

    def __init__(self, link, *, frame_timeout: float = 30.0, poll_interval: float = 0.002):
        super().__init__(link, poll_interval=poll_interval)
        self.frame_timeout = float(frame_timeout)

    def configure(self, *, modulation_frequency: float | None = None,
                  exposure: float | None = None) -> None:
        """Set the modulation frequency (Hz) and integration time (s); ranges checked first."""
        values = {"MODULATION_FREQUENCY": modulation_frequency, "EXPOSURE": exposure}
        for name, v in values.items():  # check every value before writing any
            if v is not None:
                self.map[name].encode(v)
        for name, v in values.items():
            if v is not None:
                self.write(name, v)

    def trigger(self) -> int:
        """Acquire one frame; returns its frame counter once it is complete."""
        before = int(self.read("FRAME_COUNTER"))
        self.write("TRIGGER", 1)

        bits = self.map["STATUS"].bits

        def done():
            head = self.read_many("STATUS", "FRAME_COUNTER")
            status = int(head["STATUS"])
            if status & 1 << bits["ERROR"]:
                raise DeviceError(f"tof on {self.link.host}:{self.link.port}: acquisition failed (ERROR bit)")
            return status & 1 << bits["READY"] and int(head["FRAME_COUNTER"]) != before

        self.wait_until("ToF frame acquisition", done, timeout=self.frame_timeout)
        return int(self.read("FRAME_COUNTER"))

    def _read_header(self) -> dict:
        lo = self.map["STATUS"].address
        hi = max(self.map[n].address + self.map[n].width for n in _HEADER)
        words = self.link.read_block(self.device_id, lo, hi - lo)
        return {n: self.map[n].decode(words[self.map[n].address - lo:][:self.map[n].width])
                for n in _HEADER}

    def _read_once(self) -> ToFFrame:
        head = self._read_header()
        depth_b, amp_b = self.map.blocks["DEPTH"], self.map.blocks["AMPLITUDE"]
        # both images in one bulk read over the link's connections (answered in any
        # order), strictly between the two header reads
        depth, amp = self.link.read_spans(self.device_id, [(depth_b.address, depth_b.count),
                                                           (amp_b.address, amp_b.count)])
        tail = self._read_header()
        if tail["FRAME_COUNTER"] != head["FRAME_COUNTER"]:
            raise TornFrameError(f"frame changed while being read (counter {head['FRAME_COUNTER']} "
                                 f"-> {tail['FRAME_COUNTER']})")
        crc = frame_checksum(depth, amp)
        if crc != tail["CHECKSUM"]:
            raise TornFrameError(f"frame {tail['FRAME_COUNTER']} checksum mismatch "
                                 f"(read {crc:#010x}, device {tail['CHECKSUM']:#010x})")
        h, w = int(head["HEIGHT"]), int(head["WIDTH"])
        if (h, w) != depth_b.shape:
            raise TornFrameError(f"device reports {h}x{w} frames, register map says {depth_b.shape}")
        return ToFFrame(depth=(depth.reshape(h, w) * np.float32(depth_b.scale)).astype(np.float32),
                        amplitude=(amp.reshape(h, w) * np.float32(amp_b.scale)).astype(np.float32),
                        counter=int(tail["FRAME_COUNTER"]), reads=0)

    def read_frame(self) -> ToFFrame:
        """Read the current frame in blocks, re-reading it whole if it was torn.

        A frame is accepted only if the frame counter read before and after the
        blocks agree and the CRC-32 of the blocks equals the CHECKSUM register.
        The header is read before the first block is requested and again after
        the last block has been answered; the blocks in between go over up to
        ``link.connections`` connections at once (:meth:`ModbusLink.read_spans`).
        Dropped connections, late answers, transient exception codes and torn
        frames are retried as the link's policy says.
        """
        start = self.link.attempts
        frame = self.link.attempt("tof: read frame", self._read_once)
        return ToFFrame(frame.depth, frame.amplitude, frame.counter, self.link.attempts - start)

    def capture(self) -> ToFFrame:
        """Trigger a frame and read it."""
        self.trigger()
        return self.read_frame()

    @property
    def focal_length_px(self) -> float:
        return float(self.read("FOCAL_LENGTH_PX"))
