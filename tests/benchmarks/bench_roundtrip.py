"""Round trip LF -> depth -> hologram -> M^-1 -> LF' on a synthetic scene (issue 7).

Run: python tests/benchmarks/bench_roundtrip.py [--scene lambertian] [--resolution 32] [--evaluator exact]
     [--oversampling 4] [--compare-oversampling 2] [--depth gt,estimated] [--aperture tile|auto|<metres>]
     [--cache DIR]

9 x 9 views of 32^2 pixels by default (the hologram of 9 x 9 x 32^2 sources takes minutes on
this machine; larger views scale it with the pixel count). For ground-truth and estimated depth
(stage depth_field) and 1, 2 and 4 speckle sets, prints the mean / min PSNR and mean SSIM over the
81 views of LF' against the input LF, at full resolution and at half resolution (2 x 2 box
averages of both), and the per-view PSNR grid of the main case (GT depth, 2 sets). The 1-set
hologram is the coherent sum of the 2-set hologram's fields (a set only selects sources).

The hologram stage's ``oversampling`` s sets lambda = b / (s f_px): one tile of width b then
resolves 1/s of a pixel. Default 4 (measured best; the hologram has (s/2)^2 times the samples of
the stage's default 2 and takes about that much longer).

Holograms are made with the hologram stage's ``snap=False``: M^-1 reads the hologram through
apertures centred on the input cameras, each of which sees its own tile T_uv, so every source
must sit on its own camera's ray (at that ray's depth point) to come back on its pixel. Snapping
(``snap=True``, the stage's default) moves the corresponding sources of all views to one point
per correspondence cell -- what coherent novel views *between* the cameras need (Sect. 6.3.2,
:mod:`stages.holo.sources`) -- at the cost of up to half a pixel of misplacement in the input
views. A same-run line gives the snap=True figure for comparison.

Same-run baselines: the no-parallax light field (the centre view copied to every view), the input
blurred by a Gaussian of sigma 0.6 px, GT depth with 2 sets with ``snap=True``, and at
``--compare-oversampling`` (0 to skip), and the snap=True source-placement ceiling: the snapped
sources projected straight into each view and splatted bilinearly -- what an ideal inverse
mapping would return from a snapped hologram (with snap=False every source is on its own pixel).
``--cache DIR`` keeps each hologram field as
DIR/<scene>_<res>_<depth>_<sets>_<evaluator>_os<s>_<snap|nosnap>_v<hologram version>.npy and reuses it
(<depth> is GT or estimated-<digest of the estimated depth>).

Measured (2026-12-13, hologram stage v2, inverse with the area splat, 3 zone lenses and 2x FFT
padding; 2 shared cores; 18.5 min with the GT holograms cached, the estimated-depth ones computed):

     depth sets PSNR mean PSNR min   SSIM  PSNR/2 aperture  holo s M^-1 s
        GT    1     33.96    32.75  0.987   39.33      244     0.0  43.54
        GT    2     37.44    35.75  0.994   41.72      244     0.9  49.03
        GT    4     37.71    36.56  0.994   41.90      244     3.2  67.72
 estimated    1     34.35    33.12  0.988   39.87      244     0.0  22.81
 estimated    2     37.62    35.78  0.994   42.12      244   252.3  32.10
 estimated    4     37.94    36.95  0.995   42.35      244   196.6  54.43

Same run: snap=True (GT, 2 sets) 24.91 dB; oversampling 2 (snap=False) 28.70 dB; input blurred by
sigma 0.6 px 25.10 dB; no parallax 14.21 dB. The 25 dB target (GT, 2 sets) is met: 37.44 dB.
Before the inverse's fix the same snap=False hologram gave 24.24 dB (the old bin -> pixel mapping
blurred and darkened the oblique borders, see :mod:`stages.inverse_ops.mapping`). Estimated depth
scores as well as GT (BadPix(0.07) = 40.5 %): with snap=False each view's sources stay on its own
rays whatever their depth, and a wrong depth only changes their defocus in M^-1 -- at the input
cameras this round trip hardly tests the depth (novel views do, bench_novel_view).
Aperture (same GT 2-set hologram, 3 zones, no padding): 0.75 b 35.4, 0.875 b 37.1, b 36.3,
1.1 b 34.0, 1.2 b 31.0 dB (``--aperture`` in metres; b = 0.13365 m).
"""

import argparse
import hashlib
import time
from pathlib import Path

import cv2
import numpy as np

from stages import depth_field, hologram, inverse
from stages.acquire import synthetic
from stages.contract import NodeView, run_plan
from stages.holo.sources import view_sources
from stages.holo.tiles import derive_geometry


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


def placement_ceiling(lf, oversampling):
    """Light field of the snapped forward mapping's sources projected into their own views (bilinear splat)."""
    ref, depth, disp = (lf.arrays[k][...] for k in ("lightfield", "depth", "disparity"))
    g = derive_geometry(lf.attrs, oversampling=oversampling)
    f, zf = g.focal_length_px, g.focus_distance
    h, w = g.resolution
    out = np.zeros_like(ref)
    for v in range(g.grid[0]):
        for u in range(g.grid[1]):
            src = view_sources(g, v, u, ref[v, u], depth[v, u], disp[v, u], snap=True)
            xu, yv = g.camera(v, u)
            pos = src["positions"]
            z = -pos[:, 2]
            s = (w - 1) / 2 + f * (xu + (pos[:, 0] - xu) * zf / z) / zf       # pixel of the ray camera -> source
            t = (h - 1) / 2 - f * (yv + (pos[:, 1] - yv) * zf / z) / zf
            r0 = np.linalg.norm(pos - np.array([xu, yv, 0.0]), axis=-1)
            intensity = (src["amplitudes"] / r0[:, None]) ** 2                 # amplitudes carry sqrt(I) r0
            s0, t0 = np.floor(s).astype(int), np.floor(t).astype(int)
            fs, ft = s - s0, t - t0
            for ds, dt, wgt in ((0, 0, (1 - fs) * (1 - ft)), (1, 0, fs * (1 - ft)), (0, 1, (1 - fs) * ft),
                                (1, 1, fs * ft)):
                ss, tt = s0 + ds, t0 + dt
                ok = (ss >= 0) & (ss < w) & (tt >= 0) & (tt < h)
                np.add.at(out[v, u], (tt[ok], ss[ok]), intensity[ok] * wgt[ok, None])
    return out


