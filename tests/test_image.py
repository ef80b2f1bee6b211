"""patina.image: round trips for every mode and bit depth, conversions, atomic saves."""

from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image

from patina import InputError, image


def _random(rng, shape):
    return rng.random(shape, dtype=np.float32)


@pytest.mark.parametrize("channels", [1, 3, 4])
@pytest.mark.parametrize(("suffix", "bits"), [(".png", 8), (".png", 16), (".tif", 8),
                                              (".tif", 16), (".tif", 32)])
def test_round_trip(tmp_path, rng, channels, suffix, bits):
    data = _random(rng, (17, 23, channels))
    path = tmp_path / f"img{suffix}"
    image.save(path, data, bits=bits)
    back = image.load(path)
    assert back.dtype == np.float32
    assert back.shape == data.shape
    step = {8: 1 / 255, 16: 1 / 65535, 32: 0.0}[bits]
    assert np.max(np.abs(back - data)) <= step / 2 + 1e-7


@pytest.mark.parametrize("bits", [8, 16])
def test_exact_integer_levels_survive(tmp_path, bits):
    top = 2**bits - 1
    levels = np.arange(top + 1, dtype=np.float64)[: 4096] / top
    data = np.resize(levels, (16, 256, 3)).astype(np.float32)
    image.save(tmp_path / "a.png", data, bits=bits)
    back = image.load(tmp_path / "a.png")
    np.testing.assert_array_equal(np.round(back * top), np.round(data * top))


def test_palette_png_with_transparency(tmp_path):
    pal = Image.new("P", (8, 4))
    pal.putpalette([255, 0, 0, 0, 255, 0, 0, 0, 255] + [0] * 759)
    pal.putdata([0, 1, 2, 1] * 8)
    pal.info["transparency"] = 2
    pal.save(tmp_path / "p.png", transparency=2)
    back = image.load(tmp_path / "p.png")
    assert back.shape == (4, 8, 4)
    np.testing.assert_array_equal(back[0, 0], [1, 0, 0, 1])
    np.testing.assert_array_equal(back[0, 1], [0, 1, 0, 1])
    assert back[0, 2, 3] == 0.0


def test_palette_png_without_transparency_is_rgb(tmp_path):
    pal = Image.new("P", (3, 2))
    pal.putpalette([10, 20, 30] * 256)
    pal.save(tmp_path / "p.png")
    back = image.load(tmp_path / "p.png")
    assert back.shape == (2, 3, 3)
    np.testing.assert_allclose(back[0, 0], np.array([10, 20, 30]) / 255, atol=1e-6)


def test_grey_alpha_png_becomes_rgba(tmp_path):
    la = Image.fromarray(np.dstack([np.full((3, 5), 100, np.uint8), np.full((3, 5), 7, np.uint8)]),
                         "LA")
    la.save(tmp_path / "la.png")
    back = image.load(tmp_path / "la.png")
    assert back.shape == (3, 5, 4)
    np.testing.assert_allclose(back[..., :3], 100 / 255, atol=1e-6)
    np.testing.assert_allclose(back[..., 3], 7 / 255, atol=1e-6)


def test_jpeg_exif_orientation_is_applied(tmp_path):
    # A 20 x 10 (W x H) image whose left half is black; EXIF 6 = rotate 90 degrees clockwise.
    pixels = np.full((10, 20, 3), 255, np.uint8)
    pixels[:, :10] = 0
    im = Image.fromarray(pixels)
    exif = im.getexif()
    exif[0x0112] = 6
    im.save(tmp_path / "r.jpg", exif=exif, quality=95)
    back = image.load(tmp_path / "r.jpg")
    assert back.shape == (20, 10, 3)
    # After turning clockwise, the black left half is at the top.
    assert back[:8].mean() < 0.1 and back[12:].mean() > 0.9


def test_grey_jpeg_and_bmp(tmp_path, rng):
    grey = (rng.random((9, 11)) * 255).astype(np.uint8)
    Image.fromarray(grey).save(tmp_path / "g.jpg", quality=100)
    Image.fromarray(grey).save(tmp_path / "g.bmp")
    assert image.load(tmp_path / "g.jpg").shape == (9, 11, 1)
    bmp = image.load(tmp_path / "g.bmp")
    np.testing.assert_allclose(bmp[..., 0], grey / 255, atol=1e-6)


