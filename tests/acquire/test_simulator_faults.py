"""Faults against the real simulator on a free port: retried as configured, then one clear error.

Every test starts a fresh pymodbus server (stages.acquire.devices.simulator)
on 127.0.0.1, injects one kind of fault on the ToF frame read and checks
(a) with fewer faults than retries the frame comes back whole and equal to
a clean read, after exactly 1 + faults attempts; (b) with more faults than
retries the driver raises one DeviceError subclass whose message is a single
line naming the operation, the address, the cause and the attempt count.
"""

import socket

import numpy as np
import pytest

from stages.acquire.devices.modbus import (DeviceConnectionError, DeviceExceptionError, DeviceTimeoutError,
                                           LinkPolicy, ModbusLink, TornFrameError)
from stages.acquire.devices.simulator import DeviceSimulator, Fault
from stages.acquire.devices.tof_camera import ToFCamera


@pytest.fixture
def simulator(request):
    sims = []

    def make(faults=(), seed=3):
        sim = DeviceSimulator(seed=seed, faults=faults).start()
        sims.append(sim)
        return sim

    yield make
    for sim in sims:
        sim.stop()


def _camera(sim, *, retries, timeout=0.5):
    sleeps = []
    link = ModbusLink(sim.host, sim.port, policy=LinkPolicy(timeout=timeout, retries=retries, backoff=0.01),
                      sleep=sleeps.append)
    return ToFCamera(link), sleeps


def _clean_frame(seed, frames=1):
    """The frame a fault-free simulator with this seed serves after ``frames`` triggers."""
    with DeviceSimulator(seed=seed) as sim:
        cam, _ = _camera(sim, retries=0)
        for _ in range(frames):
            cam.trigger()
        frame = cam.read_frame()
        cam.link.close()
    return frame


def _one_line(exc):
    msg = str(exc)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("spec", ["drop:2", "late:2:1.5", "exception:2:6"])
def test_transient_fault_is_retried_and_the_frame_is_whole(simulator, spec):
    sim = simulator([spec])
    cam, sleeps = _camera(sim, retries=3, timeout=0.5)
    cam.trigger()
    frame = cam.read_frame()
    cam.link.close()
    assert sim.fired == [spec.split(":")[0]] * 2
    assert frame.reads == 3                      # 2 faulty attempts + 1 clean
    assert sleeps == pytest.approx([0.01, 0.02])  # backoff 0.01 s, factor 2
    clean = _clean_frame(3)
    np.testing.assert_array_equal(frame.depth, clean.depth)
    np.testing.assert_array_equal(frame.amplitude, clean.amplitude)


@pytest.mark.parametrize("spec, error, cause", [
    ("drop:5", DeviceConnectionError, "connection dropped"),
    ("late:5:1.5", DeviceTimeoutError, "no answer within 0.5 s"),
    ("exception:5:6", DeviceExceptionError, "Modbus exception 6 (device busy)"),
    ("torn:5", TornFrameError, "frame changed while being read"),
])
def test_persistent_fault_ends_in_one_clear_error(simulator, spec, error, cause):
    sim = simulator([spec])
    cam, sleeps = _camera(sim, retries=2, timeout=0.5)
    cam.trigger()
    with pytest.raises(error) as info:
        cam.read_frame()
    cam.link.close()
    msg = _one_line(info.value)
    assert msg.startswith(f"tof: read frame on 127.0.0.1:{sim.port} failed: {cause}")
    assert "3 attempts, 2 retries" in msg
    assert len(sim.fired) == 3 and len(sleeps) == 2


def test_final_exception_code_is_not_retried(simulator):
    sim = simulator(["exception:1:2"])  # illegal data address: retrying cannot help
    cam, sleeps = _camera(sim, retries=3)
    cam.trigger()
    with pytest.raises(DeviceExceptionError) as info:
        cam.read_frame()
    assert info.value.code == 2 and "1 attempt)" in _one_line(info.value) and sleeps == []
    # the next read captures afresh from the device
    frame = cam.read_frame()
    cam.link.close()
    assert frame.reads == 1 and frame.counter == 1


def test_torn_frame_is_reread_never_returned_torn(simulator):
    sim = simulator(["torn:1"])
    cam, _ = _camera(sim, retries=2)
    cam.trigger()
    frame = cam.read_frame()
    cam.link.close()
    assert sim.fired == ["torn"] and frame.reads == 2
    # the torn read mixed frame 1 and frame 2; what came back is frame 2, whole
    assert frame.counter == 2
    clean = _clean_frame(3, frames=2)
    np.testing.assert_array_equal(frame.depth, clean.depth)
    frame1 = _clean_frame(3, frames=1)
    assert not np.array_equal(frame.depth, frame1.depth)


def test_simulator_not_running_is_retried_then_one_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]   # free, and nothing listens once closed
    sleeps = []
    link = ModbusLink("127.0.0.1", port, policy=LinkPolicy(timeout=0.2, retries=3, backoff=0.05),
                      sleep=sleeps.append)
    with pytest.raises(DeviceConnectionError) as info:
        ToFCamera(link).read_frame()
    msg = _one_line(info.value)
    assert f"127.0.0.1:{port}" in msg and "connection refused" in msg and "4 attempts, 3 retries" in msg
    assert sleeps == pytest.approx([0.05, 0.1, 0.2])


def test_fault_specs_parse_and_refuse_nonsense():
    assert Fault.parse("late:2:0.5") == Fault("late", 2, 0.5)
    assert Fault.parse("torn") == Fault("torn", 1, None)
    for bad in ("explode", "late:x", "exception:1:99", "drop:-1"):
        with pytest.raises(ValueError, match="fault"):
            Fault.parse(bad)


def test_torn_fault_really_mixes_two_frames_in_one_unchecked_read(simulator):
    sim = simulator(["torn:1"])
    cam, _ = _camera(sim, retries=0)
    cam.trigger()
    block = cam.map.blocks["DEPTH"]
    raw = cam.link.read_block(cam.device_id, block.address, block.count)   # no frame check here
    cam.link.close()
    first, second = _clean_frame(3, frames=1), _clean_frame(3, frames=2)
    split = 125 * sim.fault_block
    mixed = raw.astype(np.float32).reshape(block.shape) * np.float32(block.scale)
    np.testing.assert_array_equal(mixed.ravel()[:split], first.depth.ravel()[:split])
    np.testing.assert_array_equal(mixed.ravel()[split:], second.depth.ravel()[split:])
    assert not np.array_equal(mixed, first.depth) and not np.array_equal(mixed, second.depth)
