"""Speed and memory of the depth field (all views) — issue 4 targets.

Cases: 9x9 views of 128x128 RGB with 64 shears (target < 20 s) and 16x16 views
of 384x192 with 163 shears (the thesis's Fig. 6.12a case, 60 min on a
Pentium 4; target < 2 min). Peak memory: the growth of the process's peak RSS
during the estimate (the working set beyond the light field already in
memory) and that plus the light field, both as multiples of the light field's
bytes (target < 3x). Each case runs in a fresh subprocess so peaks do not mix;
numba is compiled in a warm-up call first. Same-run baseline: the EPI
structure-tensor estimate on the same light field.

Measured (2 shared cores; load average printed per case):

* 16x16x384x192, 163 steps, two-pass: 232.3 s (structure tensor 12.4 s, load
  3.6-4.8) with the code of 0a3608d; 77.6 s (structure tensor 10.5 s, load
  4.0-3.7) at 0242100; 125.5 s (structure tensor 19.6 s, load 6-8) at
  b17f553. b17f553 made the difference (its outputs are bit-identical to
  those of 342018d): the edge pass and pass 2 re-evaluate only the
  (shear, point) pairs that can differ (a sample leaves the image; the point
  is unsettled or its plane is read by an unclaimed ray), the claims are
  tested through a 4x4 window-max map (one look-up per sample instead of
  16), and the re-evaluation writes in place. Working set 1.06x -> 1.23x the
  light field (the window-max map).
* 9x9x128x128, 64 steps: 3.0 s two-pass, 4.3 s one-pass (load 4.0).

    python tests/benchmarks/bench_depth_speed.py [--quick]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

CASES = [
    {"name": "9x9x128x128, 64 steps", "grid": [9, 9], "size": [128, 128], "steps": 64, "target_s": 20,
     "one_pass": True},
    {"name": "16x16x384x192, 163 steps", "grid": [16, 16], "size": [384, 192], "steps": 163, "target_s": 120,
     "one_pass": False},
]


def _child(case):
    import resource

    import numpy as np

    sys.path.insert(0, ".")
    from stages.depth.reconstruct import estimate
    from stages.depth.structure_tensor import structure_tensor_disparity
    from tests.depth.synthetic import two_plane_lf

    h, w = case["size"]
    lf, gt = two_plane_lf(1.2, -0.8, grid=tuple(case["grid"]), size=(h, w),
                          box=(h / 4, 3 * h / 4, w / 4, 3 * w / 4), seed=5)
    rng = (-1.0, 1.4)
    estimate(lf[:, :, :24, :24], disparity_range=rng, steps=4)          # compile
    estimate(lf[:, :, :24, :24], disparity_range=rng, steps=4, passes=1)
    del gt
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    t = time.perf_counter()
    d = estimate(lf, disparity_range=rng, steps=case["steps"])
    t2 = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    t1 = float("nan")
    if case["one_pass"]:
        t = time.perf_counter()
        estimate(lf, disparity_range=rng, steps=case["steps"], passes=1)
        t1 = time.perf_counter() - t
    t = time.perf_counter()
    structure_tensor_disparity(lf, disparity_range=rng)
    tst = time.perf_counter() - t
    print(json.dumps({"two_pass_s": t2, "one_pass_s": t1, "structure_tensor_s": tst, "lf_bytes": lf.nbytes,
                      "rss_before": rss0, "peak_growth": max(0, peak - rss0), "out_shape": list(d.shape)}))


def main():
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        _child(json.loads(sys.argv[2]))
        return
    cases = CASES[:1] if "--quick" in sys.argv else CASES
    print("depth field speed (two-plane analytic light field, RGB float32; 2 shared cores — noisy); "
          "one-pass timed on the small case only")
    for case in cases:
        load = os.getloadavg()
        out = subprocess.run([sys.executable, __file__, "--child", json.dumps(case)], capture_output=True,
                             text=True, check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        lf_mb = r["lf_bytes"] / 2**20
        work = r["peak_growth"] / r["lf_bytes"]
        ok = "PASS" if r["two_pass_s"] < case["target_s"] and work + 1 < 3 else "FAIL"
        print(f"{case['name']}: two-pass {r['two_pass_s']:.1f} s, one-pass {r['one_pass_s']:.1f} s "
              f"(target < {case['target_s']} s); baseline structure tensor {r['structure_tensor_s']:.1f} s; "
              f"LF {lf_mb:.0f} MiB, working set {work:.2f}x LF, with the LF {work + 1:.2f}x (target < 3x) "
              f"-> {ok}; load average before/after {load[0]:.1f}/{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores",
              flush=True)


if __name__ == "__main__":
    main()
