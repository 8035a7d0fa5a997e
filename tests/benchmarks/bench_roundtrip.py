"""Round trip LF -> depth -> hologram -> M^-1 -> LF' on a synthetic scene (issue 7).

Run: python tests/benchmarks/bench_roundtrip.py [--scene lambertian] [--resolution 32] [--evaluator exact]
     [--depth gt,estimated] [--aperture tile|auto|<metres>] [--cache DIR]

For ground-truth and estimated depth (stage depth_field) and 1, 2 and 4 speckle sets, prints the
mean / min PSNR and mean SSIM over the 9 x 9 views of LF' against the input LF, at full resolution
and at half resolution (2 x 2 box averages of both: M^-1's resolution when its aperture resolves
about two pixels), and the per-view PSNR grid of the main case (GT depth, 2 sets). The 1-set
hologram is the coherent sum of the 2-set hologram's fields (a set only selects sources). Same-run
baselines: the no-parallax light field (the centre view copied to every view) and the input blurred
by a Gaussian of sigma 0.6 px. ``--cache DIR`` keeps each hologram field as
DIR/<depth>_<sets>_<evaluator>.npy and reuses it (the hologram stage dominates the run time).
"""

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from stages import depth_field, hologram, inverse
from stages.acquire import synthetic
from stages.contract import NodeView, run_plan


def psnr(a, b):
    return 10 * np.log10(1.0 / max(float(np.mean((a - b) ** 2)), 1e-12))


def ssim(a, b):
    """Mean SSIM over channels (Gaussian window sigma 1.5, K1 = 0.01, K2 = 0.03, peak 1)."""
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    vals = []
    for ch in range(a.shape[-1]):
        x, y = a[..., ch].astype(np.float64), b[..., ch].astype(np.float64)
        blur = lambda z: cv2.GaussianBlur(z, (0, 0), 1.5)
        mx, my = blur(x), blur(y)
        sxx, syy, sxy = blur(x * x) - mx ** 2, blur(y * y) - my ** 2, blur(x * y) - mx * my
        vals.append(np.mean((2 * mx * my + c1) * (2 * sxy + c2) / ((mx ** 2 + my ** 2 + c1) * (sxx + syy + c2))))
    return float(np.mean(vals))


def half(lf):
    nv, nu, h, w, c = lf.shape
    return lf[:, :, :h // 2 * 2, :w // 2 * 2].reshape(nv, nu, h // 2, 2, w // 2, 2, c).mean(axis=(3, 5))


def scores(ref, out):
    nv, nu = ref.shape[:2]
    p = np.array([[psnr(out[v, u], ref[v, u]) for u in range(nu)] for v in range(nv)])
    s = np.array([[ssim(out[v, u], ref[v, u]) for u in range(nu)] for v in range(nv)])
    r2, o2 = half(ref), half(out)
    p2 = np.array([[psnr(o2[v, u], r2[v, u]) for u in range(nu)] for v in range(nv)])
    return p, s, p2


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default="lambertian")
    ap.add_argument("--resolution", type=int, default=32)
    ap.add_argument("--evaluator", default="exact", choices=["exact", "layered"])
    ap.add_argument("--depth", default="gt,estimated")
    ap.add_argument("--aperture", default="tile")
    ap.add_argument("--cache", default="")
    args = ap.parse_args()

    t0 = time.perf_counter()
    lf = run_plan(synthetic.STAGE, {}, synthetic.Params(scene=args.scene, grid=(9, 9),
                                                        resolution=(args.resolution, args.resolution)))
    ref = lf.arrays["lightfield"][...]
    print(f"scene {args.scene}: 9x9 views of {args.resolution}^2, disparity {lf.attrs['disparity_range']}, "
          f"rendered in {time.perf_counter() - t0:.1f} s")
    centre = np.broadcast_to(ref[4:5, 4:5], ref.shape)
    blurred = np.stack([[cv2.GaussianBlur(ref[v, u], (0, 0), 0.6) for u in range(9)] for v in range(9)])
    print(f"baseline no-parallax (centre view everywhere): PSNR {scores(ref, centre)[0].mean():.2f} dB; "
          f"input blurred sigma 0.6 px: PSNR {scores(ref, blurred)[0].mean():.2f} dB; target >= 25 dB (GT, 2 sets)")

    depths = {}
    for name in args.depth.split(","):
        if name == "gt":
            depths["GT"] = None
        else:
            t0 = time.perf_counter()
            depths["estimated"] = run_plan(depth_field.STAGE, {"lightfield": lf}, depth_field.Params())
            d_est = depths["estimated"].arrays["disparity"][...]
            bad = np.mean(np.abs(d_est - lf.arrays["disparity"][...]) > 0.07)
            print(f"depth_field: {time.perf_counter() - t0:.1f} s, BadPix(0.07) = {100 * bad:.1f} %")

    rows, grid = [], None
    for dname, dnode in depths.items():
        fields = {}
        for sets in (2, 4):
            t0 = time.perf_counter()
            inputs = {"lightfield": lf} if dnode is None else {"lightfield": lf, "depth": dnode}
            hparams = hologram.Params(sets=sets, evaluator=args.evaluator)
            cached = Path(args.cache) / f"{dname}_{sets}_{args.evaluator}.npy" if args.cache else None
            attrs = dict(hologram.plan(inputs, hparams).attrs)
            if cached is not None and cached.exists():
                field = np.load(cached)
            else:
                field = run_plan(hologram.STAGE, inputs, hparams).arrays["field"][...]
                if cached is not None:
                    cached.parent.mkdir(parents=True, exist_ok=True)
                    np.save(cached, field)
            fields[sets] = (field, attrs, time.perf_counter() - t0)
        f2, attrs2, _ = fields[2]
        fields[1] = (f2.sum(axis=0, keepdims=True), dict(attrs2, sets=1), 0.0)
        for sets in (1, 2, 4):
            field, attrs, t_holo = fields[sets]
            aperture = attrs["baseline"] if args.aperture == "tile" else (0.0 if args.aperture == "auto"
                                                                          else float(args.aperture))
            t0 = time.perf_counter()
            out = run_plan(inverse.STAGE, {"hologram": NodeView.from_numpy({"field": field}, attrs)},
                           inverse.Params(aperture=aperture))
            t_inv = time.perf_counter() - t0
            p, s, p2 = scores(ref, out.arrays["lightfield"][...])
            rows.append((dname, sets, p.mean(), p.min(), s.mean(), p2.mean(), out.attrs["aperture_samples"],
                         t_holo, t_inv))
            if dname == "GT" and sets == 2:
                grid = p
    print(f"hologram {attrs2['shape']} x 3 wavelengths {[round(x * 1e3, 3) for x in attrs2['wavelengths']]} mm, "
          f"pitch {attrs2['pitch'] * 1e3:.4f} mm; aperture mode '{args.aperture}'")
    print(f"{'depth':>10} {'sets':>4} {'PSNR mean':>9} {'PSNR min':>8} {'SSIM':>6} {'PSNR/2':>7} "
          f"{'aperture':>8} {'holo s':>7} {'M^-1 s':>6}")
    for d, k, pm, pn, sm, p2, n, th, ti in rows:
        print(f"{d:>10} {k:>4} {pm:9.2f} {pn:8.2f} {sm:6.3f} {p2:7.2f} {n:8d} {th:7.1f} {ti:6.2f}")
    if grid is not None:
        print("per-view PSNR (dB), GT depth, 2 sets:")
        for row in grid:
            print("  " + " ".join(f"{x:5.1f}" for x in row))


if __name__ == "__main__":
    main()