def test_save_is_atomic_and_leaves_no_temporary(tmp_path, rng):
    path = tmp_path / "out.png"
    image.save(path, _random(rng, (4, 4, 3)))
    assert sorted(os.listdir(tmp_path)) == ["out.png"]


def test_save_refuses_to_overwrite_an_input(tmp_path, rng):
    src = tmp_path / "in.png"
    image.save(src, _random(rng, (4, 4, 3)))
    before = src.read_bytes()
    with pytest.raises(InputError, match="refusing to overwrite an input"):
        image.save(src, np.zeros((4, 4, 3), np.float32), inputs=[src])
    assert src.read_bytes() == before
    image.save(src, np.zeros((4, 4, 3), np.float32), inputs=[src], overwrite_input=True)
    assert image.load(src).max() == 0


def test_save_rejects_bad_input_and_writes_nothing(tmp_path):
    bad = np.zeros((4, 4, 3), np.float32)
    bad[1, 1, 1] = np.nan
    with pytest.raises(InputError, match="image: expected finite values"):
        image.save(tmp_path / "x.png", bad)
    with pytest.raises(InputError, match="bits: expected one of 8, 16"):
        image.save(tmp_path / "x.png", np.zeros((2, 2)), bits=32)
    with pytest.raises(InputError, match=r"path: expected a \.png, \.tif"):
        image.save(tmp_path / "x.jpg", np.zeros((2, 2)))
    with pytest.raises(InputError, match=r"values in \[0, 1\]"):
        image.save(tmp_path / "x.png", np.full((2, 2), 2.0, np.float32))
    assert os.listdir(tmp_path) == []


def test_load_errors(tmp_path):
    with pytest.raises(InputError, match="path: expected an existing image file"):
        image.load(tmp_path / "missing.png")
    (tmp_path / "junk.png").write_bytes(b"not an image")
    with pytest.raises(InputError, match="path: expected a readable image file"):
        image.load(tmp_path / "junk.png")
    (tmp_path / "a.gif").write_bytes(b"GIF89a")
    with pytest.raises(InputError, match="PNG, JPEG, TIFF or BMP"):
        image.load(tmp_path / "a.gif")


def test_integer_arrays_are_scaled_and_caller_array_untouched(tmp_path):
    data = np.array([[0, 128, 255]], np.uint8)
    copy = data.copy()
    image.save(tmp_path / "i.png", data)
    np.testing.assert_array_equal(data, copy)
    np.testing.assert_allclose(image.load(tmp_path / "i.png")[0, :, 0], [0, 128 / 255, 1])


def test_luminance_weights(rng):
    assert image.luminance(np.ones((2, 2, 3), np.float32)) == pytest.approx(1.0)
    red = np.zeros((1, 1, 3), np.float32)
    red[..., 0] = 1
    assert image.luminance(red)[0, 0] == pytest.approx(0.2126, abs=1e-6)
    rgba = np.dstack([_random(rng, (3, 3, 3)), np.zeros((3, 3, 1), np.float32)])
    np.testing.assert_allclose(image.luminance(rgba), image.luminance(rgba[..., :3]), rtol=1e-6)


def test_srgb_linear_round_trip_and_alpha_untouched(rng):
    rgba = _random(rng, (8, 8, 4))
    linear = image.srgb_to_linear(rgba)
    np.testing.assert_array_equal(linear[..., 3], rgba[..., 3])
    # Known value: sRGB 0.5 is 0.21404 linear.
    assert image.srgb_to_linear(np.full((1, 1, 3), 0.5, np.float32))[0, 0, 0] == pytest.approx(
        0.214041, abs=1e-5)
    np.testing.assert_allclose(image.linear_to_srgb(linear), rgba, atol=2e-6)


def test_lab_round_trip(rng):
    rgb = _random(rng, (10, 10, 3))
    lab = image.rgb_to_lab(rgb)
    assert lab[..., 0].min() >= 0 and lab[..., 0].max() <= 100
    np.testing.assert_allclose(image.lab_to_rgb(lab), rgb, atol=1e-4)
    white = image.rgb_to_lab(np.ones((1, 1, 3), np.float32))[0, 0]
    np.testing.assert_allclose(white, [100, 0, 0], atol=1e-2)
    with pytest.raises(InputError, match="lab: expected a finite H x W x 3"):
        image.lab_to_rgb(np.zeros((2, 2)))
