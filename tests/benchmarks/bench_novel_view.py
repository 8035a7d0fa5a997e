"""Novel views: wave-camera rendering of the hologram vs light-field interpolation without depth.

Run: python tests/benchmarks/bench_novel_view.py [--scenes two_planes,lambertian] [--baseline-scale 3]
     [--oversampling 8] [--aperture 0.3] [--visibility 3] [--resolution 40] [--grid 3] [--sets 4] [--no-snap]

For each scene the project's scene renderer draws a grid x grid light field (exact depth) and, as
ground truth, the pinhole views at novel positions between the cameras (same sensor-shift
convention). Each novel view is made
  * by plain light-field interpolation without depth: bilinear blend of the neighbouring views
    at the same pixel (focus plane at the zero-disparity depth: the ghosting of Fig. 6.10c);
  * by the wave camera from the hologram of the light field with ground-truth depth, and with
    depth estimated by the depth_field stage (48 shears, stage defaults);
  * with ``--visibility`` != 1 also from the thesis's whole-tile hologram (visibility 1);
  * as geometric references, by forward-warping the hologram's own point sources (the same
    snapping, ground-truth or estimated depth) into the view: z-buffered bilinear splats, no wave
    optics: what a renderer of the one-source-per-ray representation reaches with a one-pixel
    reconstruction kernel.
PSNR (dB) against the true view over the image minus a 4-pixel border, and the count of novel
views where the hologram beats interpolation. Also printed: an input view (interpolation exact).

Defaults: the baseline is 3x the scenes' HCI-like one (disparity steps up to 5.4 px), where
interpolation ghosts. At 1x (steps up to 1.8 px) there is no ghosting to remove: interpolation
blends views under 1 px apart and beats even the forward-warp ceiling of the representation
(measured, lambertian, ``--baseline-scale 1 --oversampling 4 --aperture 1 --visibility 1``:
interpolation 24.20 / 25.40 / 25.97, hologram 20.55 / 22.05 / 23.52, forward warp 19.84 / 21.78 /
22.40 dB).
"""

import argparse
import os
import sys
import time
from dataclasses import replace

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


def run(scene_name, args):
    """Print the table of one scene."""
    grid, res = (args.grid, args.grid), (args.resolution, args.resolution)
    scene = scenes.get(scene_name)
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
    est_depth, est_disp = est.arrays["depth"][:], est.arrays["disparity"][:]
    err = np.abs(est_disp - lfr.disparity)
    hp = hologram.Params(oversampling=args.oversampling, sets=args.sets, evaluator="layered", snap=not args.no_snap,
                         visibility=args.visibility)
    runs = {"ground-truth depth": ({"lightfield": node}, hp), "estimated depth": ({"lightfield": node, "depth": est}, hp)}
    if args.visibility != 1:
        runs["ground-truth depth, visibility 1"] = ({"lightfield": node}, replace(hp, visibility=1))
    holos, times = {}, {}
    for name, (inputs, params) in runs.items():
        t = time.perf_counter()
        holos[name] = run_plan(hologram.STAGE, inputs, params)
        times[name] = time.perf_counter() - t
    shape = holos["ground-truth depth"].attrs["shape"]
    print(f"\n# {scene_name} scene, {grid[0]}x{grid[1]} views of {res[0]}x{res[1]}, baseline x{args.baseline_scale} "
          f"(disparity range {[round(x, 2) for x in lfr.attrs['disparity_range']]} px); hologram {shape[0]}x{shape[1]}, "
          f"{args.sets} sets, oversampling {args.oversampling}, snap {hp.snap}, visibility {hp.visibility}; "
          f"camera aperture {args.aperture} b; depth_field BadPix(0.07) {np.mean(err > 0.07):.1%}, "
          f"BadPix(1.0) {np.mean(err > 1.0):.1%} ({t_depth:.0f} s); holograms "
          + ", ".join(f"{t:.0f} s" for t in times.values()) + f"; load average {os.getloadavg()[0]:.1f}")
    cols = ["LF interpolation, no depth", "hologram, ground-truth depth", "hologram, estimated depth"]
    if args.visibility != 1:
        cols.append("hologram, GT depth, visibility 1 (thesis)")
    cols += ["forward warp of the sources, GT depth (no optics)", "forward warp, estimated depth"]
    print("| view (v, u) | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    wins = {"ground-truth depth": 0, "estimated depth": 0}
    for vu in positions:
        row = [psnr(interpolate(lfr.lightfield, *vu), truth[vu])]
        for name in holos:
            img = run_plan(render.STAGE, {"hologram": holos[name]},
                           render.Params(view=vu, aperture=args.aperture * b)).arrays["image"][:]
            row.append(psnr(img, truth[vu]))
            if name in wins and vu != (c, c):
                wins[name] += row[-1] > row[0]
        for depth, disp in ((lfr.depth, lfr.disparity), (est_depth, est_disp)):
            row.append(psnr(forward_warp(lfr.lightfield, depth, disp, lfr.attrs, vu, args.oversampling,
                                         snap=hp.snap), truth[vu]))
        kind = "input" if vu == (c, c) else "novel"
        print(f"| {vu} ({kind}) | " + " | ".join(f"{x:.2f}" for x in row) + " |")
    print(f"hologram beats interpolation at {wins['ground-truth depth']}/3 novel views with ground-truth depth, "
          f"{wins['estimated depth']}/3 with estimated depth")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="two_planes,lambertian",
                    help="comma-separated scenes of stages.scene (default: two_planes,lambertian)")
    ap.add_argument("--resolution", type=int, default=40)
    ap.add_argument("--grid", type=int, default=3)
    ap.add_argument("--aperture", type=float, default=0.3, help="camera aperture in baselines")
    ap.add_argument("--sets", type=int, default=4)
    ap.add_argument("--oversampling", type=float, default=8.0)
    ap.add_argument("--visibility", type=int, default=3,
                    help="hologram visibility: sub-tiles per tile axis that emit what their centre sees (1 = thesis)")
    ap.add_argument("--no-snap", action="store_true", help="hologram snap=False (sources at their own rays' points)")
    ap.add_argument("--baseline-scale", type=float, default=3.0,
                    help="scale of the scenes' HCI-like default baseline (disparities up to ~1.8 px at 1)")
    args = ap.parse_args()
    for name in args.scenes.split(","):
        run(name.strip(), args)


if __name__ == "__main__":
    main()
