"""Exact point-source kernel throughput: numba float32 + accurate phase split vs numpy float64.

Run: python tests/benchmarks/bench_hologram_kernel.py [--sources N] [--side S]

Prints million point-pixel evaluations per second (one evaluation = one source, one hologram
sample, one wavelength: one A e^{i(kr+phi)}/r) for the numba kernel with 1 and 3 wavelengths,
and the same-run numpy float64 reference (the baseline), plus the numba kernel's relative RMS
error against that reference. The issue's target is >= 150 M/s on the 2-core machine.
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))

from stages.holo.pointsum import point_sum, point_sum_reference  # noqa: E402


def sources(n, rng):
    pos = np.c_[rng.uniform(-5e-4, 5e-4, n), rng.uniform(-5e-4, 5e-4, n), -rng.uniform(0.05, 0.15, n)]
    return pos, rng.uniform(0.5, 1, (n, 3)), rng.uniform(0, 2 * np.pi, n)


def best_of(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sources", type=int, default=2000)
    ap.add_argument("--side", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    pos, amp, ph = sources(args.sources, rng)
    shape = (args.side, args.side)
    p = 4e-6
    kw = dict(origin=(-args.side / 2 * p,) * 2, pitch=p, positions=pos, phases=ph)
    rgb = (633e-9, 532e-9, 450e-9)
    point_sum((8, 8), amplitudes=amp, wavelengths=rgb, **kw)  # compile
    print(f"# {args.sources} sources x {args.side}^2 samples, best of {args.repeat}; cores: {os.cpu_count()}; "
          f"load average {os.getloadavg()[0]:.1f}")
    print("| kernel | wavelengths | M evaluations/s |")
    print("|---|---|---|")
    for label, wl, a in (("numba float32 (accurate phase split)", rgb[1:2], amp[:, :1]),
                         ("numba float32 (accurate phase split)", rgb, amp)):
        dt, out = best_of(lambda: point_sum(shape, amplitudes=a, wavelengths=wl, **kw), args.repeat)
        print(f"| {label} | {len(wl)} | {args.sources * args.side ** 2 * len(wl) / dt / 1e6:.0f} |")
    # numpy float64 reference on a subset (it is ~10x slower), same run
    n_ref = max(args.sources // 10, 1)
    kw_ref = dict(kw, positions=pos[:n_ref], phases=ph[:n_ref])
    dt, ref = best_of(lambda: point_sum_reference(shape, amplitudes=amp[:n_ref, :1], wavelengths=rgb[1:2],
                                                  **kw_ref), 1)
    print(f"| numpy float64 reference (baseline) | 1 | {n_ref * args.side ** 2 / dt / 1e6:.0f} |")
    got = point_sum(shape, amplitudes=amp[:n_ref, :1], wavelengths=rgb[1:2], **kw_ref)
    err = np.sqrt(np.mean(np.abs(got - ref) ** 2) / np.mean(np.abs(ref) ** 2))
    print(f"\nrelative RMS error numba vs numpy float64: {err:.2e} (sources 5-15 cm away, 532 nm)")


if __name__ == "__main__":
    main()
