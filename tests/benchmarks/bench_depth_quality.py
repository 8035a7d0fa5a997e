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

    python tests/benchmarks/bench_depth_quality.py [--size 128] [--supersample 4] [--scenes a,b] [--no-weights]
"""

from __future__ import annotations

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
        print(f"[{name}: {time.perf_counter() - t:.0f} s]", flush=True)
    head = f"{'scene':11s} {'method':17s} {'BP.07':>6s} {'BP.03':>6s} {'MSEx100':>7s}"
    print("\n1. all pixels (border masked)\n" + head + "\n" + "\n".join(table))
    print("\n1b. inside the specular highlights\n" + head + "\n" + "\n".join(spec_table))
    print("\n2. occlusion handling, 3-px band around depth edges (FMC)\n" + "\n".join(band_table))
    if study:
        print("\n3. frequency weight alone (centre view, one pass, no occlusion handling)\n"
              f"{'scene':11s} {'weight':19s} {'BP.07':>6s} {'BP.03':>6s} {'MSEx100':>7s}\n" + "\n".join(study))


if __name__ == "__main__":
    main()
