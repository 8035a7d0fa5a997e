"""The wave camera on tiny data: point images, spot size, poses, real holograms, bad cameras."""

import numpy as np
import pytest

from stages import hologram, render
from stages.contract import NodeView, run_plan
from stages.holo.pose import CameraPlacementError
from tests.hologram.tiny import lf_attrs, point_lightfield
from tests.render.helpers import PITCH, WAVELENGTH, centroid, point_hologram

F, B, ZF = 20.0, 0.01, 1.0


@pytest.fixture(scope="module")
def point_node():
    """Hologram of a light field that sees one point at centre-view pixel (7, 8), disparity 2 px."""
    lf = point_lightfield(lf_attrs(), 7, 8, disparity=2.0)
    return run_plan(hologram.STAGE, {"lightfield": lf}, hologram.Params(oversampling=1.0))


def depth_of(disparity):
    return 1 / (disparity / (F * B) + 1 / ZF)


@pytest.mark.parametrize("x", [0.0, 0.005, 0.01])
def test_single_point_renders_to_one_bright_pixel_where_predicted(point_node, x):
    # Camera at x (a novel position for x = 5 mm, between two input cameras), sensor-shifted like
    # the light field, focused on the point: it appears at s = s_c - d x / b (HCI convention).
    img = run_plan(render.STAGE, {"hologram": point_node}, render.Params(
        position=(x, 0, 0), look_at=(x, 0, -1), sensor_shift=True, focus_distance=depth_of(2.0))).arrays["image"][:]
    g = img[..., 1]
    assert np.unravel_index(np.argmax(g), g.shape) == (7, round(8 - 2 * x / B))
    # radiometry: the point's energy (ray intensity 1) lands in its 3x3 neighbourhood
    t, s = 7, round(8 - 2 * x / B)
    assert g[t - 1:t + 2, s - 1:s + 2].sum() == pytest.approx(1.0, rel=0.15)
    assert g.sum() - g[t - 1:t + 2, s - 1:s + 2].sum() < 0.1
    assert img.dtype == np.float32 and img.shape == (16, 16, 3)


def test_point_spot_is_airy_sized(point_node):
    # 4x finer pixels, plain circular aperture D = b: FWHM of the Airy pattern = 1.029 lambda / D
    # (rad) times f_px. Tolerance 15 % (bilinear sampling of the spectrum widens it by ~7 %).
    img = run_plan(render.STAGE, {"hologram": point_node}, render.Params(
        focus_distance=depth_of(2.0), resolution=(64, 64), focal_length_px=4 * F, apodization="none",
        chromatic=False, sensor_shift=True)).arrays["image"][:][..., 1]
    i, j = np.unravel_index(np.argmax(img), img.shape)
    assert (abs(i - 29.5) <= 0.5) and (abs(j - 33.5) <= 0.5)
    row = img[i]
    half = row.max() / 2
    above = np.nonzero(row >= half)[0]
    lo, hi = above[0], above[-1]
    left = lo - 1 + (half - row[lo - 1]) / (row[lo] - row[lo - 1])
    right = hi + (row[hi] - half) / (row[hi] - row[hi + 1])
    lam = point_node.attrs["wavelengths"][1]
    assert right - left == pytest.approx(1.029 * lam / B * 4 * F, rel=0.15)


def test_chromatic_focal_shift_follows_the_wavelength_ratio():
    f = render.channel_focal_lengths([633e-9, 532e-9, 450e-9], 1.0, True)
    assert np.allclose(f, [633 / 532, 1.0, 450 / 532])
    assert np.allclose(render.channel_focal_lengths([633e-9, 532e-9], 2.0, False), 2.0)


