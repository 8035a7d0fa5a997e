"""Image-formation pieces of the wave camera against straightforward references."""

import numpy as np
import pytest
import scipy.fft
from scipy.ndimage import convolve1d, map_coordinates

from stages.holo.wavecam import apply_pupil, box_kernel, pixel_samples, pupil
from stages.optics.camera import aperture_mask, apodization, thin_lens

P, LAM, F = 4e-6, 500e-9, 0.1


def test_box_kernel_weights():
    assert np.allclose(box_kernel(0.7), [1.0])
    assert np.allclose(box_kernel(2.0), [0.25, 0.5, 0.25])
    assert np.allclose(box_kernel(2.6), np.array([0.8, 1.0, 0.8]) / 2.6)
    assert np.allclose(box_kernel(5.2), np.full(5, 0.2))     # wide: nearest odd integer width


@pytest.mark.parametrize("size", [64, 63])
@pytest.mark.parametrize("width", [0.7, 2.0, 2.6, 3.97, 5.5, 9.0])
def test_pixel_samples_are_bilinear_samples_of_the_box_filtered_intensity(size, width):
    # Reference: centre the spectrum, |.|^2, separable box (zero outside), bilinear lookup at the
    # pixels' bins; the fused kernel (boxes up to 5 taps) and the wide-box path must agree with it.
    rng = np.random.default_rng(5)
    spec = (rng.standard_normal((size, size)) + 1j * rng.standard_normal((size, size))).astype(np.complex64)
    alpha = rng.uniform(-0.07, 0.07, (9, 11))     # band edge lambda / (2 p) = 0.0625: some outside
    beta = rng.uniform(-0.07, 0.07, (9, 11))
    inten = scipy.fft.fftshift(np.abs(spec.astype(np.complex128)) ** 2)
    k = box_kernel(width)
    filt = convolve1d(convolve1d(inten, k, axis=0, mode="constant"), k, axis=1, mode="constant")
    scale = size * P / LAM
    want = map_coordinates(filt, [beta.ravel() * scale + size // 2, alpha.ravel() * scale + size // 2],
                           order=1, mode="constant").reshape(alpha.shape)
    got = pixel_samples(spec, pitch=P, wavelength=LAM, alpha=alpha, beta=beta, width=width)
    assert np.allclose(got, want, rtol=1e-5, atol=1e-5 * want.max())
    assert (got == 0).any()                        # directions beyond the sampled band read 0


@pytest.mark.parametrize("shape,apod", [("circular", "cosine"), ("circular", "none"),
                                        ("rectangular", "cosine"), ("rectangular", "none")])
@pytest.mark.parametrize("aperture", [64 * P, 50.3 * P])
def test_pupil_quadrant_mirrors_to_the_full_optics_pupil(shape, apod, aperture):
    n = 64
    quadrant, w2 = pupil(n, pitch=P, wavelength=LAM, focal_length=F, aperture=aperture, shape=shape,
                         apodization=apod)
    w = (apodization((n, n), pitch=P, size=aperture, aperture=shape) if apod == "cosine"
         else aperture_mask((n, n), pitch=P, size=aperture, kind=shape))
    want = w * thin_lens((n, n), pitch=P, wavelength=LAM, focal_length=F)
    field = (np.arange(n * n).reshape(n, n) % 7 + 1j).astype(np.complex64)
    got = apply_pupil(field, quadrant)
    assert np.allclose(got, field * want, atol=1e-5)
    assert w2 == pytest.approx(float((w.astype(np.float64) ** 2).sum()), rel=1e-6)
    padded = apply_pupil(field, quadrant, size=80)
    assert np.array_equal(padded[:n, :n], got) and not padded[n:].any() and not padded[:, n:].any()


def test_overwrite_reuses_the_field_buffer_only_when_asked():
    n = 16
    quadrant, _ = pupil(n, pitch=P, wavelength=LAM, focal_length=F, aperture=n * P)
    field = np.ones((n, n), np.complex64)
    kept = apply_pupil(field, quadrant)
    assert np.all(field == 1) and kept is not field
    again = apply_pupil(field, quadrant, overwrite=True)
    assert again is field and np.array_equal(field, kept)


def test_rendering_leaves_a_numpy_hologram_untouched():
    # The renderer multiplies the pupil into the field it reads; a read that is a view of the
    # caller's array must be copied first.
    from stages import render
    from stages.contract import NodeView, run_plan
    from tests.render.helpers import point_hologram

    node = point_hologram(n=128)
    field = node.arrays["field"][:]
    raw = NodeView.from_numpy({"field": field}, node.attrs)
    raw.arrays["field"] = field                       # plain ndarray: slicing returns views
    p = render.Params(focus_distance=0.1, aperture=128 * P, resolution=(8, 8), focal_length_px=400.0)
    before = field.copy()
    a = run_plan(render.STAGE, {"hologram": raw}, p).arrays["image"][:]
    b = run_plan(render.STAGE, {"hologram": raw}, p).arrays["image"][:]
    assert np.array_equal(field, before) and np.array_equal(a, b) and a.max() > 0
