"""Drivers against the real simulator: ToF frames, flash masks, colour captures, refused writes."""

import numpy as np
import pytest

from stages.acquire.devices.colour_camera import ColourCamera, demosaic_rggb
from stages.acquire.devices.flash_unit import FlashUnit
from stages.acquire.devices.modbus import DeviceError, DeviceExceptionError, LinkPolicy, ModbusLink
from stages.acquire.devices.registers import RegisterRangeError
from stages.acquire.devices.sim_devices import bayer_rggb
from stages.acquire.devices.simulator import DeviceSimulator
from stages.acquire.devices.tof_camera import ToFCamera
from stages.acquire.tof_noise import depth_sigma


@pytest.fixture(scope="module")
def sim():
    with DeviceSimulator(seed=7) as s:
        yield s


@pytest.fixture
def link(sim):
    with ModbusLink(sim.host, sim.port, policy=LinkPolicy(timeout=1.0, retries=1)) as ln:
        yield ln


def test_tof_frame_is_truth_plus_the_noise_of_eq_7_1(sim, link):
    cam = ToFCamera(link)
    cam.configure(modulation_frequency=20e6, exposure=0.005)
    frame = cam.capture()
    truth, amp = sim.devices.optics.tof_truth()
    assert frame.depth.shape == frame.amplitude.shape == (144, 176)
    strong = amp > 100
    assert strong.sum() > 2000
    err = (frame.depth - truth)[strong]
    sigma = depth_sigma(amp[strong], modulation_frequency=20e6)
    z = err / np.sqrt(sigma**2 + 0.001**2 / 12)      # plus 1 mm quantisation
    # unbiased with unit variance (N > 2000 pixels: mean within 0.1, std within 10 %)
    assert abs(z.mean()) < 0.1 and 0.9 < z.std() < 1.1
    assert np.corrcoef(frame.amplitude[strong], amp[strong])[0, 1] > 0.99
    # low amplitude produces outliers (Sect. 7.4.1)
    weak = (amp < 20) & np.isfinite(truth)
    assert np.mean(np.abs(frame.depth - truth)[weak] > 0.5) > 0.1


def test_same_seed_same_frame_other_seed_other_frame(sim, link):
    def frame(seed):
        with DeviceSimulator(seed=seed) as s, ModbusLink(s.host, s.port) as ln:
            return ToFCamera(ln).capture()
    a, b, c = frame(11), frame(11), frame(12)
    np.testing.assert_array_equal(a.depth, b.depth)
    assert a.counter == b.counter == 1
    assert not np.array_equal(a.depth, c.depth)


def test_flash_mask_scales_the_flash_light_linearly(sim, link):
    flash, cam = FlashUnit(link), ColourCamera(link)
    cam.configure(resolution=(48, 64), focal_length_px=56.0, exposure=1 / 60, fmt="png16")
    flash.disarm()
    fired = flash.fire_count
    dark = cam.capture()
    assert flash.fire_count == fired                     # not armed: no flash
    flash.arm()
    plain = cam.capture()                                # nothing loaded yet: plain flash
    number = flash.load_mask(np.full(flash.resolution, 0.25, np.float32))
    quarter = cam.capture()
    flash.disarm()
    assert flash.fire_count == fired + 2
    assert flash.read("LOADED_MASK") == number
    lit = (plain - dark) > 0.01
    lit &= plain < 0.99                                   # unsaturated
    ratio = (quarter - dark)[lit] / (plain - dark)[lit]
    # 16-bit PNG through gamma 2.2: linearised values exact to ~1e-4
    np.testing.assert_allclose(ratio, 0.25, atol=0.01)


