"""Bulk reads with several requests in flight (ModbusLink.read_spans) against the real simulator.

Checks that the multiplexed read returns exactly the simulator's register
memory (compared register for register, no tolerance: integers), that it
works with more or fewer sockets than reads and when the device accepts
fewer connections, that malformed answers are refused, and that the frame
check and the retries behave the same with one connection (the sequential
pymodbus path) as with several.
"""

import socket
import struct

import numpy as np
import pytest

from stages.acquire.devices import modbus
from stages.acquire.devices.modbus import (DeviceConnectionError, DeviceExceptionError, LinkPolicy, ModbusLink,
                                           TornFrameError)
from stages.acquire.devices.registers import load_register_map
from stages.acquire.devices.simulator import DeviceSimulator
from stages.acquire.devices.tof_camera import ToFCamera


@pytest.fixture(scope="module")
def sim():
    with DeviceSimulator(seed=5) as s:
        with ModbusLink(s.host, s.port) as ln:
            ToFCamera(ln).trigger()
        yield s


def _memory(sim, address, count):
    return np.asarray(sim.devices.regs["tof"][address:address + count], dtype=np.uint16)


@pytest.mark.parametrize("connections", [1, 2, 4, 8])
def test_checked_frame_equals_the_register_memory(sim, connections):
    with ModbusLink(sim.host, sim.port, connections=connections) as link:
        cam = ToFCamera(link)
        frame = cam.read_frame()
        d, a = cam.map.blocks["DEPTH"], cam.map.blocks["AMPLITUDE"]
        assert frame.reads == 1 and frame.counter == 1
        assert len(link._socks) == (0 if connections == 1 else connections)
    depth = _memory(sim, d.address, d.count).reshape(d.shape) * np.float32(d.scale)
    amp = _memory(sim, a.address, a.count).reshape(a.shape) * np.float32(a.scale)
    np.testing.assert_array_equal(frame.depth, depth.astype(np.float32))
    np.testing.assert_array_equal(frame.amplitude, amp.astype(np.float32))


@pytest.mark.parametrize("connections", [3, 8])
def test_read_spans_of_any_length_and_alignment(sim, connections):
    blocks = load_register_map()["tof"].blocks
    d, a = blocks["DEPTH"], blocks["AMPLITUDE"]
    spans = [(d.address, 1), (d.address + 7, 300), (a.address + 5, 126), (a.address + a.count - 2, 2)]
    with ModbusLink(sim.host, sim.port, connections=connections) as link:
        got = link.read_spans(1, spans)
        assert [g.dtype for g in got] == [np.uint16] * 4
        for (address, count), g in zip(spans, got):
            np.testing.assert_array_equal(g, _memory(sim, address, count))
        one = link.read_spans(1, [(d.address + 3, 250)])     # 2 reads, fewer than the sockets
        np.testing.assert_array_equal(one[0], _memory(sim, d.address + 3, 250))
        with pytest.raises(ValueError, match="count must be > 0"):
            link.read_spans(1, [(d.address, 0)])


def test_a_device_that_takes_fewer_connections_is_read_with_those(sim, monkeypatch):
    real = socket.create_connection
    opened = []

    def three_clients(*args, **kw):   # the pymodbus client (header reads) + 2 bulk sockets
        if len(opened) == 3:
            raise ConnectionRefusedError("device: no more clients")
        opened.append(1)
        return real(*args, **kw)

    monkeypatch.setattr(socket, "create_connection", three_clients)   # pymodbus connects this way too
    with ModbusLink(sim.host, sim.port, connections=6) as link:
        cam = ToFCamera(link)
        frame = cam.read_frame()
        assert len(link._socks) == 2 and len(opened) == 3
    d = cam.map.blocks["DEPTH"]
    np.testing.assert_array_equal(frame.depth, (_memory(sim, d.address, d.count).reshape(d.shape)
                                                * np.float32(d.scale)).astype(np.float32))


