"""Render speed: a 1024^2 wave-camera view of a 4096^2 hologram already in memory (issue 6).

Run: python tests/benchmarks/bench_render_speed.py [--n 4096] [--repeat 3]

The hologram is a seeded complex Gaussian field (a diffuse object: the render cost does not
depend on the content), pitch b/2048 with b = 1 cm as in bench_hologram_scale.py, one
wavelength (633 nm), the whole 4096^2 as aperture, f_px 1 % above the shortest focal length
the pitch allows at 1024^2 pixels. Timed: ``run_plan(render.STAGE, ...)`` for a camera on the
hologram plane (target < 1 s) and 10 cm in front of it, best of ``--repeat`` after one warm-up
run (numba compilation), cold (the transfer-function and pupil caches emptied before each run:
a camera with a new lens setting or distance) and warm (the same camera again: both cached).
Baseline of the same run: one scipy.fft complex64 FFT pair
(fft2 + ifft2) of the same 4096^2 size on 2 workers. The load average is printed beside the
figures (the machine is shared).
"""

import argparse
import math
import os
import sys
import time

import numpy as np
import scipy.fft

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))

from stages import render  # noqa: E402
from stages.contract import NodeView, run_plan  # noqa: E402
from stages.holo.wavecam import PUPIL_CACHE  # noqa: E402
from stages.optics.cache import TRANSFER_CACHE  # noqa: E402

WAVELENGTH = 633e-9
PITCH = 0.01 / 2048


def clear_caches():
    TRANSFER_CACHE.clear()
    PUPIL_CACHE.clear()


def best_of(fn, repeat, before=None):
    times = []
    for _ in range(repeat):
        if before:
            before()
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4096, help="hologram (and aperture) samples per side")
    ap.add_argument("--resolution", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    n, res = args.n, args.resolution
    rng = np.random.default_rng(0)
    field = np.empty((1, 1, n, n), np.complex64)
    field.real = rng.standard_normal((n, n), np.float32)
    field.imag = rng.standard_normal((n, n), np.float32)
    node = NodeView.from_numpy({"field": field}, {"pitch": PITCH, "wavelengths": [WAVELENGTH], "shape": [n, n],
                                                  "z": 0.0})
    sin_max = WAVELENGTH / (2 * PITCH)
    f_px = (res / 2) / (sin_max / math.sqrt(1 - sin_max ** 2)) * 1.01

    pair = np.ascontiguousarray(field[0, 0])
    fft = best_of(lambda: scipy.fft.ifft2(scipy.fft.fft2(pair, workers=2), workers=2), args.repeat)
    print(f"# load average {' '.join(f'{x:.1f}' for x in os.getloadavg())} (1, 5, 15 min); {os.cpu_count()} cores")
    print(f"hologram {n}^2 complex64, pitch {PITCH * 1e6:.3f} um, lambda {WAVELENGTH * 1e9:.0f} nm, "
          f"aperture {n} samples, view {res}^2, f_px {f_px:.0f}")
    print(f"baseline: scipy.fft fft2 + ifft2 pair, {n}^2 complex64, 2 workers: {fft:.3f} s")
    print("| camera | cold (s) | warm (s) | cold / FFT pair |")
    print("|---|---|---|---|")
    for z in (0.0, 0.1):
        p = render.Params(position=(0.0, 0.0, z), resolution=(res, res), focal_length_px=f_px,
                          aperture=n * PITCH, focus_distance=2.2 + z)
        run_plan(render.STAGE, {"hologram": node}, p)  # warm-up
        cold = best_of(lambda: run_plan(render.STAGE, {"hologram": node}, p), args.repeat, clear_caches)
        warm = best_of(lambda: run_plan(render.STAGE, {"hologram": node}, p), args.repeat)
        print(f"| {'on the hologram plane' if z == 0 else '10 cm in front'} | {cold:.3f} | {warm:.3f} | "
              f"{cold / fft:.1f} |")
    print(f"# load average {' '.join(f'{x:.1f}' for x in os.getloadavg())} after")


if __name__ == "__main__":
    main()
