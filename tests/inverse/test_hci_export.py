"""The inverse mapping's light field goes round trip through an HCI folder (write_hci / read_hci)."""

import numpy as np

from stages import inverse
from stages.acquire.lightfield import read_hci, write_hci
from stages.contract import NodeView, run_plan
from tests.inverse._holograms import point_sources


def test_inverse_output_round_trips_through_an_hci_folder(tmp_path):
    lam, p, n = 0.5e-6, 2e-6, 256
    pts = [(0.0, 0.0, -20e-3), (0.1e-3, 0.05e-3, -18e-3)]
    field = np.stack([point_sources((n, n), pitch=p, wavelength=lam, points=pts, unit=True)] * 3)[None]
    attrs = dict(pitch=p, wavelengths=[lam] * 3, shape=[n, n], z=0.0, grid=[3, 3], resolution=[16, 16],
                 baseline=100e-6, focal_length_px=320.0, focus_distance=20e-3, disparity_range=[0.0, 0.2],
                 amplitude="unit")
    out = run_plan(inverse.STAGE, {"hologram": NodeView.from_numpy({"field": field}, attrs)})
    lf = np.clip(out.arrays["lightfield"][...], 0, 1)
    write_hci(tmp_path / "hci", lf, out.attrs)
    back = read_hci(tmp_path / "hci")
    assert back.lightfield.shape == lf.shape
    np.testing.assert_allclose(back.lightfield, lf, atol=0.01)       # 8-bit sRGB quantization
    assert abs(back.attrs["focal_length_px"] - 320.0) < 1e-6 and abs(back.attrs["baseline"] - 100e-6) < 1e-12
