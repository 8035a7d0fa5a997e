"""Benchmark: propagate() on a 1024² complex64 field with 2x padding, against a plain numpy run.

Prints, for ``rs`` and ``asm``: the first call (transfer function built), the
repeated call (transfer function cached), the same-run numpy reference
(numpy FFT, complex128, transfer function rebuilt every call), their ratios,
the peak traced memory of each call against the bytes of the padded array,
and the numpy / scipy FFT-pair ceilings on this machine.

    python tests/benchmarks/bench_propagate.py [--n 1024] [--repeat 5]

Timings are the median of ``--repeat`` runs; the machine is shared, so they
are noisy — run it twice.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
import tracemalloc

import numpy as np
import scipy.fft

from stages.optics.cache import TRANSFER_CACHE
from stages.optics.propagate import propagate

LAM, PITCH = 0.5e-6, 2e-6
DIST = {"rs": 0.1, "asm": 0.05}


def numpy_reference(u, method, distance):
    """The plain numpy way: complex128, np.fft, transfer function rebuilt every call."""
    n = u.shape[0]
    m = 2 * n
    u = u.astype(np.complex128)
    if method == "rs":
        d = np.fft.fftfreq(m, 1.0 / m) * PITCH  # cyclic lags
        dx, dy = np.meshgrid(d, d)
        r = np.sqrt(dx**2 + dy**2 + distance**2)
        k = 2 * np.pi / LAM
        g = distance / (1j * LAM) * PITCH**2 * np.exp(1j * k * r) / r**2 * (1 + 1j / (k * r))
        h = np.fft.fft2(g)
    else:
        f = np.fft.fftfreq(m, PITCH)
        fx, fy = np.meshgrid(f, f)
        arg = 1 / LAM**2 - fx**2 - fy**2
        lim = 1 / (LAM * np.sqrt((2 * distance / (m * PITCH)) ** 2 + 1))
        h = np.exp(2j * np.pi * distance * np.sqrt(np.maximum(arg, 0)))
        h[(arg <= 0) | (np.abs(fx) > lim) | (np.abs(fy) > lim)] = 0
    pad = np.zeros((m, m), np.complex128)
    pad[:n, :n] = u
    return np.fft.ifft2(np.fft.fft2(pad) * h)[:n, :n]


def timed(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e3


def traced_peak(fn):
    tracemalloc.start()
    tracemalloc.reset_peak()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def fft_ceiling(m, repeat):
    a64 = (np.random.default_rng(0).standard_normal((m, m)) + 0j).astype(np.complex64)
    a128 = a64.astype(np.complex128)
    flops = 2 * 5 * m * m * math.log2(m * m)
    t_np = timed(lambda: np.fft.ifft2(np.fft.fft2(a128)), repeat)
    t_sp = timed(lambda: scipy.fft.ifft2(scipy.fft.fft2(a64, workers=-1), workers=-1), repeat)
    print(f"FFT pair ceiling at {m}²: numpy complex128 {t_np:7.1f} ms ({flops / t_np / 1e6:.2f} GFLOP/s), "
          f"scipy.fft complex64 workers=-1 {t_sp:7.1f} ms ({flops / t_sp / 1e6:.2f} GFLOP/s)")
    return t_np, t_sp


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    n, repeat = args.n, args.repeat
    m = 2 * n
    padded_bytes = m * m * np.dtype(np.complex64).itemsize
    rng = np.random.default_rng(1)
    u = (rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))).astype(np.complex64)
    print(f"field {n}² complex64, padding 2 -> {m}² (padded array {padded_bytes / 2**20:.0f} MiB); "
          f"median of {repeat}; shared 2-core machine, figures as measured")
    t_np_fft, t_sp_fft = fft_ceiling(m, repeat)
    for method in ("rs", "asm"):
        z = DIST[method]
        call = lambda: propagate(u, pitch=PITCH, wavelength=LAM, distance=z, method=method)  # noqa: E731

        def first():
            TRANSFER_CACHE.clear()
            call()

        t_ref = timed(lambda: numpy_reference(u, method, z), repeat)
        t_first = timed(first, repeat)
        call()
        t_cached = timed(call, repeat)
        TRANSFER_CACHE.clear()
        peak_first = traced_peak(call)
        peak_cached = traced_peak(call)
        err = np.linalg.norm(call() - numpy_reference(u, method, z)) / np.linalg.norm(
            numpy_reference(u, method, z))
        print(f"{method:>4}: numpy reference {t_ref:7.1f} ms | first call {t_first:7.1f} ms "
              f"({t_first / t_ref:.2f}x, goal <= 0.6x) | cached {t_cached:7.1f} ms "
              f"({t_cached / t_ref:.2f}x, goal <= 0.3x; {t_cached / t_sp_fft:.2f}x the scipy FFT pair, "
              f"{t_cached / t_np_fft:.2f}x the numpy FFT pair)")
        print(f"      peak traced memory: first call {peak_first / padded_bytes:.2f}x, cached call "
              f"{peak_cached / padded_bytes:.2f}x the padded array (goal <= 3x); "
              f"relative difference to the reference {err:.1e}")


if __name__ == "__main__":
    main()
