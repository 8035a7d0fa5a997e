"""The flash rig's devices over Modbus TCP, and their simulator (thesis ch. 7).

* :mod:`.registers` — the register map of ``data_schema/modbus_registers.json``
  (units, ranges, scaling; values refused before anything is written);
* :mod:`.modbus` — :class:`ModbusLink` with explicit timeouts, retries, backoff
  and reconnects, and the :class:`DeviceError` family (one-line messages);
* drivers: :class:`ToFCamera` (block reads checked by frame counter and
  CRC-32, torn frames re-read), :class:`FlashUnit`, :class:`ColourCamera`;
* :class:`DeviceSimulator` / :func:`start_simulator` — a pymodbus server on
  127.0.0.1 serving all three over one synthetic scene, with fault injection
  (``holoflow device simulate``: :func:`simulator.main`);
* :func:`session.capture` — one capture as the ``acquire`` stage runs it.

pymodbus is imported only when a link connects or a simulator starts.
"""

from .colour_camera import CameraError, ColourCamera
from .flash_unit import FlashUnit, FlashUnitError
from .modbus import (DeviceConnectionError, DeviceError, DeviceExceptionError, DeviceTimeoutError, LinkPolicy,
                     ModbusLink, TornFrameError)
from .registers import RegisterRangeError, load_register_map
from .rig import Rig
from .simulator import DeviceSimulator, start_simulator
from .tof_camera import ToFCamera, ToFFrame

__all__ = ["CameraError", "ColourCamera", "DeviceConnectionError", "DeviceError", "DeviceExceptionError",
           "DeviceSimulator", "DeviceTimeoutError", "FlashUnit", "FlashUnitError", "LinkPolicy", "ModbusLink",
           "RegisterRangeError", "Rig", "ToFCamera", "ToFFrame", "TornFrameError", "load_register_map",
           "start_simulator"]
