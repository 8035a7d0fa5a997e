"""Speed of the single-shot chain (Sect. 7.4): 176x144 ToF frame -> 1024x768 flash mask.

Scene: the simulator's "patches" (grey patches at 1-6 m before a dark wall),
seen by the ToF camera of ``default_calibration()`` with the noise of
Eq. 7.1-7.3. Prints the per-step breakdown (median of --repeat runs, after
one warm-up run that compiles the numba kernels), the total against the
issue's 30 ms target and the thesis's 64 ms, and two same-run baselines:
the former implementation of the chain (``reference_single_shot`` in
``tests/acquire/test_flash_reference.py``: numpy JATF loop, numpy
reprojection geometry, per-weight exp, erode, copies), run interleaved with the current one so both see the same
load, with the max / mean differences of its results; and the reprojection
done by a plain numpy point splat (np.minimum.at z-buffer, no mesh). Also
checks the result: the reprojected depth against the depth rendered
directly in the flash view. The machine is shared: the load average is
printed before and after, and the CPU time per run beside the wall time.

    python tests/benchmarks/bench_single_shot.py [--repeat 30]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from stages.acquire.calibration import default_calibration
from stages.acquire.flash import single_shot_mask
from stages.acquire.reproject import backproject, project, scaled_intrinsics, transform
from stages.acquire.tof_noise import expected_amplitude, simulate_tof
from stages.scene import scenes
from stages.scene.camera import PinholeCamera
from stages.scene.render import render

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "acquire"))
import test_flash_reference as ref  # noqa: E402  (the former chain, kept as the reference)


def camera(calib, name):
    c = calib.camera(name)
    return PinholeCamera(position=c["position"], look_at=c["look_at"], up=c["up"],
                         focal_length_px=c["focal_length_px"], resolution=c["resolution"],
                         principal_point=c["principal_point"])


def tof_frame(calib, scene, seed=0, amplitude_at_1m=2000.0):
    cam = camera(calib, "tof")
    r = render(scene, cam)
    ray = r.position - np.asarray(cam.position)
    dist = np.linalg.norm(ray, axis=-1)
    with np.errstate(invalid="ignore"):
        cos = np.where(r.hit, -np.einsum("...i,...i->...", r.normal, ray / dist[..., None]), 0.0)
    amp = expected_amplitude(np.where(r.hit, dist, np.inf), albedo=r.albedo.mean(-1), cos_incidence=cos,
                             amplitude_at_1m=amplitude_at_1m)
    return simulate_tof(r.depth, amp, rng=np.random.default_rng(seed))


def splat_baseline(depth, calib, shape):
    """Point-splat z-buffer in numpy: every ToF pixel to its nearest flash pixel (holes stay)."""
    src, dst = calib["tof"], calib["flash"]
    R, t = calib.relative("tof", "flash")
    u, v, z = project(transform(backproject(depth, src.K, src.dist), R, t), dst.K, dst.dist)
    ui, vi = np.rint(u).astype(np.int64).ravel(), np.rint(v).astype(np.int64).ravel()
    ok = (ui >= 0) & (ui < shape[1]) & (vi >= 0) & (vi < shape[0]) & (z.ravel() > 0)
    buf = np.full(shape[0] * shape[1], np.inf, np.float32)
    np.minimum.at(buf, vi[ok] * shape[1] + ui[ok], z.ravel()[ok])
    return buf.reshape(shape)


def reference_chain(frame, calib, shape, kw):
    """The former chain step by step: (filtered, flash depth, mask), {step: seconds}."""
    t = [time.perf_counter()]
    filtered = ref.reference_trilateral(ref.median_low_amplitude(frame.depth, frame.amplitude), frame.amplitude)
    t.append(time.perf_counter())
    K, _ = scaled_intrinsics(calib["flash"], shape)
    meshed = np.where(frame.amplitude >= 10.0, filtered, np.nan)
    z = ref.reference_reproject(meshed, calib, shape)
    t.append(time.perf_counter())
    z = ref.reference_edge_diffusion(z)
    t.append(time.perf_counter())
    mask, _ = ref.reference_mask(z, K, d_off=kw["d_off"], d_sub=kw["d_sub"], i_sub=kw["i_sub"],
                                 dist=calib["flash"].dist)
    t.append(time.perf_counter())
    steps = dict(zip(("filter", "reproject", "edge_diffusion", "mask"), np.diff(t)))
    steps["total"] = t[-1] - t[0]
    return (filtered, z, mask), steps


def main(repeat=30):
    load0 = os.getloadavg()
    calib = default_calibration()
    scene = scenes.get("patches")
    frame = tof_frame(calib, scene)
    shape = calib["flash"].resolution
    kw = dict(d_off=-2.0, i_sub=60.0, d_sub=2.0, out_shape=shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        single_shot_mask(frame.depth, frame.amplitude, calib, **kw)
        first = time.perf_counter() - t0
        old, _ = reference_chain(frame, calib, shape, kw)
        runs, cpu, ref_t, ref_cpu = [], [], [], []
        for i in range(repeat):  # interleaved: the current chain, then the former one
            c0 = time.process_time()
            res = single_shot_mask(frame.depth, frame.amplitude, calib, **kw)
            c1 = time.process_time()
            # keep the first result, then only the timings: a flash loop drops each mask once the LCD has
            # it, so its arrays' memory is reused; holding every run's 6 MB of maps instead would add
            # first-touch page faults (~1-2 ms a run on this machine) that the loop does not have
            runs.append(res if i == 0 else SimpleNamespace(timings=res.timings))
            del res
            ref_t.append(reference_chain(frame, calib, shape, kw)[1])
            ref_cpu.append(time.process_time() - c1)
            cpu.append(c1 - c0)
    load1 = os.getloadavg()
    steps = list(runs[0].timings)
    med = {k: 1e3 * np.median([r.timings[k] for r in runs]) for k in steps}
    med_ref = {k: 1e3 * np.median([r[k] for r in ref_t]) for k in steps}
    print(f"single-shot chain, ToF {frame.depth.shape[1]}x{frame.depth.shape[0]} -> mask {shape[1]}x{shape[0]}, "
          f"median of {repeat} runs (first run incl. numba load/compile: {1e3 * first:.0f} ms)")
    print(f"load average (1, 5, 15 min) before {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f}, "
          f"after {load1[0]:.1f} {load1[1]:.1f} {load1[2]:.1f} (2 shared cores)")
    print(f"  {'step':15s} {'now':>9s} {'former':>9s}  (wall, median; former = same-run baseline, interleaved)")
    for k in steps:
        print(f"  {k:15s} {med[k]:6.2f} ms {med_ref[k]:6.2f} ms")
    print(f"  total min {1e3 * min(r.timings['total'] for r in runs):.2f} ms, "
          f"max {1e3 * max(r.timings['total'] for r in runs):.2f} ms; CPU time of this process per run: "
          f"median {1e3 * np.median(cpu):.2f} ms, min {1e3 * min(cpu):.2f} ms (former: median "
          f"{1e3 * np.median(ref_cpu):.2f} ms, min {1e3 * min(ref_cpu):.2f} ms; all threads; wall time above "
          f"includes waiting for the shared cores)")
    new = runs[0]
    fin = np.isfinite(old[1])
    dz = np.abs(new.flash_depth[fin] / old[1][fin] - 1)
    dm = np.abs(new.mask - old[2])
    print(f"difference to the former path: filtered depth max {np.abs(new.filtered_depth - old[0]).max():.2g} m; "
          f"flash depth same coverage {np.array_equal(np.isfinite(new.flash_depth), fin)}, max |rel| "
          f"{dz.max():.2g}, mean {dz.mean():.2g}; mask max {dm.max():.2g}, mean {dm.mean():.2g}")
    res = runs[0]
    ts = []
    for _ in range(max(repeat // 3, 3)):
        t0 = time.perf_counter()
        splat = splat_baseline(res.filtered_depth, calib, shape)
        ts.append(time.perf_counter() - t0)
    print(f"baseline reprojection (numpy point splat, no mesh): {1e3 * np.median(ts):.2f} ms, "
          f"leaves {100 * np.mean(~np.isfinite(splat)):.0f} % of the flash pixels empty "
          f"(mesh: {100 * np.mean(~np.isfinite(res.flash_depth)):.1f} %)")
    truth = render(scene, camera(calib, "flash")).depth
    both = np.isfinite(truth) & np.isfinite(res.flash_depth)
    rel = np.abs(res.flash_depth[both] / truth[both] - 1)
    print(f"check: flash-view depth vs direct render: median |rel err| {100 * np.median(rel):.2f} %, "
          f"90th pct {100 * np.percentile(rel, 90):.2f} %; shallower than truth on "
          f"{100 * np.mean(res.flash_depth[both] < truth[both] * 0.97):.1f} % of pixels, deeper (>3 %) on "
          f"{100 * np.mean(res.flash_depth[both] > truth[both] * 1.03):.1f} %")
    print(f"mask range [{res.mask.min():.3f}, {res.mask.max():.3f}], d_sub {res.d_sub:.2f} m, "
          f"d_cmax {res.d_cmax:.2f} m")
    total = med["total"]
    print(f"total {total:.2f} ms wall (median), {1e3 * min(r.timings['total'] for r in runs):.2f} ms best, vs "
          f"target 30 ms ({'PASS' if total < 30 else 'FAIL'} on the median); thesis: 64 ms (2008 GPU)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    main(ap.parse_args().repeat)
