"""The minimal DNG writer, read back by rawpy (LibRaw)."""

import numpy as np
import pytest
import rawpy

from stages.acquire.dng import write_dng


@pytest.mark.parametrize("cfa, pattern", [("RGGB", [[0, 1], [3, 2]]), ("BGGR", [[2, 3], [1, 0]]),
                                          ("GRBG", [[1, 0], [2, 3]]), ("GBRG", [[3, 2], [0, 1]])])
def test_mosaic_and_metadata_round_trip_through_rawpy(tmp_path, cfa, pattern):
    rng = np.random.default_rng(1)
    bayer = rng.integers(64, 4000, (24, 34)).astype(np.uint16)
    path = write_dng(tmp_path / "f.dng", bayer, cfa=cfa, black_level=64, white_level=4095,
                     as_shot_neutral=(0.5, 1.0, 0.8))
    with rawpy.imread(str(path)) as raw:
        np.testing.assert_array_equal(raw.raw_image_visible, bayer)
        # LibRaw numbers the second green 3; colour_desc is "RGBG".
        np.testing.assert_array_equal(raw.raw_pattern, pattern)
        assert raw.color_desc == b"RGBG"
        assert list(raw.black_level_per_channel) == [64] * 4 and raw.white_level == 4095
        np.testing.assert_allclose(raw.camera_whitebalance[:3], [2.0, 1.0, 1.25], rtol=1e-6)


def test_flat_colour_demosaics_to_itself(tmp_path):
    # A constant linear colour, white-balanced with the camera multipliers, comes back exactly
    # (to 16-bit rounding) through LibRaw's linear demosaic with gamma 1 and no auto-brightening.
    neutral = np.array([0.5, 1.0, 0.8])
    raw_rgb = 0.6 * neutral
    b = np.empty((24, 32))
    b[0::2, 0::2], b[0::2, 1::2], b[1::2, 0::2], b[1::2, 1::2] = raw_rgb[0], raw_rgb[1], raw_rgb[1], raw_rgb[2]
    write_dng(tmp_path / "w.dng", np.rint(100 + 60000 * b).astype(np.uint16), black_level=100, white_level=60100,
              as_shot_neutral=neutral)
    with rawpy.imread(str(tmp_path / "w.dng")) as raw:
        out = raw.postprocess(demosaic_algorithm=rawpy.DemosaicAlgorithm.LINEAR, use_camera_wb=True,
                              output_color=rawpy.ColorSpace.raw, gamma=(1, 1), no_auto_bright=True,
                              output_bps=16, user_flip=0, adjust_maximum_thr=0.0)
    np.testing.assert_allclose(out / 65535.0, 0.6, atol=2e-5)


@pytest.mark.parametrize("kw, match", [
    ({"bayer": np.zeros((24, 32), np.float32)}, "uint16"), ({"bayer": np.zeros((23, 32), np.uint16)}, "even"),
    ({"bayer": np.zeros((8, 8), np.uint16)}, "LibRaw"), ({"cfa": "RGBG"}, "cfa"),
    ({"black_level": 70000}, "black_level"), ({"as_shot_neutral": (1, 0, 1)}, "as_shot_neutral"),
    ({"color_matrix": np.eye(2)}, "color_matrix"),
])
def test_bad_input_is_refused(tmp_path, kw, match):
    args = {"bayer": np.zeros((24, 32), np.uint16), **kw}
    with pytest.raises(ValueError, match=match):
        write_dng(tmp_path / "x.dng", **args)
    assert not list(tmp_path.iterdir())