def _answer(tid, unit, fc, payload):
    return struct.pack(">HHHBB", tid, 0, 2 + len(payload), unit, fc) + payload


def test_answers_are_checked_before_they_are_decoded():
    regs = np.array([0, 1, 0xABCD, 65535], dtype=np.uint16)
    good = _answer(7, 1, 3, bytes([8]) + regs.astype(">u2").tobytes())
    np.testing.assert_array_equal(modbus._decode_read(good, 7, 1, 4), regs)
    for frame, tid, unit, count, kind, text in [
        (good, 8, 1, 4, DeviceConnectionError, "malformed answer"),           # other transaction
        (good, 7, 2, 4, DeviceConnectionError, "malformed answer"),           # other unit
        (good + b"\0", 7, 1, 4, DeviceConnectionError, "malformed answer"),   # length field disagrees
        (good, 7, 1, 5, DeviceConnectionError, "short answer: 4 of 5"),
        (_answer(7, 1, 4, bytes([8]) + regs.astype(">u2").tobytes()), 7, 1, 4, DeviceConnectionError, "short"),
        (_answer(7, 1, 0x83, bytes([6])), 7, 1, 4, DeviceExceptionError, "Modbus exception 6 (device busy)"),
    ]:
        with pytest.raises(modbus._Attempt) as info:
            modbus._decode_read(frame, tid, unit, count)
        assert info.value.kind is kind and str(info.value).startswith(text)
    with pytest.raises(modbus._Attempt) as info:
        modbus._decode_read(_answer(7, 1, 0x83, bytes([2])), 7, 1, 4)
    assert info.value.final and info.value.code == 2                          # illegal address: final
    with pytest.raises(modbus._Attempt) as info:
        modbus._decode_read(_answer(7, 1, 0x83, bytes([6])), 7, 1, 4)
    assert not info.value.final                                                # busy: retried


def test_connections_must_be_a_small_positive_integer():
    for bad in (0, 17, 2.0, True):
        with pytest.raises(ValueError, match="connections"):
            ModbusLink("127.0.0.1", 5020, connections=bad)


@pytest.mark.parametrize("connections", [1, 4])
@pytest.mark.parametrize("spec", ["drop", "late:1:1.0", "exception:1:6", "torn"])
def test_one_fault_is_retried_with_one_or_several_connections(spec, connections):
    with DeviceSimulator(seed=9, faults=[spec]) as s:
        sleeps = []
        link = ModbusLink(s.host, s.port, policy=LinkPolicy(timeout=0.4, retries=1, backoff=0.01),
                          sleep=sleeps.append, connections=connections)
        with link:
            cam = ToFCamera(link)
            cam.trigger()
            frame = cam.read_frame()
        assert s.fired == [spec.split(":")[0]] and frame.reads == 2 and sleeps == [0.01]
        d = cam.map.blocks["DEPTH"]
        expected_counter = 2 if spec == "torn" else 1       # a torn frame is re-read as the new one
        assert frame.counter == expected_counter
        np.testing.assert_array_equal(frame.depth, (_memory(s, d.address, d.count).reshape(d.shape)
                                                    * np.float32(d.scale)).astype(np.float32))


def test_a_failed_bulk_read_closes_every_socket():
    with DeviceSimulator(seed=9, faults=["torn:1", "drop:1"]) as s:
        link = ModbusLink(s.host, s.port, policy=LinkPolicy(timeout=0.4, retries=0), connections=4)
        cam = ToFCamera(link)
        cam.trigger()
        with pytest.raises(TornFrameError):
            cam.read_frame()
        assert len(link._socks) == 4            # a torn frame is no link fault: sockets stay open
        with pytest.raises(DeviceConnectionError, match="connection dropped"):
            cam.read_frame()
        assert link._socks == [] and link._client is None
        frame = cam.read_frame()                # reconnects and reads the frame whole
        link.close()
        assert frame.reads == 1 and frame.counter == 2
