"""Scale: a 16384^2 complex64 hologram (2 GiB) through the engine, chunk by chunk, and views of it.

Run: python tests/benchmarks/bench_hologram_scale.py [--store /tmp/holoflow-scale]

Workflow: synthetic light field (lambertian scene, 8x8 views of 8x8 px, b = 1 cm) -> hologram
(one wavelength, pitch b/2048 so each tile is 2048 samples and the hologram 16384^2; the
wavelength is the shortest the pitch samples at the light field's field of view, layered
evaluator, 2048^2 chunks) -> a 1024^2 wave-camera view. Reports wall time and the process's peak
resident memory (target < 12 GiB). Then 4096^2 of the stored hologram is read into memory and a
1024^2 view rendered from it with the whole 4096^2 as aperture, for a camera on the hologram
plane (target < 1 s) and 10 cm in front of it.
"""

import argparse
import math
import os
import resource
import shutil
import sys
import time

import numpy as np
import yaml

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))

import pipeline  # noqa: E402
from stages import render  # noqa: E402
from stages.contract import NodeView, run_plan  # noqa: E402
from stages.holo.tiles import max_direction_sine, nearest_depth  # noqa: E402


def peak_gib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", default="/tmp/holoflow-scale")
    ap.add_argument("--tile", type=int, default=2048, help="hologram samples per tile (x 8 tiles)")
    args = ap.parse_args()
    shutil.rmtree(args.store, ignore_errors=True)
    scene = {"uses": "acquire.synthetic", "params": {"scene": "lambertian", "grid": [8, 8], "resolution": [8, 8],
                                                      "baseline": 0.01, "supersample": 1}}
    wf = {"schema_version": 1, "store": args.store, "stages": {"scene": scene}}
    attrs = pipeline.run(wf, progress=False).nodes["scene"].attrs
    b = attrs["baseline"]
    pitch = b / args.tile
    sin_max = max_direction_sine(attrs, 0.25, nearest_depth(attrs))
    lam = 2 * pitch * sin_max * 1.001
    f_px = 512 / (sin_max / math.sqrt(1 - sin_max ** 2)) * 1.01
    aperture = 4096 * pitch
    wf["stages"]["holo"] = {"uses": "hologram", "inputs": {"lightfield": "scene"},
                            "params": {"wavelengths": [lam], "pitch": pitch, "evaluator": "layered", "chunk": 2048}}
    wf["stages"]["view"] = {"uses": "render", "inputs": {"hologram": "holo"},
                            "params": {"view": [3.5, 3.5], "resolution": [1024, 1024], "focal_length_px": f_px,
                                       "aperture": aperture}}
    t = time.perf_counter()
    run = pipeline.run(wf, progress=False)
    wall = time.perf_counter() - t
    holo = run.nodes["holo"]
    shape = holo["field"].shape
    print(f"# load average {os.getloadavg()[0]:.1f}; wavelength {lam * 1e6:.3f} um, pitch {pitch * 1e6:.3f} um")
    print(f"hologram {shape} complex64 ({np.prod(shape) * 8 / 2 ** 30:.1f} GiB) in {shape[2] // 2048}x{shape[3] // 2048} "
          f"chunks + 1024^2 view: {wall:.0f} s wall, peak resident memory {peak_gib():.2f} GiB (target < 12 GiB)")
    c0 = shape[2] // 2 - 2048
    block = np.asarray(holo["field"][:, :, c0:c0 + 4096, c0:c0 + 4096])
    node = NodeView.from_numpy({"field": block}, dict(holo.attrs, shape=[4096, 4096]))
    print("| camera | aperture | view | render time (s) |")
    print("|---|---|---|---|")
    for z in (0.0, 0.1):
        p = render.Params(position=(0.0, 0.0, z), resolution=(1024, 1024), focal_length_px=f_px,
                          aperture=aperture, focus_distance=2.2 + z)
        run_plan(render.STAGE, {"hologram": node}, p)  # warm-up (numba, FFT plans)
        t = time.perf_counter()
        run_plan(render.STAGE, {"hologram": node}, p)
        print(f"| {'on the hologram plane' if z == 0 else '10 cm in front'} | 4096^2 samples | 1024^2 | "
              f"{time.perf_counter() - t:.2f} |")


if __name__ == "__main__":
    main()
