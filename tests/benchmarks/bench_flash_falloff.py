"""Adaptive flash vs plain flash on the simulator's patches at 1-6 m (thesis Fig. 7.6).

Three captures with the ``acquire`` stage against a fresh simulator (flash
off, plain flash set for the subject, adaptive flash with d_off = -2 m,
d_sub = 2 m, I_sub = 128): the whole single-shot chain (noisy ToF frame,
median + trilateral filter, mesh reprojection, edge diffusion, Eq. 7.9-7.10
mask, LCD, light, camera response, linearisation). Per patch it prints the
flash light received (capture minus the no-flash capture, over the albedo,
median over the patch) against

* the virtual source's prediction: the flash emits min(f_c(r), I_max) of
  Eq. 7.9 towards each point, irradiance I_F f_c(r)/255 cos(theta)/r^2;
  the figure to meet: within 5 % per patch up to d_cmax;
* the plain flash's 1/r^2: I_F (I_sub/255) cos(theta)/r^2 (the same-run baseline).

It also prints both curves normalised (B (r - d_off)^2 and B r^2 relative to
the subject patch: flat where the falloff law holds) and saves the plot:
log brightness against distance, plain flash red, adaptive blue (measured:
squares; predictions: lines; dotted: the virtual source beyond the flash's
power), d_cmax dashed grey.

    python tests/benchmarks/bench_flash_falloff.py [--out out/bench/flash_falloff.png]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np

W, H, MARGIN = 720, 480, 60
_FONT = {  # 3x5 digits for tick labels
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
    "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001001001001",
    "8": "111101111101111", "9": "111101111001111", ".": "000000000000010", "m": "000000111111101"}


class Canvas:
    """A white RGB image with data coordinates: x linear in [x0, x1], y log10 in [y0, y1]."""

    def __init__(self, x0, x1, y0, y1):
        self.img = np.ones((H, W, 3), np.float32)
        self.x0, self.x1, self.y0, self.y1 = x0, x1, np.log10(y0), np.log10(y1)

    def px(self, x, y):
        s = MARGIN + (np.asarray(x, float) - self.x0) / (self.x1 - self.x0) * (W - 2 * MARGIN)
        t = H - MARGIN - (np.log10(y) - self.y0) / (self.y1 - self.y0) * (H - 2 * MARGIN)
        return s, t

    def dot(self, s, t, colour, r=1):
        s, t = int(round(s)), int(round(t))
        self.img[max(t - r, 0):t + r + 1, max(s - r, 0):s + r + 1] = colour

    def line_px(self, s0, t0, s1, t1, colour, r=1, dash=0):
        n = int(max(abs(s1 - s0), abs(t1 - t0))) + 1
        for k in range(n):
            if dash and (k // dash) % 2:
                continue
            a = k / max(n - 1, 1)
            self.dot(s0 + a * (s1 - s0), t0 + a * (t1 - t0), colour, r)

    def curve(self, x, y, colour, r=1):
        s, t = self.px(x, y)
        for k in range(len(s) - 1):
            self.line_px(s[k], t[k], s[k + 1], t[k + 1], colour, r)

    def text(self, s, t, string, scale=2):
        for i, ch in enumerate(string):
            bits = _FONT[ch]
            for k, b in enumerate(bits):
                if b == "1":
                    r, c = divmod(k, 3)
                    s0, t0 = int(s + (4 * i + c) * scale), int(t + r * scale)
                    self.img[t0:t0 + scale, s0:s0 + scale] = 0.0

    def axes(self, xticks, yticks):
        black = (0.0, 0.0, 0.0)
        self.line_px(MARGIN, H - MARGIN, W - MARGIN, H - MARGIN, black, 0)
        self.line_px(MARGIN, MARGIN, MARGIN, H - MARGIN, black, 0)
        for x in xticks:
            s, _ = self.px(x, 10 ** self.y0)
            self.line_px(s, H - MARGIN, s, H - MARGIN + 6, black, 0)
            self.text(s - 6, H - MARGIN + 12, f"{x:g}m")
        for y in yticks:
            _, t = self.px(self.x0, y)
            self.line_px(MARGIN - 6, t, MARGIN, t, black, 0)
            self.text(4, t - 5, f"{y:g}")


def measure(resolution=(240, 320), focal_length_px=280.0):
    from scipy import ndimage

    from stages.acquire.capture import STAGE, Params
    from stages.acquire.devices.rig import Rig
    from stages.acquire.devices.sim_optics import SimulatedOptics
    from stages.acquire.flash import depth_compensation, max_compensation_depth
    from stages.contract import run_plan
    from stages.scene import scenes
    from stages.scene.render import render

    base = {"resolution": resolution, "focal_length_px": focal_length_px}
    p = Params(**base)
    images, seconds = {}, {}
    for fl in ("off", "plain", "adaptive"):
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            node = run_plan(STAGE, {}, Params(flash=fl, **base))
        seconds[fl] = time.perf_counter() - t0
        images[fl] = node.arrays["lightfield"][0, 0]
        if fl == "adaptive":
            notes = [str(w.message) for w in caught]
    rig, scene = Rig(), scenes.get("patches")
    geo = render(scene, rig.camera("camera", focal_length_px=focal_length_px, resolution=resolution))
    i_f = SimulatedOptics(scene).flash_intensity
    flash = np.asarray(rig.flash_position)
    rows = []
    for k in range(1, 7):
        inner = ndimage.binary_erosion(geo.primitive == k, iterations=2)
        pts = geo.position[inner].astype(float)
        r = np.linalg.norm(flash - pts, axis=1)
        cos = np.einsum("ij,ij->i", geo.normal[inner], (flash - pts) / r[:, None])
        albedo = geo.albedo[inner].mean(-1)
        f_c = np.minimum(depth_compensation(r, d_off=p.d_off, d_sub=p.d_sub, i_sub=p.I_sub), 255.0) / 255.0
        rows.append({
            "depth": float(np.median(-pts[:, 2])), "r": float(np.median(r)), "pixels": int(inner.sum()),
            "plain": float(np.median((images["plain"] - images["off"])[inner].mean(-1) / albedo)),
            "plain_pred": float(np.median(i_f * p.I_sub / 255 * cos / r**2)),
            "adaptive": float(np.median((images["adaptive"] - images["off"])[inner].mean(-1) / albedo)),
            "virtual_pred": float(np.median(i_f * f_c * cos / r**2)),
            "pixel_spread": np.percentile((images["adaptive"] - images["off"])[inner].mean(-1) / albedo
                                          / (i_f * f_c * cos / r**2) - 1, [5, 95]),
            "cos": float(np.median(cos))})
    d_cmax = max_compensation_depth(d_off=p.d_off, d_sub=p.d_sub, i_sub=p.I_sub)
    return p, rows, d_cmax, seconds, notes, i_f


def plot(path, p, rows, d_cmax, i_f):
    from stages.imageio import write_image

    cv = Canvas(0.5, 6.5, 0.005, 2.0)
    cv.axes(range(1, 7), (0.01, 0.1, 1))
    x = np.linspace(0.8, 6.3, 200)
    cos = np.median([row["cos"] for row in rows])
    d_c = lambda d: np.minimum(p.I_sub * (p.d_sub - p.d_off) ** 2 * d**2 / ((d - p.d_off) ** 2 * p.d_sub**2), 255.0)
    red, blue, grey = (0.85, 0.1, 0.1), (0.1, 0.25, 0.9), (0.5, 0.5, 0.5)
    cv.curve(x, i_f * p.I_sub / 255 * cos / x**2, red)
    cv.curve(x, i_f * d_c(x) / 255 * cos / x**2, blue)
    beyond = x[x > d_cmax]
    unclipped = p.I_sub * (p.d_sub - p.d_off) ** 2 / ((beyond - p.d_off) ** 2 * p.d_sub**2)
    s_, t_ = cv.px(beyond, i_f * unclipped / 255 * cos)
    for k in range(0, len(s_) - 1, 2):    # dotted: the virtual source the flash cannot reach
        cv.dot(s_[k], t_[k], blue, r=1)
    s, _ = cv.px(d_cmax, 1.0)
    cv.line_px(s, MARGIN, s, H - MARGIN, grey, 0, dash=6)
    for row in rows:
        for key, colour in (("plain", red), ("adaptive", blue)):
            cv.dot(*cv.px(row["r"], row[key]), colour, r=4)
    return write_image(path, cv.img, bits=8)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench/flash_falloff.png")
    a = ap.parse_args(argv)
    p, rows, d_cmax, seconds, notes, i_f = measure()
    print(f"patches scene, d_off = {p.d_off} m, d_sub = {p.d_sub} m, I_sub = {p.I_sub:g}, I_max = 255: "
          f"d_cmax = {d_cmax:.2f} m (Eq. 7.11)")
    print("captures: " + ", ".join(f"flash {k} {v:.2f} s" for k, v in seconds.items()))
    for n in notes:
        print(f"warning: {n}")
    print("\nflash light received / albedo (median over each patch), measured vs predicted")
    print(f"{'Z m':>5} {'r m':>6} {'plain':>8} {'1/r^2':>8} {'err':>7}   {'adaptive':>8} {'virtual':>8} {'err':>7}"
          f"   {'B(r-d_off)^2':>12} {'B r^2':>7}   {'per-pixel err p5..p95':>21}")
    sub = min(rows, key=lambda row: abs(row["depth"] - p.d_sub))
    worst = 0.0
    for row in rows:
        e_plain = row["plain"] / row["plain_pred"] - 1
        e_virt = row["adaptive"] / row["virtual_pred"] - 1
        if row["r"] <= d_cmax:
            worst = max(worst, abs(e_virt))
        v_norm = row["adaptive"] * (row["r"] - p.d_off) ** 2 / row["cos"] / (
            sub["adaptive"] * (sub["r"] - p.d_off) ** 2 / sub["cos"])
        p_norm = row["plain"] * row["r"] ** 2 / row["cos"] / (sub["plain"] * sub["r"] ** 2 / sub["cos"])
        mark = "" if row["r"] <= d_cmax else "  (beyond d_cmax: full power, 1/r^2)"
        lo, hi = row["pixel_spread"]
        print(f"{row['depth']:5.2f} {row['r']:6.3f} {row['plain']:8.4f} {row['plain_pred']:8.4f} {100 * e_plain:+6.2f}%"
              f"   {row['adaptive']:8.4f} {row['virtual_pred']:8.4f} {100 * e_virt:+6.2f}%"
              f"   {v_norm:12.3f} {p_norm:7.3f}   {100 * lo:+6.2f}%..{100 * hi:+6.2f}%{mark}")
    print(f"\nlargest deviation from the virtual source up to d_cmax: {100 * worst:.2f} % (target < 5 %)")
    print("B(r-d_off)^2 is flat (1.000) where the light falls off as the virtual source 2 m behind; "
          "B r^2 is flat for the plain flash (1/r^2, baseline)")
    path = plot(a.out, p, rows, d_cmax, i_f)
    print(f"plot: {path} (log brightness vs distance; red plain flash, blue adaptive; squares measured, "
          f"lines predicted, dotted the unreachable virtual source; dashed d_cmax)")
    return 0 if worst < 0.05 else 1


if __name__ == "__main__":
    sys.exit(main())
