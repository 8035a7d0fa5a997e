"""propagate_window / read_window against an analytic Gaussian beam and plain slicing."""

import numpy as np
import pytest

from stages.optics.waves import grid
from stages.optics.window import propagate_window, read_window

N, P, LAM, W0 = 512, 1e-6, 0.5e-6, 10e-6
BEAM = (60e-6, -40e-6)   # beam axis (x, y), m


def gaussian_beam(y, x, z):
    """Paraxial Gaussian beam with waist W0 at z = 0: (q0/q) e^{ikz} e^{ik rho^2/(2q)}, q = z - i z_R."""
    k = 2 * np.pi / LAM
    zr = k * W0 ** 2 / 2
    q0, q = -1j * zr, z - 1j * zr
    rho2 = (x - BEAM[0]) ** 2 + (y - BEAM[1]) ** 2
    return q0 / q * np.exp(1j * k * z) * np.exp(1j * k * rho2 / (2 * q))


class Reader:
    """read(rows, cols) over a field, remembering the largest block read."""

    def __init__(self, field):
        self.field, self.largest = field, (0, 0)

    def __call__(self, rows, cols):
        block = self.field[rows, cols]
        self.largest = max(self.largest, block.shape)
        return block


@pytest.fixture(scope="module")
def source():
    y, x = grid((N, N), P)
    return gaussian_beam(y, x, 0.0).astype(np.complex64)


def test_read_window_is_a_slice_padded_with_zeros(source):
    win, (x0, y0) = read_window(Reader(source), (N, N), pitch=P, center=(-250.2e-6, 10.4e-6), size=32)
    # window sample 16 nearest to the centre: column 256 - 250 = 6, row 256 + 10 = 266
    assert (x0, y0) == pytest.approx((-250e-6, 10e-6))
    assert np.array_equal(win[:, 16:], source[250:282, 0:16]) and not win[:, :6].any()
    assert win.dtype == np.complex64 and win.shape == (32, 32)


def test_window_matches_the_propagated_gaussian_beam(source):
    # Sub-sample centre (0.3, 0.4 samples off the grid), 0.2 mm away; light within 20 degrees.
    z, centre = 0.2e-3, (BEAM[0] + 0.3e-6, BEAM[1] + 0.4e-6)
    read = Reader(source)
    got = propagate_window(read, (N, N), pitch=P, wavelength=LAM, distance=z, center=centre, size=64,
                           reach=z * np.tan(np.deg2rad(20)))
    y, x = grid((64, 64), P)
    want = gaussian_beam(y + centre[1], x + centre[0], z)
    # paraxial truth: non-paraxial phase ~ k z theta^4 / 8 ~ 3e-4 rad for this beam
    assert np.abs(got - want).max() < 2e-3 * np.abs(want).max()
    # only the window widened by the reach was read, not the whole plane
    assert read.largest[0] <= 64 + 2 * (int(np.ceil(z * np.tan(np.deg2rad(20)) / P)) + 1)


def test_window_at_distance_zero_is_the_nearest_sample_window(source):
    got = propagate_window(Reader(source), (N, N), pitch=P, wavelength=LAM, distance=0.0, center=(3.4e-6, 0.0),
                           size=16)
    assert np.array_equal(got, source[248:264, 251:267])


def test_negative_distance_is_refused(source):
    with pytest.raises(ValueError, match="distance"):
        propagate_window(Reader(source), (N, N), pitch=P, wavelength=LAM, distance=-1e-3, center=(0, 0), size=16,
                         reach=0.0)
