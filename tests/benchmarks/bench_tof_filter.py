"""ToF depth filtering (Sect. 7.4.1): RMS depth error and edge sharpness, JATF vs bilateral vs none.

Simulated ToF frames (noise model Eq. 7.1-7.3 with low-amplitude outliers, the
simulator's amplitude scale of 2000 electrons for white at 1 m) of rendered
scenes seen by the ToF camera of ``default_calibration()``:

* ``two_planes(near, far)``: a near plane covering the left half of the view
  before a far one (a long vertical depth step; textured albedo);
* ``patches``: the simulator's falloff scene (patches at 1-6 m before a dark wall).

For each: the RMS error against the true depth of no filtering, the
low-amplitude median alone, a plain bilateral filter of the same size
(5x5, two passes; its range width swept and the best one reported), and the
median + joint adaptive trilateral filter (defaults), over --seeds frames;
and the 10-90 % rise distance (pixels) of the mean profile across the
two_planes step. Targets (issue 5): JATF RMS <= 1/2 of no filtering, below
the bilateral's, edges kept sharp.

    python tests/benchmarks/bench_tof_filter.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from stages.acquire.calibration import default_calibration
from stages.acquire.tof_filter import (TAU_M, bilateral_filter, median_low_amplitude, rise_distance,
                                       trilateral_filter)
from stages.acquire.tof_noise import expected_amplitude, simulate_tof
from stages.scene import scenes
from stages.scene.camera import PinholeCamera
from stages.scene.render import render


def tof_truth(scene, calib, amplitude_at_1m=2000.0):
    c = calib.camera("tof")
    cam = PinholeCamera(position=c["position"], look_at=c["look_at"], up=c["up"],
                        focal_length_px=c["focal_length_px"], resolution=c["resolution"],
                        principal_point=c["principal_point"])
    r = render(scene, cam)
    ray = r.position - np.asarray(cam.position)
    dist = np.linalg.norm(ray, axis=-1)
    with np.errstate(invalid="ignore"):
        cos = np.where(r.hit, -np.einsum("...i,...i->...", r.normal, ray / dist[..., None]), 0.0)
    amp = expected_amplitude(np.where(r.hit, dist, np.inf), albedo=r.albedo.mean(-1), cos_incidence=cos,
                             amplitude_at_1m=amplitude_at_1m)
    return r.depth, amp


def step_columns(depth):
    """Columns around the near/far step of two_planes (the first column where the far plane starts)."""
    row = depth[depth.shape[0] // 2]
    edge = int(np.argmax(row > 0.5 * (row.min() + row.max())))
    return slice(edge - 8, edge + 8)


def evaluate(depth, amp, seeds, sweep):
    hit = np.isfinite(depth)
    frames = [simulate_tof(depth, amp, rng=np.random.default_rng(s)) for s in seeds]
    out = {"none": [], "median": [], "jatf": []} | {f"bilateral {s:g}": [] for s in sweep}
    timing = []
    for fr in frames:
        med = median_low_amplitude(fr.depth, fr.amplitude)
        t0 = time.perf_counter()
        jatf = trilateral_filter(med, fr.amplitude)
        timing.append(time.perf_counter() - t0)
        out["none"].append(fr.depth)
        out["median"].append(med)
        out["jatf"].append(jatf)
        for s in sweep:
            out[f"bilateral {s:g}"].append(bilateral_filter(med, sigma_d=s))
    rms = {k: float(np.sqrt(np.mean([np.mean((v - depth)[hit] ** 2) for v in vs]))) for k, vs in out.items()}
    reliable = hit & (amp >= TAU_M)
    rms_rel = {k: float(np.sqrt(np.mean([np.mean((v - depth)[reliable] ** 2) for v in vs]))) for k, vs in out.items()}
    return out, rms, rms_rel, 1e3 * float(np.median(timing)), float(np.mean(reliable[hit]))


def main(seeds=5):
    calib = default_calibration()
    sweep = (0.05, 0.1, 0.2, 0.3, 0.5, 1.0)
    ok = True
    for name, scene in (("two_planes 1.5/3.0 m", scenes.get("two_planes")),
                        ("two_planes 1.5/2.0 m", scenes.get("two_planes", far=2.0)),
                        ("patches 1-6 m", scenes.get("patches"))):
        depth, amp = tof_truth(scene, calib)
        out, rms, rms_rel, ms, frac = evaluate(depth, amp, range(seeds), sweep)
        best = min((k for k in rms if k.startswith("bilateral")), key=rms.get)
        print(f"\n{name}: amplitude {np.min(amp[np.isfinite(depth)]):.0f}-{amp.max():.0f} e-, "
              f"{100 * frac:.0f} % of pixels >= tau_m; JATF {ms:.1f} ms per frame; {seeds} seeds")
        print(f"  {'filter':16s} {'RMS all (m)':>11s} {'RMS amp>=40':>11s} {'edge 10-90 % (px)':>18s}")
        cols = step_columns(depth) if name.startswith("two") else None
        for k in ("none", "median", *[f"bilateral {s:g}" for s in sweep], "jatf"):
            width = ""
            if cols is not None:
                prof = np.mean([v[20:-20, cols].mean(0) for v in out[k]], 0)
                width = f"{rise_distance(prof):18.2f}"
            tag = "  <- best bilateral" if k == best else ""
            print(f"  {k:16s} {rms[k]:11.4f} {rms_rel[k]:11.4f} {width}{tag}")
        if cols is not None:
            print(f"  {'true depth':16s} {'':11s} {'':11s} {rise_distance(depth[20:-20, cols].mean(0)):18.2f}")
        halves = rms["jatf"] <= 0.5 * rms["none"]
        beats = rms["jatf"] < rms[best]
        print(f"  JATF / none = {rms['jatf'] / rms['none']:.3f} ({'PASS' if halves else 'FAIL'} <= 0.5), "
              f"JATF / median only = {rms['jatf'] / rms['median']:.3f}, "
              f"JATF / best bilateral = {rms['jatf'] / rms[best]:.3f} ({'PASS' if beats else 'FAIL'} < 1)")
        ok &= halves and beats
    print(f"\noverall: {'PASS' if ok else 'FAIL'}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    main(ap.parse_args().seeds)
