"""Reading one checked 176x144 ToF frame over loopback Modbus TCP (target < 60 ms).

Runs ``holoflow device simulate`` in a separate process (so server and
client do not share a GIL), then times, each on its own link:

* the round trips: one register and 125 registers;
* the baseline, the sequential method: :meth:`ToFCamera.read_frame` on a
  link with ``connections=1`` (header, DEPTH, AMPLITUDE, header again,
  CRC-32: 2 x 203 + 2 reads, one request in flight);
* the same checked frame with the image reads spread over 2, 4 and 8
  TCP connections (``ModbusLink(connections=k)``, the driver's default is 4).

The configurations are timed interleaved (one frame of each per round), so
the baseline and the figures share the same machine load; the load average
is printed before and after. Then the same with the simulator in a thread of
this process (as the tests and the ``acquire`` stage run it, server and
client sharing one GIL). Prints medians, minima and quartiles: on a shared
2-core machine the minimum is the figure least disturbed by other processes.

    python tests/benchmarks/bench_modbus_frame.py [--repeat 30] [--connections 2 4 8]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path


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


def _cpu_ns(pid) -> int:
    """CPU time of every thread of process ``pid``, nanoseconds (/proc/PID/task/*/schedstat)."""
    total = 0
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            total += int((task / "schedstat").read_text().split()[0])
        except (OSError, IndexError, ValueError):
            pass  # a thread that just ended
    return total


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def measure(host, port, repeat, connections, server_pid=None) -> tuple[dict, dict]:
    import numpy as np

    from stages.acquire.devices.modbus import LinkPolicy, ModbusLink
    from stages.acquire.devices.tof_camera import ToFCamera

    policy = LinkPolicy(timeout=2.0, retries=0)
    ks = [1, *connections]
    links = {k: ModbusLink(host, port, policy=policy, connections=k) for k in ks}
    try:
        cams = {k: ToFCamera(link) for k, link in links.items()}
        cams[1].trigger()
        uid, block = cams[1].device_id, cams[1].map.blocks["DEPTH"]
        link = links[1]
        res = {"1 register": _time(lambda: link.read(uid, 0, 1), repeat * 10),
               "125 registers": _time(lambda: link.read(uid, block.address, 125), repeat * 10)}
        frames = {k: cam.read_frame() for k, cam in cams.items()}   # warm: connections opened
        for k, f in frames.items():  # every configuration reads the same, whole frame
            if not (np.array_equal(f.depth, frames[1].depth) and np.array_equal(f.amplitude, frames[1].amplitude)):
                raise AssertionError(f"connections={k} read a different frame than the sequential read")
        times = {k: [] for k in ks}
        cpu = {k: [0, 0] for k in ks}   # client, server CPU ns summed over the frames
        me = os.getpid()
        for _ in range(repeat):
            for k, cam in cams.items():
                c0, s0 = _cpu_ns(me), _cpu_ns(server_pid) if server_pid else 0
                t0 = time.perf_counter()
                cam.read_frame()
                times[k].append(time.perf_counter() - t0)
                cpu[k][0] += _cpu_ns(me) - c0
                cpu[k][1] += (_cpu_ns(server_pid) - s0) if server_pid else 0
        res["checked frame, sequential (connections=1) = BASELINE"] = times[1]
        cpus = {"checked frame, sequential (connections=1) = BASELINE": cpu[1]}
        for k in connections:
            res[f"checked frame, connections={k}"] = times[k]
            cpus[f"checked frame, connections={k}"] = cpu[k]
    finally:
        for link in links.values():
            link.close()
    return res, {name: (c / repeat, s / repeat) for name, (c, s) in cpus.items()}


def _report(title, res, cpu, before, after):
    print(f"\n{title} ({before} -> {after}):")
    for name, t in res.items():
        line = f"  {name:55s} {_stats(t)}"
        if name in cpu:
            c, s = cpu[name]
            line += f"  CPU/frame: this process {1e-6 * c:.1f} ms" + (f", simulator {1e-6 * s:.1f} ms" if s else "")
        print(line)
    base = statistics.median(res["checked frame, sequential (connections=1) = BASELINE"])
    best = min((k for k in res if k.startswith("checked frame, connections=")),
               key=lambda k: statistics.median(res[k]))
    med = statistics.median(res[best])
    print(f"  -> best: {best.split(', ')[1]}: median {1e3 * med:.2f} ms vs baseline {1e3 * base:.2f} ms "
          f"({base / med:.2f}x); target < 60 ms: {'met' if med < 0.060 else 'NOT met'} (median)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--connections", type=int, nargs="+", default=[2, 4, 8])
    a = ap.parse_args(argv)
    print("Modbus TCP over loopback, pymodbus 3.16; one checked ToF frame = 408 reads "
          f"(target < 60 ms); {os.cpu_count()} CPUs; repeat {a.repeat}, configurations interleaved")
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from stages.acquire.devices.simulator import main; "
                             "sys.exit(main(['simulate', '--port', '0']))"], stdout=subprocess.PIPE, text=True)
    try:
        port = int(re.search(r":(\d+) ", proc.stdout.readline()).group(1))
        before = _load()
        separate, cpu_sep = measure("127.0.0.1", port, a.repeat, a.connections, server_pid=proc.pid)
        after = _load()
    finally:
        proc.terminate()
        proc.wait(20)
    _report("simulator in a separate process", separate, cpu_sep, before, after)
    from stages.acquire.devices.simulator import DeviceSimulator

    with DeviceSimulator() as sim:
        before = _load()
        threaded, cpu_thr = measure(sim.host, sim.port, a.repeat, a.connections)
        after = _load()
    _report("simulator in a thread of this process (shares the GIL; CPU is both)", threaded, cpu_thr,
            before, after)
    return 0


if __name__ == "__main__":
    sys.exit(main())
