"""The register map and its encoding: consistent layout, exact round trips, ranges refused."""

import zlib

import numpy as np
import pytest

from stages.acquire.devices.modbus import LinkPolicy
from stages.acquire.devices.registers import (MAX_READ_COUNT, RegisterRangeError, frame_checksum, from_words,
                                              load_register_map, to_words)

MAP = load_register_map()


def test_map_has_three_devices_with_distinct_unit_ids():
    assert set(MAP) == {"tof", "flash", "camera"}
    assert len({d.device_id for d in MAP.values()}) == 3


@pytest.mark.parametrize("dev", sorted(MAP))
def test_no_two_registers_or_blocks_overlap(dev):
    spans = [(r.address, r.address + r.width, r.name) for r in MAP[dev].registers.values()]
    spans += [(b.address, b.address + b.count, b.name) for b in MAP[dev].blocks.values()]
    spans.sort()
    for (a0, a1, n0), (b0, b1, n1) in zip(spans, spans[1:]):
        assert a1 <= b0, f"{dev}: {n0} [{a0},{a1}) overlaps {n1} [{b0},{b1})"
    assert spans[-1][1] <= 65536


@pytest.mark.parametrize("dev", sorted(MAP))
def test_ranges_defaults_and_scales_are_consistent(dev):
    for reg in MAP[dev].registers.values():
        if reg.type == "string":
            continue
        lo, hi = reg.raw_limits()
        for v in (reg.minimum, reg.maximum, reg.default):
            if v is not None:
                raw = v / reg.scale
                assert lo <= raw <= hi, f"{dev}.{reg.name}: {v} does not fit {reg.type} at scale {reg.scale}"
        if reg.default is not None and reg.minimum is not None:
            assert reg.minimum <= reg.default <= reg.maximum, f"{dev}.{reg.name} default out of range"
        assert reg.unit is not None and reg.description
    for block in MAP[dev].blocks.values():
        assert block.count == int(np.prod(block.shape))


def test_tof_frame_is_176_by_144_in_more_than_one_request():
    for name in ("DEPTH", "AMPLITUDE"):
        b = MAP["tof"].blocks[name]
        assert b.shape == (144, 176) and b.count > MAX_READ_COUNT


@pytest.mark.parametrize("dev", sorted(MAP))
def test_every_writable_value_round_trips_within_half_a_step(dev):
    for reg in MAP[dev].registers.values():
        if not reg.writable or reg.type == "string":
            continue
        for v in (reg.minimum, reg.maximum, reg.default):
            if v is None:
                continue
            back = reg.decode(reg.encode(v))
            assert abs(back - v) <= 0.5 * reg.scale + 1e-12, (reg.name, v, back)


def test_out_of_range_values_are_refused_naming_register_value_and_range():
    exposure = MAP["camera"]["EXPOSURE"]
    with pytest.raises(RegisterRangeError, match=r"camera\.EXPOSURE: 10 s is outside its range \[0\.0001, 6\] s"):
        exposure.encode(10.0)
    with pytest.raises(RegisterRangeError, match="MODULATION_FREQUENCY"):
        MAP["tof"]["MODULATION_FREQUENCY"].encode(40e6)
    with pytest.raises(RegisterRangeError, match="not a finite"):
        exposure.encode(float("nan"))
    with pytest.raises(RegisterRangeError, match="not one of"):
        MAP["camera"]["FORMAT"].encode("jpeg")
    assert MAP["camera"]["FORMAT"].encode("dng") == [1]


def test_signed_and_32_bit_words():
    assert to_words(-1, "int16") == [0xFFFF] and from_words([0xFFFF], "int16") == -1
    assert to_words(0x12345678, "uint32") == [0x1234, 0x5678]
    assert from_words([0x1234, 0x5678], "uint32") == 0x12345678
    assert from_words(to_words(-70000, "int32"), "int32") == -70000
    pos = MAP["camera"]["POSITION_X"]
    assert pos.decode(pos.encode(-0.0125)) == pytest.approx(-0.0125)


def test_string_registers_round_trip_and_refuse_overlong_text():
    reg = MAP["camera"]["FRAME_DIR"]
    assert reg.decode(reg.encode("/tmp/holoflow-sim-x")) == "/tmp/holoflow-sim-x"
    with pytest.raises(RegisterRangeError, match="at most 128"):
        reg.encode("x" * 129)


def test_checksum_is_crc32_of_big_endian_registers_and_sees_one_changed_value():
    a = np.arange(300, dtype=np.uint16)
    b = np.full(10, 0xBEEF, dtype=np.uint16)
    assert frame_checksum(a, b) == zlib.crc32(a.astype(">u2").tobytes() + b.astype(">u2").tobytes())
    c = a.copy()
    c[150] += 1
    assert frame_checksum(c, b) != frame_checksum(a, b)


def test_link_policy_backoff_and_validation():
    p = LinkPolicy(backoff=0.1, backoff_factor=3.0, backoff_max=0.5)
    assert [p.delay(k) for k in range(4)] == pytest.approx([0.1, 0.3, 0.5, 0.5])
    for bad in ({"timeout": 0}, {"retries": -1}, {"retries": 1.5}, {"backoff_factor": 0.5}, {"backoff": float("inf")}):
        with pytest.raises(ValueError, match="LinkPolicy"):
            LinkPolicy(**bad)
