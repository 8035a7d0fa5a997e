"""Non-linear quantization (Sect. 6.4): Lloyd-Max against the Gaussian's known optimum; the stage."""

import numpy as np
import pytest

from stages import compress
from stages.contract import NodeView, run_plan
from stages.inverse_ops.quantize import decode, encode, fit_levels, lloyd_max


def test_lloyd_max_matches_the_gaussian_optimum():
    x = np.random.default_rng(0).standard_normal(400_000)
    # Max (1960): 1 bit -> +-sqrt(2/pi) = +-0.7979, MSE 0.3634; 2 bits -> +-0.4528, +-1.510, MSE 0.1175.
    # The MSE is flat near the optimum, so levels get 0.02 and the distortion 1 %.
    for n, optimum, mse in ((2, [-0.7979, 0.7979], 0.3634), (4, [-1.510, -0.4528, 0.4528, 1.510], 0.1175)):
        lv = lloyd_max(x, n)
        np.testing.assert_allclose(lv, optimum, atol=0.02)
        q = lv[np.searchsorted(0.5 * (lv[1:] + lv[:-1]), x)]
        assert abs(np.mean((q - x) ** 2) / mse - 1) < 0.01


@pytest.mark.parametrize("bits", [2, 4, 6, 8])
def test_lloyd_beats_uniform_and_error_falls_with_bits(bits):
    rng = np.random.default_rng(bits)
    z = (rng.standard_normal(50_000) + 1j * rng.standard_normal(50_000)).astype(np.complex64)
    err = {}
    for scheme in ("lloyd", "uniform"):
        lv = fit_levels(z, bits, scheme=scheme)
        err[scheme] = np.mean(np.abs(decode(encode(z, lv), lv) - z) ** 2)
    assert err["lloyd"] < err["uniform"]
    coarser = fit_levels(z, max(bits - 2, 2))
    if bits > 2:
        assert err["lloyd"] < np.mean(np.abs(decode(encode(z, coarser), coarser) - z) ** 2)


def test_stage_codes_decode_to_its_field():
    rng = np.random.default_rng(1)
    field = (rng.standard_normal((2, 1, 40, 16)) + 1j * rng.standard_normal((2, 1, 40, 16))).astype(np.complex64)
    node = NodeView.from_numpy({"field": field}, {"pitch": 1e-6, "wavelengths": [1e-6]})
    out = run_plan(compress.STAGE, {"hologram": node}, compress.Params(bits=4, rows_per_tile=16))
    codes, levels, dec = (out.arrays[n][...] for n in ("codes", "levels", "field"))
    assert codes.dtype == np.uint8 and codes.max() <= 3 and levels.shape == (3, 2, 1, 4)
    np.testing.assert_array_equal(dec[:, :, 16:32], decode(codes[:, :, 16:32], levels[1, 0, 0])[:, :, :, :] * 0
                                  + np.stack([decode(codes[i, :, 16:32], levels[1, i, 0]) for i in range(2)]))
    assert out.attrs["bits"] == 4 and out.attrs["bits_per_sample_with_codebook"] > 4


@pytest.mark.parametrize("bits", [3, 0, 18])
def test_bad_bit_depth(bits):
    with pytest.raises(ValueError, match="even integer in 2..16"):
        compress.Params(bits=bits)
