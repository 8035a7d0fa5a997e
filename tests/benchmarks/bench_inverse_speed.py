"""Speed of the inverse mapping: a 4096^2 hologram into 32 x 32 views of 256^2 pixels (target < 10 s).

Run: python tests/benchmarks/bench_inverse_speed.py [--workers N]
Prints the stage's wall time (all tiles through stages.contract.run_plan) and, as the
same-run baseline, the time of the 1024 bare 256^2 FFTs it cannot avoid.
"""

import argparse
import time

import numpy as np
import scipy.fft

from stages import inverse
from stages.contract import NodeView, run_plan


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--views", type=int, default=32)
    ap.add_argument("--pixels", type=int, default=256)
    args = ap.parse_args()
    n, nv, w = args.size, args.views, args.pixels
    lam, pitch = 0.5e-6, 1e-6
    rng = np.random.default_rng(0)
    field = np.empty((1, 1, n, n), np.complex64)
    field.real = rng.standard_normal((n, n), dtype=np.float32)
    field.imag = rng.standard_normal((n, n), dtype=np.float32)
    attrs = dict(pitch=pitch, wavelengths=[lam], shape=[n, n], z=0.0, grid=[nv, nv], resolution=[w, w],
                 baseline=n * pitch / nv, focal_length_px=2.5 * w, focus_distance=50e-3,
                 disparity_range=[0.0, 0.0], channels=1, amplitude="unit")
    node = NodeView.from_numpy({"field": field}, attrs)
    params = inverse.Params(aperture=w * pitch, view_rows_per_tile=1)

    t0 = time.perf_counter()
    out = run_plan(inverse.STAGE, {"hologram": node}, params)
    t_stage = time.perf_counter() - t0
    lf = out.arrays["lightfield"]

    blocks = (rng.standard_normal((16, w, w)) + 1j * rng.standard_normal((16, w, w))).astype(np.complex64)
    t0 = time.perf_counter()
    for _ in range(nv * nv // 16):
        scipy.fft.fft2(blocks)
    t_fft = time.perf_counter() - t0

    print(f"hologram {n}^2 complex64 -> light field {tuple(lf.shape)} (aperture {out.attrs['aperture_samples']} samples)")
    print(f"inverse stage (run_plan, {nv} tiles): {t_stage:.2f} s   target < 10 s   {'PASS' if t_stage < 10 else 'FAIL'}")
    print(f"baseline, {nv * nv} bare {w}^2 complex64 FFTs (scipy.fft, 1 worker): {t_fft:.2f} s")


if __name__ == "__main__":
    main()
