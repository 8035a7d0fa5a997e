"""Layered vs exact evaluator on one hologram chunk of a light field (same run, same sources).

Run: python tests/benchmarks/bench_hologram_layered.py [--views 64] [--side 256]

A 3x3-view light field of random colours on depths 0.9-1.1 m (b = 1 cm, f_px = w / 0.8),
one wavelength b / (2 f_px); the central side x side chunk is evaluated by both evaluators.
Prints both times, the speed-up and the relative RMS error of the layered field against the
exact one (issue target: >= 10x at < 1 %).
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))

from stages.contract import NodeView  # noqa: E402
from stages.hologram import Params, chunk_sources, evaluate_chunk  # noqa: E402
from stages.holo.tiles import derive_geometry  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--views", type=int, default=64, help="view side in pixels")
    ap.add_argument("--side", type=int, default=256, help="chunk side in hologram samples")
    ap.add_argument("--tolerance", type=float, default=0.01)
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    h = w = args.views
    f, b, zf = w / 0.8, 0.01, 1.0
    attrs = dict(grid=[3, 3], resolution=[h, w], baseline=b, focal_length_px=f, focus_distance=zf,
                 disparity_range=[-1, 1], channels=3)
    lf = rng.uniform(0, 1, (3, 3, h, w, 3)).astype(np.float32)
    depth = rng.uniform(0.9, 1.1, (3, 3, h, w)).astype(np.float32)
    node = NodeView.from_numpy({"lightfield": lf, "depth": depth,
                                "disparity": (f * b * (1 / depth - 1 / zf)).astype(np.float32)}, attrs)
    times, fields = {}, {}
    for ev in ("exact", "layered"):
        p = Params(evaluator=ev, wavelengths=(b / (2 * f),), tolerance=args.tolerance)
        g = derive_geometry(attrs, wavelengths=p.wavelengths, overlap=p.overlap)
        c0 = g.shape[0] // 2 - args.side // 2
        rows = cols = slice(c0, c0 + args.side)
        origin = ((c0 - g.shape[0] / 2) * g.pitch,) * 2
        views = chunk_sources(g, {"lightfield": node}, rows, cols, p)
        evaluate_chunk(g, views, (8, 8), origin, p)  # compile
        t = time.perf_counter()
        fields[ev] = evaluate_chunk(g, views, (args.side, args.side), origin, p)
        times[ev] = time.perf_counter() - t
    n_src = sum(1 for _ in views) * h * w
    err = np.sqrt(np.mean(np.abs(fields["layered"] - fields["exact"]) ** 2) / np.mean(np.abs(fields["exact"]) ** 2))
    print(f"# hologram {g.shape}, chunk {args.side}^2, {len(views)} overlapping views ({n_src} sources), "
          f"load average {os.getloadavg()[0]:.1f}")
    print("| evaluator | time (s) | speed-up | relative RMS error vs exact |")
    print("|---|---|---|---|")
    print(f"| exact (baseline) | {times['exact']:.2f} | 1.0x | - |")
    print(f"| layered (tolerance {args.tolerance:g}) | {times['layered']:.2f} | "
          f"{times['exact'] / times['layered']:.1f}x | {err:.2e} |")


if __name__ == "__main__":
    main()
