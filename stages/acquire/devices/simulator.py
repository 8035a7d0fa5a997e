"""The device simulator: a real pymodbus Modbus TCP server for the ToF camera, flash and camera.

``holoflow device simulate [--port N] [--faults ...]`` runs it in the
foreground; tests and the demo use :class:`DeviceSimulator` (or
:func:`start_simulator`), which serves on a free port of 127.0.0.1 from a
background thread. Registers follow ``data_schema/modbus_registers.json``;
the images come from :class:`~stages.acquire.devices.sim_optics.SimulatedOptics`.

Faults
------
A fault is ``KIND[:TIMES[:ARG]]``; each fires on the ToF frame read that
reaches the ``fault_block``-th 125-register block of DEPTH (mid-frame), one
pending fault per frame read, in the order given, ``TIMES`` times (default 1):

``drop``
    close the connection before answering.
``late[:TIMES[:SECONDS]]``
    answer after SECONDS (default 1.0) — later than a client's timeout.
``exception[:TIMES[:CODE]]``
    answer with Modbus exception CODE (default 6, device busy).
``torn``
    acquire a new frame into the registers while the old one is being read.
"""

from __future__ import annotations

import argparse
import asyncio
import concurrent.futures
import logging
import signal
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

from .sim_devices import SimulatedDevices

FAULT_KINDS = ("drop", "late", "exception", "torn")
HOST = "127.0.0.1"


@dataclass
class Fault:
    """One injected fault: ``kind`` fires ``times`` more times with argument ``arg``."""

    kind: str
    times: int = 1
    arg: float | None = None

    @classmethod
    def parse(cls, spec: str) -> "Fault":
        """``"late:2:0.5"`` -> Fault("late", 2, 0.5)."""
        parts = str(spec).split(":")
        kind = parts[0].strip().lower()
        if kind not in FAULT_KINDS or len(parts) > 3:
            raise ValueError(f"fault {spec!r} must be KIND[:TIMES[:ARG]] with KIND one of {FAULT_KINDS}")
        try:
            times = int(parts[1]) if len(parts) > 1 and parts[1] else 1
            arg = float(parts[2]) if len(parts) > 2 else None
        except ValueError:
            raise ValueError(f"fault {spec!r}: TIMES must be an integer and ARG a number") from None
        if times < 0:
            raise ValueError(f"fault {spec!r}: TIMES must be >= 0")
        if kind == "exception" and arg is not None and int(arg) not in range(1, 12):
            raise ValueError(f"fault {spec!r}: a Modbus exception code is 1..11")
        return cls(kind, times, arg)


