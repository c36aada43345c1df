"""Images read as the camera wrote them (issue 33): wide samples by their format's range, never by the image's own
maximum; float and signed samples by the documented rule, with a warning naming the file."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from landmarks.data.imageio import SampleFormatWarning, read_rgb, to_uint8
from landmarks.data.rectify_dataset import sample_format_warnings


def test_sixteen_bit_samples_are_divided_by_257_whatever_the_brightest_pixel(tmp_path):
    rng = np.random.default_rng(0)
    eight = rng.integers(0, 200, (24, 32, 3), dtype=np.uint8)  # dim: at most 199 of 255
    sixteen = eight.astype(np.uint16) * 257
    sixteen[0, 0] = 65535  # one hot pixel
    cv2.imwrite(str(tmp_path / "a.png"), sixteen)
    img = read_rgb(tmp_path / "a.png")
    want = eight[:, :, ::-1].copy()
    want[0, 0] = 255
    assert img.dtype == np.uint8 and np.array_equal(img, want)  # the rest exactly as the 8-bit source
    assert np.array_equal(to_uint8(np.array([0, 128, 129, 257, 385, 386, 65535], np.uint16)),
                          [0, 0, 1, 1, 1, 2, 255])  # round(v / 257)


def test_float_and_signed_samples_follow_the_rule_and_warn_naming_the_file(tmp_path):
    values = np.array([[-0.5, 0.0, 0.5, 1.0, 2.0, np.nan]], np.float32)
    with pytest.warns(SampleFormatWarning, match=r"^x\.exr: float32 samples, read as intensities in \[0, 1\]"):
        assert np.array_equal(to_uint8(values, "x.exr"), [[0, 0, 128, 255, 255, 0]])
    signed = np.array([[-7, 0, 16384, 32767]], np.int16)
    with pytest.warns(SampleFormatWarning, match=r"^y\.tif: signed int16 samples, negatives clipped to 0"):
        assert np.array_equal(to_uint8(signed, "y.tif"), [[0, 0, 128, 255]])
    cv2.imwrite(str(tmp_path / "f.tif"), np.full((4, 4, 3), 0.25, np.float32))
    with pytest.warns(SampleFormatWarning, match="f.tif"):
        assert (read_rgb(tmp_path / "f.tif") == 64).all()


def test_the_warnings_are_one_line_per_rule_naming_the_files():
    notes = [f"d/{i}.tif: signed int16 samples, x" for i in range(7)] + ["e/0.exr: float32 samples, y"]
    assert sample_format_warnings(notes) == [
        "7 image(s) with signed int16 samples, x: d/0.tif, d/1.tif, d/2.tif, d/3.tif, d/4.tif, ... (7 in all)",
        "1 image(s) with float32 samples, y: e/0.exr"]