def test_png_frames_linearise_to_the_simulated_exposure(sim, link):
    cam = ColourCamera(link)
    FlashUnit(link).disarm()
    cam.configure(resolution=(24, 32), focal_length_px=28.0, exposure=0.5)
    cam.move_to(0.01, -0.02, sensor_shift=(1.5, -0.5))
    img = cam.capture()
    z = cam.capture(linear=False)                       # stored values through the response curve
    cam.move_to(0.0, 0.0)
    assert cam.read("RESPONSE_GAMMA") == pytest.approx(2.2)
    np.testing.assert_allclose(z**2.2, img, atol=1e-5)
    expected = sim.devices.optics.colour_exposure(
        sim.devices.rig.camera("camera", position=(0.01, -0.02, 0.0), focal_length_px=28.0, resolution=(24, 32),
                               principal_point=(15.5 + 1.5, 11.5 - 0.5)), exposure=0.5, flash=False)
    np.testing.assert_allclose(img, np.minimum(expected, 1.0), atol=1e-4)


def test_driver_refuses_out_of_range_before_anything_is_written(sim, link):
    cam, tof = ColourCamera(link), ToFCamera(link)
    before = len(sim.writes)
    with pytest.raises(RegisterRangeError, match="camera.EXPOSURE"):
        cam.configure(resolution=(32, 32), exposure=60.0)      # resolution fine, exposure not
    with pytest.raises(RegisterRangeError, match="tof.MODULATION_FREQUENCY"):
        tof.configure(exposure=0.001, modulation_frequency=1e9)
    with pytest.raises(RegisterRangeError, match="POSITION_X"):
        cam.move_to(5.0, 0.0)
    with pytest.raises(ValueError, match="read-only"):
        tof.write("WIDTH", 10)
    assert len(sim.writes) == before                            # nothing reached the devices


def test_device_itself_refuses_bad_raw_writes(sim, link):
    reg = ColourCamera(link).map["EXPOSURE"]
    with pytest.raises(DeviceExceptionError) as info:             # raw 0 < min: illegal data value
        link.attempt("raw write", lambda: link.write(3, reg.address, [0]))
    assert info.value.code == 3
    width = ToFCamera(link).map["WIDTH"]
    with pytest.raises(DeviceExceptionError) as info:             # read-only register
        link.attempt("raw write", lambda: link.write(1, width.address, [5]))
    assert info.value.code == 2


def test_flash_mask_checked_before_upload(sim, link):
    flash = FlashUnit(link)
    with pytest.raises(ValueError, match="LCD"):
        flash.load_mask(np.ones((10, 10)))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        flash.load_mask(np.full(flash.resolution, 1.5))


def test_dng_frames_are_linear_bayer(sim, link):
    pytest.importorskip("stages.acquire.dng")
    cam = ColourCamera(link)
    FlashUnit(link).disarm()
    cam.configure(resolution=(24, 32), focal_length_px=28.0, exposure=0.5, fmt="dng")
    img = cam.capture()
    cam.configure(fmt="png16")
    png = cam.capture()
    from scipy import ndimage

    grey = png.max(axis=-1)
    flat = ndimage.maximum_filter(grey, 3) - ndimage.minimum_filter(grey, 3) < 1e-3  # demosaic support
    assert flat.sum() > 100
    np.testing.assert_allclose(img[flat], png[flat], atol=2e-4)   # 16-bit raw vs 16-bit gamma PNG


def test_demosaic_is_exact_on_constant_colour():
    e = np.broadcast_to(np.array([0.2, 0.5, 0.8]), (6, 8, 3))
    np.testing.assert_allclose(demosaic_rggb(bayer_rggb(e) / 65535.0), e, atol=1e-5)


def test_a_failing_device_reports_its_error_bit_instead_of_timing_out(monkeypatch):
    with DeviceSimulator(seed=1) as s, ModbusLink(s.host, s.port) as ln:
        def broken(**kw):
            raise RuntimeError("sensor unplugged")
        monkeypatch.setattr(s.devices.optics, "tof_frame", broken)
        with pytest.raises(DeviceError, match="acquisition failed"):
            ToFCamera(ln, frame_timeout=10.0).trigger()
