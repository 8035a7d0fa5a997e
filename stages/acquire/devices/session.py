"""One capture session with the rig: connect (or start the simulator), ToF, flash mask, light field.

:func:`capture` is what the ``acquire`` stage's kernel runs. It talks to the
devices only through the drivers, so the same code drives the simulator and
real hardware; every failure surfaces as a :class:`DeviceError` after the
configured retries, and nothing partial is returned.
"""

from __future__ import annotations

import contextlib

import numpy as np

from .colour_camera import ColourCamera
from .flash_unit import FlashUnit
from .modbus import LinkPolicy, ModbusLink
from .rig import Rig
from .tof_camera import ToFCamera

#: LCD units of full transmission (the thesis' 0..255 intensities).
I_MAX = 255.0


def rig_calibration(rig: Rig, *, resolution, focal_length_px):
    """The rig's exact geometry as a :class:`stages.acquire.calibration.Calibration`."""
    from stages.acquire.calibration import Calibration, device_at

    return Calibration(color=device_at((0.0, 0.0, 0.0), focal_length_px, tuple(resolution)),
                       tof=device_at(rig.tof_position, rig.tof_focal_length_px, rig.tof_resolution),
                       flash=device_at(rig.flash_position, rig.flash_focal_length_px, rig.flash_resolution),
                       attrs={"source": "rig (simulator geometry)"})


@contextlib.contextmanager
def connect(params, *, rig: Rig = Rig()):
    """Yield a :class:`ModbusLink` to the devices: a fresh simulator or ``host:port``.

    With ``params.device == "simulated"`` a :class:`DeviceSimulator` seeded
    with ``params.seed`` serves ``params.scene`` on a free port until the
    block ends.
    """
    policy = LinkPolicy(timeout=params.timeout, retries=params.retries, backoff=params.backoff)
    if params.device == "simulated":
        from .simulator import DeviceSimulator

        with DeviceSimulator(seed=params.seed, scene=params.scene, rig=rig) as sim:
            with ModbusLink(sim.host, sim.port, policy=policy, connections=params.connections) as link:
                yield link
    else:
        with ModbusLink(params.host, int(params.port), policy=policy, connections=params.connections) as link:
            yield link


def capture(params, *, calibration=None, rig: Rig = Rig()) -> dict:
    """Run one capture; returns the ``acquire`` node's arrays.

    Parameters
    ----------
    params : stages.acquire.capture.Params
    calibration : Calibration, optional
        Measured calibration; default the rig's nominal (for the simulator: exact) geometry.
    rig : Rig
        Device geometry of the simulator (and the nominal calibration).

    Returns
    -------
    dict
        ``tof_depth``, ``tof_amplitude``, ``filtered_depth`` (144, 176),
        ``flash_depth``, ``mask`` (768, 1024), ``lightfield`` (nv, nu, h, w, 3),
        and for multi-shot ``pilot_noflash``, ``pilot_flash`` (h, w, 3); float32.

    Raises
    ------
    DeviceError
        A device failed after the configured retries (nothing is returned).
    """
    calib = calibration or rig_calibration(rig, resolution=params.resolution,
                                           focal_length_px=params.focal_length_px)
    with connect(params, rig=rig) as link:
        tof = ToFCamera(link, frame_timeout=params.capture_timeout)
        flash = FlashUnit(link)
        camera = ColourCamera(link, capture_timeout=params.capture_timeout)
        tof.configure(modulation_frequency=params.modulation_frequency, exposure=params.tof_exposure)
        camera.configure(exposure=params.exposure, resolution=params.resolution,
                         focal_length_px=params.focal_length_px, fmt=params.format)
        flash.set_max_power(params.max_power)
        frame = tof.capture()
        out = {"tof_depth": frame.depth, "tof_amplitude": frame.amplitude}
        if params.mode == "multi-shot":
            result, pilots = _multi_shot(params, frame, calib, flash, camera)
            out.update(pilots)
            out["color_depth"] = result.color_depth
        else:
            result = _single_shot(params, frame, calib)
        out["filtered_depth"] = result.filtered_depth
        out["flash_depth"] = result.flash_depth
        mask = _flash_mask(params, result.mask)
        out["mask"] = mask
        out["lightfield"] = _light_field(params, flash, camera, mask)
    return {k: np.asarray(v, dtype=np.float32) for k, v in out.items()}


def _single_shot(params, frame, calib):
    from stages.acquire.flash import single_shot_mask

    return single_shot_mask(frame.depth, frame.amplitude, calib, d_off=params.d_off, i_sub=params.I_sub,
                            d_sub=params.d_sub, i_max=I_MAX,
                            filter_params={"median_threshold": params.median_threshold})


def _multi_shot(params, frame, calib, flash: FlashUnit, camera: ColourCamera):
    """Sect. 7.5 on the devices: exposure series, flash/no-flash pilots, then the refined mask.

    At the centre view: no-flash frames at ``exposure * f`` for every factor f of
    ``params.exposure_series`` give the camera response (Debevec–Malik, Eq. 7.14);
    the pilots are a no-flash and a full-power uniform-flash frame at ``exposure``.
    Pilots and series are the stored pixel values z (not linearised): the
    tone mapping works on the recovered response, not on the published one.
    """
    from stages.acquire.multishot import camera_response, multi_shot_mask

    camera.move_to(0.0, 0.0)
    flash.disarm()
    series = []
    for factor in params.exposure_series:
        camera.configure(exposure=params.exposure * factor)
        series.append(camera.capture(linear=False))
    camera.configure(exposure=params.exposure)
    no_flash = camera.capture(linear=False)
    flash.load_mask(np.ones(flash.resolution, np.float32))
    flash.arm()
    try:
        with_flash = camera.capture(linear=False)
    finally:
        flash.disarm()
    g = camera_response(series, [params.exposure * f for f in params.exposure_series])
    result = multi_shot_mask(frame.depth, frame.amplitude, no_flash, with_flash, calib, d_off=params.d_off,
                             i_sub=params.I_sub, d_sub=params.d_sub, i_max=I_MAX, response=g,
                             filter_params={"median_threshold": params.median_threshold})
    gamma = float(camera.read("RESPONSE_GAMMA"))
    pilots = {"pilot_noflash": no_flash ** gamma, "pilot_flash": with_flash ** gamma}
    return result, pilots


def _flash_mask(params, adaptive):
    """The LCD mask actually fired: adaptive, a plain flash set for the subject, or none."""
    if params.flash == "adaptive":
        return np.clip(adaptive, 0.0, 1.0)
    if params.flash == "plain":
        return np.full(adaptive.shape[:2], min(params.I_sub / I_MAX, 1.0), np.float32)
    return np.zeros(adaptive.shape[:2], np.float32)


def _light_field(params, flash: FlashUnit, camera: ColourCamera, mask) -> np.ndarray:
    """Every grid view under the same flash mask: LF[v, u, t, s, c]."""
    nv, nu = params.grid
    h, w = params.resolution
    lf = np.empty((nv, nu, h, w, 3), np.float32)
    if params.flash != "off":
        flash.load_mask(mask)
        flash.arm()
    else:
        flash.disarm()
    try:
        for v, u, x, y, sx, sy in params.views():
            camera.move_to(x, y, sensor_shift=(sx, sy))
            lf[v, u] = camera.capture()
    finally:
        with contextlib.suppress(Exception):
            flash.disarm()
    return lf
