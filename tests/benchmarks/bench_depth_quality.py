"""Depth-field quality on synthetic scenes with ground truth — issue 4's tables.

Scenes (stages.scene): "lambertian", "specular", "thin"; 9x9 views of 128x128
(``--size N`` for NxN) rendered with the scenes' default camera setup. Scores
on the centre view, HCI style: BadPix(0.07), BadPix(0.03) in percent and
MSE x 100, with the 15-px-per-512 border scaled (4 px at 128).

Tables printed:
1. FMC (the stage defaults) vs the variance criterion vs the EPI
   structure-tensor baseline (same run), all pixels and inside the specular
   highlights (centre-view Phong part > 0.05).
2. Occlusion handling on/off: BadPix(0.07) in a band of 3 px around depth edges.
3. FMC weight study: the frequency weight alone (centre view, one pass, no
   occlusion handling, plain arg-min): variance, the literal high-pass reading
   (lowest ring dropped) and ramp weights of several slopes.

Views are rendered with ``--supersample 4`` (4x4 box-filtered rays per pixel) by
default: at 1 ray per pixel the hard-edged Checker/Stripes textures alias, the
views then disagree at the true disparity under any interpolation, and every
method scores worse (lambertian, variance: BadPix(0.07) 14.5 % at 1 vs 14.0 %
at 4, BadPix(0.03) 25.4 % vs 21.1 %).

Measured findings (9x9 of 128^2, supersample 4, 64 shears; see the commit log):

* the ground truth is consistent with the colours: warping every view by the GT
  disparity and searching +-0.3 px per pixel gives a median offset of 0.000 px;
* the frequency weight alone (table 3) ranks variance first on every scene in
  BadPix(0.07): every ramp gamma > 0 and the literal high-pass reading lose,
  monotonically in gamma; only inside specular highlights and in MSE do the
  high-frequency weights win. The ramp amplifies the interpolation residual at
  the true disparity (spread over all angular frequencies) more than the
  lowest-ring signal of a small disparity error.

* settling/claiming (two-pass): with "minimum <= 0.02 x mean" alone, 58 % of
  the thin scene's bar pixels settled (the 1-2 px bars and wires almost
  none: their pixels are part bar, part wall) and 17.5 % of its wall pixels
  settled at a wrong disparity, mostly wall points beside a bar whose plane
  at a too-near shear slipped past the bar. Candidates now claim nearest
  first and one whose rays a nearer point owns is left to the second pass
  (stages.depth.occlusion.claim_nearest_first), which makes a looser ratio
  (0.3) safe. Table 1, BadPix(0.07) / BadPix(0.03) / MSE x 100, before
  (ratio 0.02, no nearest-first test; commit 0a3608d) -> after (342018d):

    lambertian FMC       18.56 26.72  4.74 -> 13.31 20.90  3.69
               variance   9.24 14.49  5.91 ->  5.38 10.17  3.47
    specular   FMC       35.53 45.83  8.34 -> 29.40 40.18  9.07
               variance  30.44 39.31 10.71 -> 26.60 35.46 17.34
    thin       FMC       70.21 76.42 62.23 -> 44.92 54.82 29.84
               variance  54.62 61.10 49.48 -> 31.60 37.09 26.23
    highlights FMC       73.85 86.93  6.31 -> 76.45 87.33  9.79
               variance  77.99 91.97 19.88 -> 78.14 91.87 30.26
    (structure tensor unchanged: 7.26 14.12 5.23 / 22.40 33.81 9.45 /
    20.72 35.85 45.55 / highlights 66.52 82.83 11.50)

  Ratio scan with the nearest-first test (BadPix(0.07) FMC / variance; MSE
  on "specular"): 0.02: thin 66.5/53.1 (tolerance 0.05 and 0.2), lambertian 17.3/8.2, specular
  33.1/28.7 (MSE 7.2/11.5); 0.1: 49.3/39.2, 14.8/6.5, 29.8/26.0 (7.3/13.4);
  0.2: 47.3/37.2, 14.1/5.9, 29.6/26.4 (8.9/15.9); 0.3: the table above;
  0.5: 39.4/37.1, 13.3/5.5, 28.8/27.0 (9.8/16.7). The looser the ratio, the
  more highlight points settle at a wrong shear: specular MSE rises for both
  criteria (variance most). Claiming by a photo-consistency bound
  cmin <= kappa x (cost of a 1-px shear error at the pixel's gradient), a
  second-tier looser ratio, or a blocking test along the whole farther
  sweep all measured worse and were dropped.
* sub-shear refinement (parabola through the minimum and its neighbours,
  both criteria, in the settling and in the read-out): off -> on, same
  code otherwise (64 shears, 0.047 px apart), BadPix(0.07) / BadPix(0.03):
  lambertian FMC 12.31/23.68 -> 13.31/20.90, variance 4.66/14.47 ->
  5.38/10.17; specular FMC 27.40/43.67 -> 29.40/40.18, variance
  25.40/39.85 -> 26.60/35.46; thin FMC 44.77/58.36 -> 44.92/54.82,
  variance 31.77/39.16 -> 31.60/37.09. It buys 3-4 points of BadPix(0.03)
  and costs up to 2 of BadPix(0.07) (rounding to the grid already meets
  0.07, the vertex of a skewed minimum can move out of it); a 5-point
  least-squares parabola in the read-out changed either by < 0.4. Kept.
* thin scene, what is left: with the bars' rays claimed from the ground truth
  (an oracle) the wall scores 17 % (FMC) / 8.5 % (variance) BadPix(0.07);
  the remaining gap is the ~1 px low-contrast wires, whose mixed pixels have
  no clear minimum at their own shear (minimum/mean 0.4-0.6).

    python tests/benchmarks/bench_depth_quality.py [--size 128] [--supersample 4] [--scenes a,b] [--no-weights]
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, ".")

from stages.depth.criteria import fmc_weight, frequency_minimization_criterion  # noqa: E402
from stages.depth.epi import shear_volume  # noqa: E402
from stages.depth.grey import principal_axis, to_grey  # noqa: E402
from stages.depth.metrics import edge_band, scores  # noqa: E402
from stages.depth.reconstruct import disparities, estimate, refine_minimum  # noqa: E402
from stages.depth.structure_tensor import structure_tensor_disparity  # noqa: E402
from stages.depth_field import Params  # noqa: E402
from stages.scene import scenes  # noqa: E402
from stages.scene.lightfield import default_setup, render_lightfield  # noqa: E402

SCENES = ("lambertian", "specular", "thin")
STEPS = 64


def render(name, size, supersample):
    scene = scenes.get(name)
    b, f, zf = default_setup(scene, (size, size))
    return render_lightfield(scene, grid=(9, 9), baseline=b, focal_length_px=f, resolution=(size, size),
                             focus_distance=zf, supersample=supersample)


def _fmt(s):
    return f"{s['badpix07']:6.2f} {s['badpix03']:6.2f} {s['mse100']:7.3f}"


def weight_study(lf, gt, rng, gains):
    """Centre-view disparity per weight, by the transform form of Eq. 6.1 (no occlusion, one pass)."""
    grey = to_grey(lf, principal_axis(lf[4, 4]))
    ds = disparities(rng, STEPS)
    weights = {"variance": fmc_weight((9, 9), gain=0.0), "literal high-pass": fmc_weight((9, 9), gain=0, kind="highpass")}
    weights.update({f"ramp gamma={g}": fmc_weight((9, 9), gain=g) for g in gains})
    costs = {k: np.empty((STEPS, *gt.shape)) for k in weights}
    for i, d in enumerate(ds):
        planes = np.moveaxis(shear_volume(grey, d), (0, 1), (2, 3))
        for k, w in weights.items():
            costs[k][i] = frequency_minimization_criterion(planes, w)
    return {k: refine_minimum(c, ds)[0] for k, c in costs.items()}


def main():
    size = int(sys.argv[sys.argv.index("--size") + 1]) if "--size" in sys.argv else 128
    ss = int(sys.argv[sys.argv.index("--supersample") + 1]) if "--supersample" in sys.argv else 4
    names = sys.argv[sys.argv.index("--scenes") + 1].split(",") if "--scenes" in sys.argv else SCENES
    p = Params()
    print(f"depth quality, 9x9 views of {size}^2 (supersample {ss}), {STEPS} shears, centre view; "
          f"stage defaults: criterion=fmc, "
          f"fmc_gain={p.fmc_gain}, apodization={p.apodization}, passes={p.passes}, confidence={p.confidence}")
    table, spec_table, band_table, study = [], [], [], []
    for name in names:
        t = time.perf_counter()
        r = render(name, size, ss)
        lf, gt = r.lightfield, r.disparity
        rng = (float(gt.min()) - 0.1, float(gt.max()) + 0.1)
        g = gt[4, 4]
        highlight = r.specular[4, 4] > 0.05
        band = edge_band(g, width=3)
        kw = dict(disparity_range=rng, steps=STEPS, fmc_gain=p.fmc_gain, apodization=p.apodization,
                  confidence=p.confidence)
        res = {"FMC": estimate(lf, **kw)[4, 4], "variance": estimate(lf, **kw | {"criterion": "variance"})[4, 4],
               "structure tensor": structure_tensor_disparity(lf, disparity_range=rng)[4, 4]}
        for method, d in res.items():
            table.append(f"{name:11s} {method:17s} {_fmt(scores(d, g))}")
            if highlight.sum() > 20:
                spec_table.append(f"{name:11s} {method:17s} {_fmt(scores(d, g, highlight))}  ({highlight.sum()} px)")
        off = estimate(lf, **kw | {"occlusion": False})[4, 4]
        for label, d in (("on", res["FMC"]), ("off", off)):
            band_table.append(f"{name:11s} occlusion {label:4s} BadPix(0.07) in band {scores(d, g, band)['badpix07']:6.2f}"
                              f"   all {scores(d, g)['badpix07']:6.2f}")
        if "--no-weights" not in sys.argv:
            for k, d in weight_study(lf, g, rng, (0.1, 0.5, 1.0, 4.0)).items():
                extra = f"   highlights {_fmt(scores(d, g, highlight))}" if highlight.sum() > 20 else ""
                study.append(f"{name:11s} {k:19s} {_fmt(scores(d, g))}{extra}")
        print(f"[{name}: {time.perf_counter() - t:.0f} s, load average {os.getloadavg()[0]:.1f}]", flush=True)
    head = f"{'scene':11s} {'method':17s} {'BP.07':>6s} {'BP.03':>6s} {'MSEx100':>7s}"
    print("\n1. all pixels (border masked)\n" + head + "\n" + "\n".join(table))
    print("\n1b. inside the specular highlights\n" + head + "\n" + "\n".join(spec_table))
    print("\n2. occlusion handling, 3-px band around depth edges (FMC)\n" + "\n".join(band_table))
    if study:
        print("\n3. frequency weight alone (centre view, one pass, no occlusion handling)\n"
              f"{'scene':11s} {'weight':19s} {'BP.07':>6s} {'BP.03':>6s} {'MSEx100':>7s}\n" + "\n".join(study))


if __name__ == "__main__":
    main()
