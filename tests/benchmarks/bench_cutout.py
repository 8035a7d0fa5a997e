"""Loss of data (Sect. 6.4): a 25 % cut-out, apodized vs hard, seen by a view whose aperture sees the rest.

Run: python tests/benchmarks/bench_cutout.py

Scene: a textured plane at the focus distance, one point source per pixel of a 32 x 32 view, in
4 speckle sets (2 x 2 lattice, independent phases), "unit" amplitudes. Hologram 320^2 samples;
the view's aperture is 256 samples wide, centred. The cut-out is a 160^2 square (25 % of the
hologram) over one quadrant, i.e. 31 % of the aperture. The renderer's exposure is corrected by
the known loss of window energy (sum w^2 T^2 / sum w^2) -- no fit to the image. Prints PSNR
against the texture for the uncut hologram (the same-run baseline), the apodized and the hard
cut, and the ringing of a single point source (energy farther than 3 px from its pixel).

Also printed per case: the diffraction bound, the PSNR of the texture blurred by the cut
hologram's own point-spread function (the image of one point source through the same cut,
measured in the same run). The remaining aperture is smaller and L-shaped, so its PSF is wider
than the full aperture's: that blur, not the reconstruction, caps the cut view's PSNR (about
30 dB here, while the uncut reconstruction is numerically near exact), so "keeps 90 % of the
uncut PSNR" cannot hold once the uncut view is exact; the cut views are compared with the bound.
"""

import sys
from pathlib import Path

import numpy as np
from scipy.signal import fftconvolve

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from stages import cutout  # noqa: E402
from stages.contract import NodeView, run_plan  # noqa: E402
from stages.inverse_ops.stft import window  # noqa: E402
from stages.inverse_ops.views import lightfield_views  # noqa: E402
from tests.inverse._holograms import point_sources  # noqa: E402

LAM, PITCH, N, F_PX, Z_F, RES, APERTURE = 0.5e-6, 2e-6, 320, 320.0, 20e-3, 32, 256


def view(field, apodization="cosine"):
    return lightfield_views(field, pitch=PITCH, wavelength=LAM, hologram_shape=(N, N), grid=(1, 1), baseline=1e-4,
                            resolution=(RES, RES), focal_length_px=F_PX, focus_distance=Z_F,
                            aperture_samples=APERTURE, apodization=apodization, amplitude="unit")[0, 0]


def psnr(a, b):
    return 10 * np.log10(1 / np.mean((a - b) ** 2))


def exposure(transmission):
    w = window(APERTURE)
    w2 = np.outer(w, w) ** 2
    lo = (N - APERTURE) // 2
    t = transmission[lo:lo + APERTURE, lo:lo + APERTURE]
    return float((w2 * t ** 2).sum() / w2.sum())


def diffraction_bound(texture, psf_image):
    """PSNR of ``texture`` blurred by a point's image (its PSF, 7x7 about its peak, normalised)."""
    i, j = np.unravel_index(np.argmax(psf_image), psf_image.shape)
    psf = psf_image[i - 3:i + 4, j - 3:j + 4]
    blurred = fftconvolve(np.pad(texture, 3, mode="reflect"), psf[::-1, ::-1] / psf.sum(), mode="valid")
    return psnr(blurred, texture)


def main():
    rng = np.random.default_rng(0)
    t, s = np.mgrid[:RES, :RES]
    pts = np.stack([Z_F * (s - (RES - 1) / 2) / F_PX, -Z_F * (t - (RES - 1) / 2) / F_PX, np.full(s.shape, -Z_F)], -1)
    texture = 0.15 + 0.7 * rng.random((RES, RES))
    sets = (s % 2) + 2 * (t % 2)
    field = np.stack([point_sources((N, N), pitch=PITCH, wavelength=LAM, points=pts[sets == k],
                                    amplitudes=np.sqrt(texture[sets == k]),
                                    phases=rng.random(int((sets == k).sum())) * 2 * np.pi, unit=True)
                      for k in range(4)])[:, None]
    point = point_sources((N, N), pitch=PITCH, wavelength=LAM, points=[(0.5 * Z_F / F_PX, -0.5 * Z_F / F_PX, -Z_F)],
                          unit=True)[None, None]
    attrs = {"pitch": PITCH, "wavelengths": [LAM], "shape": [N, N]}
    region = [[-N * PITCH / 2, 0.0, 0.0, N * PITCH / 2]]        # one quadrant: 160^2 of 320^2 samples
    ref = view(field[:, 0])
    base = psnr(ref, texture)
    print(f"hologram {N}^2, aperture {APERTURE} samples, cut-out 25 % of the hologram (one quadrant)")
    print(f"{'case':>22} {'PSNR dB':>8} {'of uncut':>8} {'ringing':>8} {'bound dB':>9} {'of bound':>8}")
    pref = view(point[:, 0])
    ring_ref = 1 - pref[13:20, 13:20].sum() / pref.sum()
    bound = diffraction_bound(texture, pref)
    print(f"{'uncut (baseline)':>22} {base:8.2f} {100.0:7.1f}% {ring_ref:8.4f} {bound:9.2f} {100 * base / bound:7.1f}%")
    for width, name in ((0.0, "hard cut"), (40e-6, "apodized 20 samples"), (80e-6, "apodized 40 samples")):
        params = cutout.Params(regions=region, apodization_width=width)
        cut = run_plan(cutout.STAGE, {"hologram": NodeView.from_numpy({"field": field}, attrs)}, params)
        trans = cutout.transmission((N, N), pitch=PITCH, regions=params.regions, apodization_width=width)
        img = view(cut.arrays["field"][...][:, 0]) / exposure(trans)
        pcut = run_plan(cutout.STAGE, {"hologram": NodeView.from_numpy({"field": point}, attrs)}, params)
        pimg = view(pcut.arrays["field"][...][:, 0])
        ring = 1 - pimg[13:20, 13:20].sum() / pimg.sum()
        p = psnr(img, texture)
        bound = diffraction_bound(texture, pimg)
        print(f"{name:>22} {p:8.2f} {100 * p / base:7.1f}% {ring:8.4f} {bound:9.2f} {100 * p / bound:7.1f}%")
    print("ringing: fraction of a point source's light farther than 3 px from its pixel (cosine-apodized camera)")


if __name__ == "__main__":
    main()