@pytest.mark.parametrize("position,look_at", [
    ((3e-4, 0.0, 0.03), (3e-4, 0.0, -1.0)),        # parallel, 3 cm in front, offset
    ((0.0, 0.0, 0.02), (0.003, 0.0, -1.0)),       # tilted about y
    ((2e-4, -1e-4, 0.01), (-0.002, 0.002, -0.5)),  # offset and tilted about both axes
])
def test_point_image_position_matches_the_pinhole_projection(position, look_at):
    node = point_hologram(source=(1e-4, 0.0, -0.1))
    p = render.Params(position=position, look_at=look_at, focus_distance=0.1 + position[2], aperture=1.2e-3,
                      resolution=(64, 64), focal_length_px=2000.0)
    img = run_plan(render.STAGE, {"hologram": node}, p).arrays["image"][:][..., 0]
    pose = render.resolve_camera(node.attrs, p).pose
    d = np.array([1e-4, 0.0, -0.1]) - pose.position
    x, y, z = d @ pose.right, d @ pose.up, d @ pose.forward
    want = (31.5 - 2000 * y / z, 31.5 + 2000 * x / z)
    got = centroid(img)
    assert np.allclose(got, want, atol=0.5), (got, want)


def test_real_hologram_is_reconstructed_with_its_reference_wave():
    # H = |O + R|^2 with an off-axis plane reference; U = R (H - mean H) puts the object wave back
    # (its image at the point's pixel) and sends the twin term elsewhere.
    n = 512
    obj = point_hologram(n=n, source=(0.0, 0.0, -0.1)).arrays["field"][:][0, 0]
    alpha = 0.03
    x = (np.arange(n) - n / 2) * PITCH
    ref = np.exp(2j * np.pi / WAVELENGTH * alpha * x)[None, :] * np.ones((n, 1))
    holo = (np.abs(obj + ref) ** 2).astype(np.float32)
    node = NodeView.from_numpy({"hologram": holo}, {"pitch": PITCH, "wavelengths": [WAVELENGTH], "shape": [n, n],
                                                    "z": 0.0, "reference_direction": [alpha, 0.0]})
    img = run_plan(render.STAGE, {"hologram": node}, render.Params(
        focus_distance=0.1, aperture=1.6e-3, resolution=(48, 48), focal_length_px=2000.0)).arrays["image"][:][..., 0]
    assert np.unravel_index(np.argmax(img), img.shape) in {(23, 23), (23, 24), (24, 23), (24, 24)}
    assert img[20:28, 20:28].sum() > 0.8 * img.sum()


def test_camera_behind_the_hologram_plane_is_refused():
    with pytest.raises(CameraPlacementError, match="behind the hologram plane"):
        render.resolve_camera(point_hologram(n=64).attrs, render.Params(position=(0, 0, -0.01), aperture=1e-4,
                                                                         resolution=(8, 8), focal_length_px=100.0))


def test_camera_facing_away_is_refused():
    with pytest.raises(CameraPlacementError, match="away from the hologram"):
        render.resolve_camera(point_hologram(n=64).attrs, render.Params(position=(0, 0, 0.01), look_at=(0, 0, 1),
                                                                         aperture=1e-4, resolution=(8, 8),
                                                                         focal_length_px=100.0))


def test_aperture_larger_than_the_hologram_is_refused():
    with pytest.raises(ValueError, match="aperture: .* larger than the hologram"):
        render.resolve_camera(point_hologram(n=64).attrs, render.Params(aperture=1e-3, resolution=(8, 8),
                                                                         focal_length_px=100.0))


def test_field_of_view_beyond_the_hologram_band_is_refused():
    with pytest.raises(ValueError, match="focal_length_px"):
        render.resolve_camera(point_hologram(n=64).attrs, render.Params(aperture=1e-4, resolution=(64, 64),
                                                                         focal_length_px=100.0, focus_distance=0.1))


def test_view_coordinates_place_a_sensor_shifted_camera_on_the_grid(point_node):
    by_view = run_plan(render.STAGE, {"hologram": point_node}, render.Params(
        view=(1, 1.5), focus_distance=depth_of(2.0))).arrays["image"][:]
    by_position = run_plan(render.STAGE, {"hologram": point_node}, render.Params(
        position=(0.005, 0, 0), look_at=(0.005, 0, -1), sensor_shift=True,
        focus_distance=depth_of(2.0))).arrays["image"][:]
    assert np.array_equal(by_view, by_position)
    with pytest.raises(ValueError, match="view"):
        render.Params(view=(1.0,))
