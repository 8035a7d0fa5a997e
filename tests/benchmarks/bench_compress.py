"""Rate-quality of hologram compression (Sect. 6.4): rendered-view PSNR at 2, 4, 6, 8 bits per sample.

Run: python tests/benchmarks/bench_compress.py [--out out/bench/compress_rate_quality.png]

Hologram: a textured plane of point sources (one per pixel of a 48 x 48 view, 2 speckle sets)
at the focus distance, 384^2 samples. Each hologram is quantized by the ``compress`` stage
(Lloyd-Max, non-linear) and, as the same-run baseline, by the uniform quantizer; the centre
view rendered from it (inverse-mapping camera) is compared with the view rendered from the
uncompressed hologram. The curve is drawn into an image (OpenCV) and written with
stages.imageio.write_image.
"""

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from stages import compress  # noqa: E402
from stages.contract import NodeView, run_plan  # noqa: E402
from stages.imageio import write_image  # noqa: E402
from stages.inverse_ops.views import lightfield_views  # noqa: E402
from tests.inverse._holograms import point_sources  # noqa: E402

LAM, PITCH, N, F_PX, Z_F, RES = 0.5e-6, 2e-6, 384, 320.0, 20e-3, 48
BITS = (2, 4, 6, 8)


def render(field):
    return lightfield_views(field, pitch=PITCH, wavelength=LAM, hologram_shape=(N, N), grid=(1, 1), baseline=1e-4,
                            resolution=(RES, RES), focal_length_px=F_PX, focus_distance=Z_F, aperture_samples=256,
                            amplitude="unit")[0, 0]


def psnr(a, ref):
    return 10 * np.log10(ref.max() ** 2 / np.mean((a - ref) ** 2))


def plot(curves, path):
    """Line plot of PSNR (dB) against bits per complex sample, drawn with OpenCV."""
    w, h, m = 640, 420, 60
    img = np.full((h, w, 3), 255, np.uint8)
    lo = min(0.0, 10 * np.floor(min(min(v) for v in curves.values()) / 10))
    hi = 10 * np.ceil(max(max(v) for v in curves.values()) / 10)
    xs = lambda b: int(m + (b - 1) / 8 * (w - 2 * m))
    ys = lambda p: int(h - m - (p - lo) / (hi - lo) * (h - 2 * m))
    cv2.rectangle(img, (m, m), (w - m, h - m), (0, 0, 0), 1)
    for b in BITS:
        cv2.line(img, (xs(b), h - m), (xs(b), h - m + 5), (0, 0, 0), 1)
        cv2.putText(img, str(b), (xs(b) - 5, h - m + 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    for p in np.arange(lo, hi + 1, 10):
        cv2.line(img, (m - 5, ys(p)), (m, ys(p)), (0, 0, 0), 1)
        cv2.putText(img, f"{p:.0f}", (m - 35, ys(p) + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    cv2.putText(img, "bits per complex sample", (w // 2 - 90, h - 15), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1)
    cv2.putText(img, "rendered-view PSNR (dB) vs uncompressed", (m, 35), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1)
    colours = {"lloyd": (200, 40, 40), "uniform": (40, 40, 200)}
    for i, (name, vals) in enumerate(curves.items()):
        pts = [(xs(b), ys(p)) for b, p in zip(BITS, vals)]
        for a, b in zip(pts[:-1], pts[1:]):
            cv2.line(img, a, b, colours[name], 2, cv2.LINE_AA)
        for pt in pts:
            cv2.circle(img, pt, 4, colours[name], -1, cv2.LINE_AA)
        cv2.putText(img, name + (" (non-linear)" if name == "lloyd" else ""), (m + 15, m + 25 + 22 * i),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.55, colours[name], 1)
    return write_image(path, img[..., ::-1].copy(), bits=8)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="out/bench/compress_rate_quality.png")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    t, s = np.mgrid[:RES, :RES]
    pts = np.stack([Z_F * (s - (RES - 1) / 2) / F_PX, -Z_F * (t - (RES - 1) / 2) / F_PX, np.full(s.shape, -Z_F)], -1)
    texture = 0.15 + 0.7 * rng.random((RES, RES))
    sets = (s + t) % 2
    field = np.stack([point_sources((N, N), pitch=PITCH, wavelength=LAM, points=pts[sets == k],
                                    amplitudes=np.sqrt(texture[sets == k]),
                                    phases=rng.random(int((sets == k).sum())) * 2 * np.pi, unit=True)
                      for k in range(2)])[:, None]
    ref = render(field[:, 0])
    node = NodeView.from_numpy({"field": field}, {"pitch": PITCH, "wavelengths": [LAM], "shape": [N, N]})
    curves = {}
    print(f"hologram {N}^2 x 2 sets; view {RES}^2 through a 256-sample aperture; 64 bits per sample uncompressed")
    print(f"{'bits':>4} {'lloyd PSNR':>10} {'uniform PSNR':>12} {'bits incl. codebook':>19}")
    for scheme in ("lloyd", "uniform"):
        curves[scheme] = []
        for b in BITS:
            out = run_plan(compress.STAGE, {"hologram": node}, compress.Params(bits=b, scheme=scheme, rows_per_tile=128))
            curves[scheme].append(psnr(render(out.arrays["field"][...][:, 0]), ref))
            if scheme == "lloyd":
                curves.setdefault("_rate", []).append(out.attrs["bits_per_sample_with_codebook"])
    rate = curves.pop("_rate")
    for i, b in enumerate(BITS):
        print(f"{b:4d} {curves['lloyd'][i]:10.2f} {curves['uniform'][i]:12.2f} {rate[i]:19.3f}")
    print(f"plot: {plot(curves, args.out)}")


if __name__ == "__main__":
    main()
