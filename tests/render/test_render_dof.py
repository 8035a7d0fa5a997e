"""Depth of field of the wave camera against Appendix A, and refocusing (thesis Sect. 4.4.1, App. A)."""

import numpy as np
import pytest

from stages import render
from stages.contract import run_plan
from stages.optics.limits import circle_of_confusion
from tests.render.helpers import WAVELENGTH, encircled_diameter, point_hologram

APERTURE = 1.6e-3   # 400 samples
F_PX = 1e4          # 0.1 mrad pixels


@pytest.fixture(scope="module")
def holograms():
    return {z: point_hologram(source=(0.0, 0.0, -z)) for z in (0.1, 0.115)}


def blur(node, focus):
    img = run_plan(render.STAGE, {"hologram": node}, render.Params(
        focus_distance=focus, aperture=APERTURE, apodization="none", resolution=(96, 96),
        focal_length_px=F_PX)).arrays["image"][:][..., 0]
    return encircled_diameter(img, 0.84)


def coc_px(z, focus):
    """Appendix A CoC (Eq. A.1 + diffraction, RSS) in pixels of the wave camera.

    The wave camera images to infinity; any thin lens f with the same aperture D, focused at
    ``focus``, has sensor distance s = f z_f / (z_f - f), and CoC / s is the angular blur
    D |1/z - 1/z_f| (+ 2.44 lambda / D), whatever f (here f = 50 mm).
    """
    f = 0.05
    c = circle_of_confusion(z, focal_length=f, f_number=f / APERTURE, focus_distance=focus, wavelength=WAVELENGTH)
    return c.total / (f * focus / (focus - f)) * F_PX


@pytest.mark.parametrize("focus", [0.085, 0.09, 0.095, 0.0975, 0.1025, 0.105, 0.11, 0.12])
def test_defocus_blur_matches_the_circle_of_confusion(holograms, focus):
    # Blur = diameter holding 84 % of the energy (the Airy disc's first dark ring holds 83.8 %,
    # a uniform defocus disc of diameter c gives 0.92 c). Tolerance 20 % (issue). In exact focus
    # this measure sits on the flat part of the Airy encircled-energy curve and reads ~0.77 of
    # 2.44 lambda/D at 0.1 mrad pixels; the in-focus spot size is tested by its FWHM instead.
    measured = blur(holograms[0.1], focus)
    assert measured == pytest.approx(coc_px(0.1, focus), rel=0.2)


@pytest.mark.parametrize("depth", [0.1, 0.115])
def test_refocusing_moves_the_sharp_plane_as_the_thin_lens_predicts(holograms, depth):
    # Eq. 4.7 with the image at infinity: a point at d_O is sharpest for f = d_O.
    focus = depth * np.array([0.94, 0.97, 1.0, 1.03, 1.06])
    b = np.array([blur(holograms[depth], f) for f in focus])
    assert np.argmin(b) == 2
    # parabola through the three best settings: vertex within 1 % of the depth
    c2, c1, _ = np.polyfit(focus[1:4], b[1:4], 2)
    assert -c1 / (2 * c2) == pytest.approx(depth, rel=0.01)
