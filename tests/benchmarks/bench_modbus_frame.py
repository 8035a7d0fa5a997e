"""Reading one 176x144 ToF frame over loopback Modbus TCP (target < 60 ms).

Runs ``holoflow device simulate`` in a separate process (so server and
client do not share a GIL), then times, over the same connection:

* the baseline: one-register and 125-register round trips;
* one 176x144 uint16 image (DEPTH, 25,344 registers = 203 reads of <= 125);
* the whole checked frame of :meth:`ToFCamera.read_frame` (header, DEPTH,
  AMPLITUDE, header again, CRC-32: 2 x 203 + 2 reads).

Also the same with the simulator in a thread of this process (as the
tests and the ``acquire`` stage run it). Prints medians, minima and
quartiles: on a shared 2-core machine the minimum is the figure least
disturbed by other processes.

    python tests/benchmarks/bench_modbus_frame.py [--repeat 30]
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import time


def _stats(times):
    q = statistics.quantiles(times, n=4)
    return (f"median {1e3 * statistics.median(times):7.2f} ms  min {1e3 * min(times):7.2f} ms  "
            f"(quartiles {1e3 * q[0]:.2f}-{1e3 * q[2]:.2f} ms)")


def _time(fn, repeat):
    fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def measure(host, port, repeat) -> dict:
    from stages.acquire.devices.modbus import LinkPolicy, ModbusLink
    from stages.acquire.devices.tof_camera import ToFCamera

    with ModbusLink(host, port, policy=LinkPolicy(timeout=2.0, retries=0)) as link:
        tof = ToFCamera(link)
        tof.trigger()
        depth = tof.map.blocks["DEPTH"]
        uid = tof.device_id
        res = {
            "1 register": _time(lambda: link.read(uid, 0, 1), repeat * 10),
            "125 registers": _time(lambda: link.read(uid, depth.address, 125), repeat * 10),
            "depth image 176x144 (203 reads)": _time(lambda: link.read_block(uid, depth.address, depth.count), repeat),
            "checked ToF frame, depth + amplitude (408 reads)": _time(tof.read_frame, repeat),
        }
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    a = ap.parse_args(argv)
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from stages.acquire.devices.simulator import main; "
                             "sys.exit(main(['simulate', '--port', '0']))"], stdout=subprocess.PIPE, text=True)
    try:
        port = int(re.search(r":(\d+) ", proc.stdout.readline()).group(1))
        separate = measure("127.0.0.1", port, a.repeat)
    finally:
        proc.terminate()
        proc.wait(20)
    from stages.acquire.devices.simulator import DeviceSimulator

    with DeviceSimulator() as sim:
        threaded = measure(sim.host, sim.port, a.repeat)
    print("Modbus TCP over loopback, pymodbus 3.16 sync client (target: one ToF frame < 60 ms; "
          "DEPENDENCIES.md: ~40 ms for 25,344 registers)")
    for title, res in (("simulator in a separate process", separate),
                       ("simulator in a thread of this process", threaded)):
        print(f"\n{title}:")
        for name, t in res.items():
            print(f"  {name:50s} {_stats(t)}")
        floor = statistics.median(res["125 registers"]) * 203
        print(f"  {'baseline: 203 x one 125-register round trip':50s} median {1e3 * floor:7.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
