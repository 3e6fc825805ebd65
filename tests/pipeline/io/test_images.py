"""Image loading: raw RGB decoding, conversions with a warning, bad files."""

import numpy as np
import pytest

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.images import (
    ImageConversionWarning,
    RawLayout,
    decode_raw_rgb,
    load_image,
    load_raw_rgb,
    natural_key,
)


def test_raw_planar_and_interleaved_decode_to_the_same_pixels():
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (4, 5, 3), dtype=np.uint8)
    planar = img.transpose(2, 0, 1).tobytes()
    interleaved = img.tobytes()
    np.testing.assert_array_equal(decode_raw_rgb(planar, RawLayout(5, 4, planar=True)), img)
    np.testing.assert_array_equal(decode_raw_rgb(interleaved, RawLayout(5, 4, planar=False)), img)
    # planar means all red first: byte 0 is the red of pixel (0,0), byte 20 its green
    assert planar[0] == img[0, 0, 0] and planar[20] == img[0, 0, 1]


def test_visible_human_frame_size_and_wrong_size(tmp_path):
    layout = RawLayout.parse("2048x1216")
    assert layout.nbytes == 7_471_104 and layout.planar
    assert not RawLayout.parse("10x20:interleaved").planar
    with pytest.raises(MuscleBenchError, match="WIDTHxHEIGHT"):
        RawLayout.parse("2048 by 1216")
    path = tmp_path / "a.raw"
    path.write_bytes(b"\0" * 100)
    with pytest.raises(FormatError, match=r"a\.raw: expected 60 bytes .* got 100"):
        load_raw_rgb(path, RawLayout(5, 4))


@pytest.mark.parametrize(
    "array, note",
    [
        (np.full((4, 4), 128, np.uint8), "grey to RGB"),
        (np.full((4, 4, 3), 65535, np.uint16), "16-bit"),
        (np.full((4, 4, 4), 200, np.uint8), "RGBA"),
    ],
)
def test_grey_16bit_and_rgba_are_converted_with_a_warning(tmp_path, array, note):
    import cv2

    path = tmp_path / "x.png"
    cv2.imwrite(str(path), array)
    with pytest.warns(ImageConversionWarning, match=note):
        img = load_image(path)
    assert img.shape == (4, 4, 3) and img.dtype == np.uint8
    assert img.max() in (128, 200, 255)


def test_png_tiff_jpeg_keep_channel_order(tmp_path):
    import cv2

    img = np.zeros((8, 8, 3), np.uint8)
    img[..., 0] = 200  # red
    for suffix in (".png", ".tif", ".jpg"):
        path = tmp_path / f"red{suffix}"
        cv2.imwrite(str(path), img[:, :, ::-1])
        loaded = load_image(path)
        assert loaded[4, 4, 0] > 180 and loaded[4, 4, 2] < 20, suffix


def test_broken_image_names_the_file(tmp_path):
    path = tmp_path / "broken.png"
    path.write_bytes(b"\x89PNG not really")
    with pytest.raises(FormatError, match=r"broken\.png: expected a PNG, TIFF or JPEG"):
        load_image(path)
    with pytest.raises(FormatError, match="no such image file"):
        load_image(tmp_path / "missing.png")


def test_natural_order():
    names = ["s10.png", "s2.png", "s1.png"]
    assert sorted(names, key=natural_key) == ["s1.png", "s2.png", "s10.png"]
