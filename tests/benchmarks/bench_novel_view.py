"""Novel views: wave-camera rendering of the hologram vs light-field interpolation without depth.

Run: python tests/benchmarks/bench_novel_view.py [--resolution 40] [--grid 3] [--oversampling 4] [--aperture 1.0]
     [--baseline-scale 1] [--no-snap]

The project's scene renderer draws the "lambertian" scene as a grid x grid light field (exact
depth) and, as ground truth, the pinhole views at novel positions between the cameras (same
sensor-shift convention). Each novel view is made
  * by plain light-field interpolation without depth: bilinear blend of the neighbouring views
    at the same pixel (focus plane at the zero-disparity depth: the ghosting of Fig. 6.10c);
  * by the wave camera from the hologram of the light field with ground-truth depth;
  * by the wave camera from the hologram with depth estimated by the depth_field stage;
  * as a geometric reference, by forward-warping the hologram's own point sources (ground-truth
    depth, the same snapping) into the view: z-buffered bilinear splats, no wave optics. This is
    what any renderer of the one-source-per-ray representation can reach at best with a
    one-pixel reconstruction kernel.
PSNR (dB) against the true view over the image minus a 4-pixel border. Also printed: the same
for an input view, where interpolation is exact.
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))

from stages import depth_field, hologram, render  # noqa: E402
from stages.holo.sources import view_sources  # noqa: E402
from stages.holo.tiles import derive_geometry  # noqa: E402
from stages.contract import NodeView, run_plan  # noqa: E402
from stages.scene import default_setup, render as scene_render, render_lightfield, scenes, view_camera  # noqa: E402


def psnr(a, b, m=4):
    d = (np.asarray(a, np.float64) - b)[m:-m, m:-m]
    return float("inf") if not d.any() else 10 * np.log10(1 / np.mean(d ** 2))


def interpolate(lf, v, u):
    """Bilinear blend of the four neighbouring views at the same pixel (no depth)."""
    v0, u0 = int(np.floor(v)), int(np.floor(u))
    v1, u1 = min(v0 + 1, lf.shape[0] - 1), min(u0 + 1, lf.shape[1] - 1)
    fv, fu = v - v0, u - u0
    return ((1 - fv) * (1 - fu) * lf[v0, u0] + (1 - fv) * fu * lf[v0, u1]
            + fv * (1 - fu) * lf[v1, u0] + fv * fu * lf[v1, u1])


def forward_warp(lf, depth, disparity, attrs, vu, oversampling, snap=True):
    """Splat the point sources of the views around ``vu`` into the pinhole view at ``vu``.

    One source per correspondence cell (the hologram's coherent sum of corresponding sources),
    nearest first; a pixel keeps the bilinear contributions within 3 % of its nearest depth.
    """
    g = derive_geometry(attrs, oversampling=oversampling)
    nv, nu = g.grid
    h, w = g.resolution
    f, zf = g.focal_length_px, g.focus_distance
    v0, u0 = int(np.floor(vu[0])), int(np.floor(vu[1]))
    views = {(min(v0 + a, nv - 1), min(u0 + c, nu - 1)) for a in (0, 1) for c in (0, 1)}
    pos, val, seen = [], [], set()
    for v, u in sorted(views):
        src = view_sources(g, v, u, lf[v, u], depth[v, u], disparity[v, u], snap=snap)
        xu, yv = g.camera(v, u)
        r0 = np.linalg.norm(src["positions"] - np.array([xu, yv, 0.0]), axis=-1)
        for cell, p, a in zip(map(tuple, src["cells"]), src["positions"], src["amplitudes"] / r0[:, None]):
            if cell not in seen:
                seen.add(cell)
                pos.append(p)
                val.append(a ** 2)
    pos, val = np.array(pos), np.array(val)
    xc, yc = (vu[1] - (nu - 1) / 2) * g.baseline, -(vu[0] - (nv - 1) / 2) * g.baseline
    z = -pos[:, 2]
    t = (h - 1) / 2 - f * yc / zf - f * (pos[:, 1] - yc) / z
    s = (w - 1) / 2 + f * xc / zf + f * (pos[:, 0] - xc) / z
    img, wsum, zbuf = np.zeros((h, w, val.shape[1])), np.zeros((h, w)), np.full((h, w), np.inf)
    t0, s0 = np.floor(t).astype(int), np.floor(s).astype(int)
    for i in np.argsort(z):
        for a in (0, 1):
            for c in (0, 1):
                tt, ss = t0[i] + a, s0[i] + c
                wt = (t[i] - t0[i] if a else 1 - t[i] + t0[i]) * (s[i] - s0[i] if c else 1 - s[i] + s0[i])
                if wt < 1e-6 or not (0 <= tt < h and 0 <= ss < w) or z[i] > 1.03 * zbuf[tt, ss]:
                    continue
                zbuf[tt, ss] = min(zbuf[tt, ss], z[i])
                img[tt, ss] += wt * val[i]
                wsum[tt, ss] += wt
    return img / np.maximum(wsum, 1e-12)[..., None]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="lambertian", help="scene of stages.scene (lambertian, two_planes, ...)")
    ap.add_argument("--resolution", type=int, default=40)
    ap.add_argument("--grid", type=int, default=3)
    ap.add_argument("--aperture", type=float, default=1.0, help="camera aperture in baselines")
    ap.add_argument("--sets", type=int, default=4)
    ap.add_argument("--oversampling", type=float, default=4.0)
    ap.add_argument("--visibility", type=int, default=1,
                    help="hologram visibility: sub-tiles per tile axis that emit what their centre sees (1 = thesis)")
    ap.add_argument("--no-snap", action="store_true", help="hologram snap=False (sources at their own rays' points)")
    ap.add_argument("--baseline-scale", type=float, default=1.0,
                    help="scale the scene's default baseline (disparities ~1.8 px) by this factor")
    args = ap.parse_args()
    grid, res = (args.grid, args.grid), (args.resolution, args.resolution)
    scene = scenes.get(args.scene)
    b, f, zf = default_setup(scene, res)
    b *= args.baseline_scale
    setup = dict(grid=grid, baseline=b, focal_length_px=f, resolution=res, focus_distance=zf)
    lfr = render_lightfield(scene, supersample=2, **setup)
    c = (args.grid - 1) / 2
    positions = [(c, c), (c - 0.5, c - 0.5), (c, c - 0.5), (c - 0.5, c)]
    truth = {vu: scene_render(scene, view_camera(*vu, **setup), supersample=2).rgb for vu in positions}
    node = NodeView.from_numpy({"lightfield": lfr.lightfield, "depth": lfr.depth, "disparity": lfr.disparity},
                               lfr.attrs)
    t = time.perf_counter()
    est = run_plan(depth_field.STAGE, {"lightfield": node}, depth_field.Params(steps=48))
    t_depth = time.perf_counter() - t
    est_disp = est.arrays["disparity"][:]
    bad = np.mean(np.abs(est_disp - lfr.disparity) > 0.07)
    hp = hologram.Params(oversampling=args.oversampling, sets=args.sets, evaluator="layered", snap=not args.no_snap,
                         visibility=args.visibility)
    holos, times = {}, {}
    for name, depth_node in (("ground-truth depth", None), ("estimated depth", est)):
        inputs = {"lightfield": node} if depth_node is None else {"lightfield": node, "depth": depth_node}
        t = time.perf_counter()
        holos[name] = run_plan(hologram.STAGE, inputs, hp)
        times[name] = time.perf_counter() - t
    shape = holos["ground-truth depth"].attrs["shape"]
    print(f"# {args.scene} scene, {grid[0]}x{grid[1]} views of {res[0]}x{res[1]}, disparity range "
          f"{[round(x, 2) for x in lfr.attrs['disparity_range']]} px; hologram {shape[0]}x{shape[1]}, "
          f"{args.sets} sets, oversampling {args.oversampling}, snap {hp.snap}, visibility {hp.visibility}; camera aperture {args.aperture} b; "
          f"depth_field BadPix(0.07) {bad:.1%} ({t_depth:.0f} s); holograms {times['ground-truth depth']:.0f} s "
          f"/ {times['estimated depth']:.0f} s; load average {os.getloadavg()[0]:.1f}")
    print("| view (v, u) | LF interpolation, no depth | hologram, ground-truth depth | hologram, estimated depth "
          "| forward warp of the sources (GT depth, no optics) |")
    print("|---|---|---|---|---|")
    for vu in positions:
        row = [psnr(interpolate(lfr.lightfield, *vu), truth[vu])]
        for name in ("ground-truth depth", "estimated depth"):
            img = run_plan(render.STAGE, {"hologram": holos[name]},
                           render.Params(view=vu, aperture=args.aperture * b)).arrays["image"][:]
            row.append(psnr(img, truth[vu]))
        row.append(psnr(forward_warp(lfr.lightfield, lfr.depth, lfr.disparity, lfr.attrs, vu, args.oversampling,
                                     snap=hp.snap), truth[vu]))
        kind = "input" if vu == (c, c) else "novel"
        print(f"| {vu} ({kind}) | " + " | ".join(f"{x:.2f}" for x in row) + " |")


if __name__ == "__main__":
    main()
