"""Speckle contrast (std/mean) on a flat diffuse patch: hologram sets and random-phase iterations.

Run: python tests/benchmarks/bench_speckle.py [--oversampling 1.0]

A 3x3-view light field (24x24 px, f_px = 30, b = 1 cm) of a uniform grey plane at disparity
0.3 px (non-integer, so corresponding rays are not pixel-aligned) is turned into holograms with
n = 1, 2, 4, 8 sets (Sect. 6.3.2) and with N = 1, 10, 70 random-phase iterations (Sect. 4.4.5,
mean and max composition); each is rendered by the wave camera at the centre camera and at a
novel position between four cameras; the contrast is measured over the central 12x12 pixels.
The issue's check: two sets cut the n = 1 contrast by at least 40 %.
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))

from stages import hologram, render  # noqa: E402
from stages.contract import run_plan  # noqa: E402
from stages.speckle import speckle_contrast  # noqa: E402
from tests.hologram.tiny import lf_attrs, plane_lightfield  # noqa: E402

DISPARITY = 0.3


def contrast(node, x, depth, composition="mean"):
    img = run_plan(render.STAGE, {"hologram": node}, render.Params(
        position=(x, x, 0.0), look_at=(x, x, -1.0), sensor_shift=True, focus_distance=depth,
        composition=composition)).arrays["image"][:]
    return speckle_contrast(img[6:18, 6:18, 1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--oversampling", type=float, default=1.0)
    args = ap.parse_args()
    attrs = lf_attrs(resolution=(24, 24), focal_length_px=30.0, disparity_range=(-1, 1))
    lf = plane_lightfield(attrs, disparity=DISPARITY, colour=(0.4, 0.4, 0.4))
    depth = 1 / (DISPARITY / (30.0 * 0.01) + 1.0)
    positions = {"centre camera": 0.0, "novel (between 4 cameras)": 0.005}
    print(f"# flat patch at disparity {DISPARITY} px, oversampling {args.oversampling}, "
          f"load average {os.getloadavg()[0]:.1f}")
    print("| hologram sets n | iterations N | composition | contrast, centre camera | contrast, novel position |")
    print("|---|---|---|---|---|")
    rows = {}
    for n in (1, 2, 4, 8):
        node = run_plan(hologram.STAGE, {"lightfield": lf}, hologram.Params(oversampling=args.oversampling, sets=n))
        c = [contrast(node, x, depth) for x in positions.values()]
        rows[n] = c
        print(f"| {n} | 1 | - | {c[0]:.3f} | {c[1]:.3f} |")
    for iters in (10, 70):
        node = run_plan(hologram.STAGE, {"lightfield": lf},
                        hologram.Params(oversampling=args.oversampling, iterations=iters))
        for comp in ("mean", "max"):
            c = [contrast(node, x, depth, comp) for x in positions.values()]
            print(f"| 1 | {iters} | {comp} | {c[0]:.3f} | {c[1]:.3f} |")
    cut = [1 - rows[2][i] / rows[1][i] for i in range(2)]
    print(f"\ntwo sets cut the n = 1 contrast by {cut[0]:.0%} (centre) and {cut[1]:.0%} (novel); "
          f"target >= 40 %: {'met' if min(cut) >= 0.4 else 'NOT met'}")


if __name__ == "__main__":
    main()