class DeviceSimulator:
    """The three simulated devices behind one Modbus TCP server in a background thread.

    Parameters
    ----------
    port : int
        TCP port on 127.0.0.1; 0 picks a free one (see :attr:`port` after :meth:`start`).
    seed : int
        Seeds every ToF frame's noise (frame k uses ``default_rng([seed, k])``),
        so a capture against a fresh simulator is reproducible.
    faults : sequence of str or Fault
        Faults to inject (module docstring).
    scene : str or Scene
        A named scene of :func:`stages.scene.scenes.get` or a Scene object.
    frame_dir : path, optional
        Where camera frames and flash masks are exchanged (a temporary directory
        by default, removed by :meth:`stop`).
    fault_block : int
        Which 125-register block of a frame read triggers a fault.
    optics : dict
        Keyword arguments of :class:`SimulatedOptics` (and ``rig``).
    """

    def __init__(self, *, port: int = 0, seed: int = 0, faults=(), scene="patches", frame_dir=None,
                 fault_block: int = 2, **optics):
        self.requested_port, self.seed = int(port), int(seed)
        self.faults = [f if isinstance(f, Fault) else Fault.parse(f) for f in faults]
        self.fault_block = int(fault_block)
        self.fired: list[str] = []
        self.writes: list[tuple[str, str, object]] = []
        self._scene, self._optics_kw, self._frame_dir = scene, optics, frame_dir
        self._tmp = None
        self._thread = None
        self._loop = None
        self._server = None
        self._ready = threading.Event()
        self._error = None
        self.port = None
        self.host = HOST
        self.devices: SimulatedDevices | None = None

    # --- life cycle -----------------------------------------------------------------------

    def start(self) -> "DeviceSimulator":
        """Start serving (returns once the port is listening)."""
        if self._thread is not None:
            raise RuntimeError("simulator already started")
        if self._frame_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="holoflow-sim-")
            frame_dir = Path(self._tmp.name)
        else:
            frame_dir = Path(self._frame_dir)
            frame_dir.mkdir(parents=True, exist_ok=True)
        self.devices = SimulatedDevices(self._resolve_scene(), frame_dir=frame_dir, seed=self.seed,
                                        **self._optics_kw)
        self._thread = threading.Thread(target=self._run, name="holoflow-device-simulator", daemon=True)
        self._thread.start()
        if not self._ready.wait(60):
            self._error = TimeoutError("not listening after 60 s")
        if self._error is not None:
            self._thread.join(5)
            self._thread = None
            if self._tmp is not None:
                self._tmp.cleanup()
                self._tmp = None
            raise RuntimeError(f"device simulator could not start on {HOST}:{self.requested_port}: "
                               f"{self._error}") from None
        return self

    def stop(self) -> None:
        """Stop serving and close every connection."""
        if self._thread is None:
            return
        if self._loop is not None and self._server is not None:
            fut = asyncio.run_coroutine_threadsafe(self._server.shutdown(), self._loop)
            try:
                fut.result(10)
            except (Exception, asyncio.CancelledError, concurrent.futures.CancelledError):  # noqa: BLE001
                pass  # the loop may already be gone
        self._thread.join(10)
        self._thread = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    @property
    def address(self) -> tuple[str, int]:
        return self.host, self.port

    def _resolve_scene(self):
        if not isinstance(self._scene, str):
            return self._scene
        from stages.scene import scenes

        return scenes.get(self._scene)

    def _run(self):
        logging.getLogger("pymodbus").setLevel(logging.CRITICAL)
        loop = asyncio.new_event_loop()
        self._loop = loop
        asyncio.set_event_loop(loop)
        try:
            loop.run_until_complete(self._serve())
        except Exception as exc:  # noqa: BLE001 - reported by start()
            self._error = exc
            self._ready.set()
        finally:
            loop.close()

    async def _serve(self):
        from pymodbus.server import ModbusTcpServer

        sim_devices = self.devices.sim_devices(self._action)
        server = ModbusTcpServer(sim_devices, address=(HOST, self.requested_port))
        await server.serve_forever(background=True)
        if server.transport is None:
            raise OSError(f"port {self.requested_port} is not free")
        self._server = server
        self.port = server.transport.sockets[0].getsockname()[1]
        self.devices.attach(server, asyncio.get_running_loop())
        self._ready.set()
        await server.serving
        pending = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        for task in pending:  # late answers still sleeping, captures in flight
            task.cancel()
        await asyncio.gather(*pending, return_exceptions=True)

    # --- request hook ---------------------------------------------------------------------

    async def _action(self, device: str, function_code, start_address, address, count, registers, values):
        """pymodbus SimDevice action: faults, then the device's own behaviour."""
        from pymodbus.constants import ExcCodes

        if values is None and device == "tof":
            block = self.devices.map["tof"].blocks["DEPTH"]
            if address == block.address + 125 * self.fault_block:
                fault = next((f for f in self.faults if f.times > 0), None)
                if fault is not None:
                    fault.times -= 1
                    self.fired.append(fault.kind)
                    if fault.kind == "drop":
                        for conn in list(self._server.active_connections.values()):
                            if conn.transport is not None:
                                conn.transport.abort()
                        return ExcCodes.DEVICE_FAILURE
                    if fault.kind == "late":
                        await asyncio.sleep(1.0 if fault.arg is None else fault.arg)
                    elif fault.kind == "exception":
                        return ExcCodes(int(fault.arg or 6))
                    elif fault.kind == "torn":
                        self.devices.acquire_tof()
            return None
        if values is not None:
            return await self.devices.on_write(device, address, list(values), self.writes)
        return None


def start_simulator(**kwargs) -> DeviceSimulator:
    """Start a :class:`DeviceSimulator` on a free port of 127.0.0.1 (stop it with ``.stop()``)."""
    return DeviceSimulator(**kwargs).start()


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="holoflow device", description="The rig's device simulator.")
    sub = p.add_subparsers(dest="command", required=True, metavar="simulate")
    s = sub.add_parser(
        "simulate", prog="holoflow device simulate",
        help="serve the simulated ToF camera, flash unit and colour camera over Modbus TCP",
        description="Serve the simulated ToF camera (unit 1), flash unit (unit 2) and colour camera "
                    "(unit 3) over Modbus TCP on 127.0.0.1; registers in data_schema/modbus_registers.json.")
    s.add_argument("--port", type=int, default=5020, help="TCP port (0: a free one; default 5020)")
    s.add_argument("--faults", nargs="*", default=[], metavar="KIND[:TIMES[:ARG]]",
                   help="inject faults on ToF frame reads: drop, late[:TIMES[:SECONDS]], "
                        "exception[:TIMES[:CODE]], torn")
    s.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    s.add_argument("--scene", default="patches", help="named scene (default patches: diffuse patches at 1-6 m)")
    s.add_argument("--frame-dir", default=None, help="directory for camera frames and flash masks")
    return p


def main(argv=None) -> int:
    """``holoflow device simulate [...]`` (``argv`` starts with "simulate"): serve until interrupted.

    Prints one line with the address once listening; SIGINT or SIGTERM stops
    it (exit status 0); a bad option or a busy port prints one line, status 2.
    """
    args = _parser().parse_args(argv)
    try:
        sim = DeviceSimulator(port=args.port, seed=args.seed, faults=args.faults, scene=args.scene,
                              frame_dir=args.frame_dir)
        sim.start()
    except (ValueError, RuntimeError, KeyError, OSError) as exc:
        print(f"holoflow device simulate: {exc}")
        return 2
    print(f"holoflow device simulator listening on {sim.host}:{sim.port} "
          f"(tof unit 1, flash unit 2, camera unit 3; frames in {sim.devices.frame_dir}); Ctrl-C stops it",
          flush=True)
    stop = threading.Event()
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set()) if in_main else None
    try:
        while not stop.wait(0.2):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)
        sim.stop()
    return 0

