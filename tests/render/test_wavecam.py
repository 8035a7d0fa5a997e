"""Image-formation pieces of the wave camera against straightforward references."""

import numpy as np
import pytest
import scipy.fft

from stages.holo.pose import pixel_direction_cosines
from stages.holo.wavecam import apply_pupil, pixel_samples, pupil
from stages.optics.camera import aperture_mask, apodization, thin_lens

P, LAM, F = 4e-6, 500e-9, 0.1


def _bin_pixels(size, scale, res, f_px, pp):
    """Independent reference: the pixel (t, s) (floats) each centred bin's direction is imaged at."""
    k = (np.arange(size) - size // 2) / scale
    beta, alpha = np.meshgrid(k, k, indexing="ij")
    g = np.sqrt(np.clip(1 - alpha ** 2 - beta ** 2, 1e-12, None))
    cs, ct = pp if pp is not None else ((res[1] - 1) / 2, (res[0] - 1) / 2)
    return ct + f_px * beta / g, cs - f_px * alpha / g


@pytest.mark.parametrize("f_px,pp", [(44.4, None), (44.4, (12.3, 25.0)), (30.0, (15.0, 12.0))])
def test_pixel_samples_count_every_bin_in_the_image_once(f_px, pp):
    # Energy of a random spectrum: the image holds exactly the bins whose directions land on it
    # (away from the image's edge, where a bin's extent straddles it), each bin at its own pixel.
    res, size, lam, pitch = (32, 40), 255, 1.0, 1.0 / (2 * 0.7)
    scale = size * pitch / lam
    rng = np.random.default_rng(3)
    spec = (rng.standard_normal((size, size)) + 1j * rng.standard_normal((size, size))).astype(np.complex64)
    img = pixel_samples(spec, pitch=pitch, wavelength=lam, resolution=res, focal_length_px=f_px, principal_point=pp)
    inten = scipy.fft.fftshift(np.abs(spec.astype(np.complex128)) ** 2)
    t, s = _bin_pixels(size, scale, res, f_px, pp)
    inside = (t > 0.5) & (t < res[0] - 1.5) & (s > 0.5) & (s < res[1] - 1.5)
    straddle = (t > -1) & (t < res[0]) & (s > -1) & (s < res[1]) & ~inside     # bin extents < 0.5 px
    assert inten[inside].sum() <= img.sum() <= inten[inside].sum() + inten[straddle].sum()
    # A bin whose extent lies inside one pixel is counted there alone: compare interior pixels
    # with a nearest-pixel histogram; the bins near pixel borders are shared, so only the
    # totals over 4x4 blocks (sharing happens across their borders too) are compared loosely.
    want = np.zeros(res)
    np.add.at(want, (np.floor(t[inside] + 0.5).astype(int), np.floor(s[inside] + 0.5).astype(int)), inten[inside])
    block = lambda x: x[4:28, 4:36].reshape(6, 4, 8, 4).sum(axis=(1, 3))
    assert np.allclose(block(img), block(want), rtol=0.1)


@pytest.mark.parametrize("f_px,pp", [(44.4, None), (44.4, (12.3, 25.0)), (30.0, (15.0, 12.0))])
def test_a_single_bin_is_shared_out_exactly_once(f_px, pp):
    # Any bin under an interior pixel sums to 1 over the image (to rounding), on or off axis and
    # for a non-integer number of bins per pixel; the old box of the on-axis pixel width read
    # off-axis points up to 1.6 times.
    res, size, lam, pitch = (32, 40), 257, 1.0, 1.0 / (2 * 0.7)
    scale = size * pitch / lam
    alpha, beta = pixel_direction_cosines(res, f_px, pp)
    for i in range(1, res[0] - 1, 3):
        for j in range(1, res[1] - 1, 3):
            spec = np.zeros((size, size), np.complex64)
            spec[int(round(beta[i, j] * scale)) % size, int(round(alpha[i, j] * scale)) % size] = 1.0
            img = pixel_samples(spec, pitch=pitch, wavelength=lam, resolution=res, focal_length_px=f_px,
                                principal_point=pp)
            assert img.sum() == pytest.approx(1.0, abs=1e-12), (i, j)
            assert np.unravel_index(img.argmax(), res) in {(i + a, j + b) for a in (-1, 0, 1) for b in (-1, 0, 1)}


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