def depth_hash(node):
    """Short digest of an estimated depth field (the cache key changes when the estimate does)."""
    return hashlib.sha1(np.ascontiguousarray(node.arrays["depth"][...], np.float32).tobytes()).hexdigest()[:8]


def make_field(inputs, hparams, cached):
    """Hologram field (from ``cached`` if it exists) and the stage's attrs."""
    attrs = dict(hologram.plan(inputs, hparams).attrs)
    if cached is not None and cached.exists():
        return np.load(cached), attrs
    field = run_plan(hologram.STAGE, inputs, hparams).arrays["field"][...]
    if cached is not None:
        cached.parent.mkdir(parents=True, exist_ok=True)
        np.save(cached, field)
    return field, attrs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default="lambertian")
    ap.add_argument("--resolution", type=int, default=32)
    ap.add_argument("--evaluator", default="exact", choices=["exact", "layered"])
    ap.add_argument("--oversampling", type=float, default=4.0)
    ap.add_argument("--compare-oversampling", type=float, default=2.0)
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
    ceiling = scores(ref, placement_ceiling(lf, args.oversampling))[0]
    exact = ceiling >= 119.0
    print(f"baseline source placement with snap=True (GT depth, ideal inverse): PSNR of the {int((~exact).sum())} "
          f"views with snapped sources off their pixels: mean {ceiling[~exact].mean():.2f} min {ceiling.min():.2f} dB "
          f"({int(exact.sum())} views exact; with snap=False every source is on its own pixel)")
    key = f"{args.scene}_{args.resolution}"
    cache = lambda d, k, s, snap=False: (
        Path(args.cache) / f"{key}_{d}_{k}_{args.evaluator}_os{s:g}_{'snap' if snap else 'nosnap'}"
                           f"_v{hologram.STAGE.version}.npy" if args.cache else None)

    def baseline(label, oversampling, snap):
        """GT depth, 2 sets, the main inverse, on a hologram made with other settings."""
        hp = hologram.Params(sets=2, evaluator=args.evaluator, oversampling=oversampling, snap=snap)
        t0 = time.perf_counter()
        field, attrs = make_field({"lightfield": lf}, hp, cache("GT", 2, oversampling, snap))
        out = run_plan(inverse.STAGE, {"hologram": NodeView.from_numpy({"field": field}, attrs)},
                       inverse.Params(aperture=aperture_of(attrs)))
        p, s_, _ = scores(ref, out.arrays["lightfield"][...])
        print(f"baseline {label} (GT depth, 2 sets, hologram {attrs['shape']}): PSNR mean {p.mean():.2f} "
              f"min {p.min():.2f} SSIM {s_.mean():.3f} ({time.perf_counter() - t0:.1f} s)")

    aperture_of = lambda attrs: (attrs["baseline"] if args.aperture == "tile" else
                                 0.0 if args.aperture == "auto" else float(args.aperture))
    baseline(f"hologram snap=True, oversampling {args.oversampling:g}", args.oversampling, True)
    if args.compare_oversampling:
        baseline(f"oversampling {args.compare_oversampling:g} (snap=False)", args.compare_oversampling, False)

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
            hparams = hologram.Params(sets=sets, evaluator=args.evaluator, oversampling=args.oversampling, snap=False)
            tag = dname if dnode is None else f"{dname}-{depth_hash(dnode)}"
            field, attrs = make_field(inputs, hparams, cache(tag, sets, args.oversampling))
            fields[sets] = (field, attrs, time.perf_counter() - t0)
        f2, attrs2, _ = fields[2]
        fields[1] = (f2.sum(axis=0, keepdims=True), dict(attrs2, sets=1), 0.0)
        for sets in (1, 2, 4):
            field, attrs, t_holo = fields[sets]
            t0 = time.perf_counter()
            out = run_plan(inverse.STAGE, {"hologram": NodeView.from_numpy({"field": field}, attrs)},
                           inverse.Params(aperture=aperture_of(attrs)))
            t_inv = time.perf_counter() - t0
            p, s, p2 = scores(ref, out.arrays["lightfield"][...])
            rows.append((dname, sets, p.mean(), p.min(), s.mean(), p2.mean(), out.attrs["aperture_samples"],
                         t_holo, t_inv))
            if dname == "GT" and sets == 2:
                grid = p
    print(f"hologram {attrs2['shape']} x 3 wavelengths {[round(x * 1e3, 3) for x in attrs2['wavelengths']]} mm, "
          f"pitch {attrs2['pitch'] * 1e3:.4f} mm (oversampling {args.oversampling:g}, snap=False); aperture mode "
          f"'{args.aperture}', lens zones {out.attrs['lens_zones']}")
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
