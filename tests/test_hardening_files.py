"""Hostile files: pixel limits before decoding, content against extension, memory budgets."""

from __future__ import annotations

import io
import os
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest
from PIL import Image

import patina
from patina import InputError, image, validate


@pytest.fixture
def small_limit(monkeypatch):
    """A 100-pixel limit, so small files stand for bombs."""
    monkeypatch.setattr(validate, "MAX_PIXELS", 100)


def _file(tmp_path, name: str, pil_format: str, size=(20, 10), mode="RGB", **kwargs):
    path = tmp_path / name
    Image.new(mode, size, 128 if mode in ("L", "1") else (10, 200, 30)).save(
        path, format=pil_format, **kwargs)
    return path


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def test_one_bit_png_bomb_is_refused_from_its_header(tmp_path, monkeypatch):
    # A valid 30000 x 30000 1-bit PNG: ~110 kB on disk, 900 megapixels (10.8 GB as float
    # RGB) decoded. Written chunk by chunk: Pillow takes seconds to make it.
    row = b"\x00" * (1 + 30000 // 8)
    packer = zlib.compressobj(9)
    idat = b"".join(packer.compress(row * 1000) for _ in range(30)) + packer.flush()
    path = tmp_path / "bomb.png"
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", 30000, 30000,
                                                                      1, 0, 0, 0, 0))
                     + _chunk(b"IDAT", idat) + _chunk(b"IEND", b""))
    assert path.stat().st_size < 200_000
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", None)
    with Image.open(path) as im:  # Pillow agrees it is a 1-bit 30000 x 30000 image
        assert (im.mode, im.size) == ("1", (30000, 30000))
    with pytest.raises(InputError, match=r"30000 x 30000 = 900,000,000 pixels.*before decoding"):
        image.load(path)


@pytest.mark.parametrize(("name", "pil_format", "kwargs"), [
    ("a.png", "PNG", {}), ("a.jpg", "JPEG", {}), ("a.tif", "TIFF", {}),
    ("a.tif", "TIFF", {"compression": "tiff_deflate"}), ("a.bmp", "BMP", {}),
])
def test_every_loader_checks_the_limit(tmp_path, small_limit, name, pil_format, kwargs):
    path = _file(tmp_path, name, pil_format, **kwargs)
    with pytest.raises(InputError, match=r"20 x 10 = 200 pixels.*at most 100|at most 100.*200"):
        image.load(path)
    validate.MAX_PIXELS = 200
    assert image.load(path).shape[:2] == (10, 20)


def test_big_endian_tiff_and_float_tiff_sizes_are_read(tmp_path, small_limit):
    data = np.zeros((10, 20, 3), np.float32)
    validate.MAX_PIXELS = 10**6
    image.save(tmp_path / "f.tif", data, bits=32)
    Image.new("L", (20, 10)).save(tmp_path / "be.tif", tiffinfo={}, format="TIFF")
    validate.MAX_PIXELS = 199
    for name in ("f.tif", "be.tif"):
        with pytest.raises(InputError, match="20 x 10 = 200 pixels"):
            image.load(tmp_path / name)


def test_pillow_guard_is_replaced_by_ours_and_restored(tmp_path, monkeypatch):
    path = _file(tmp_path, "a.jpg", "JPEG", size=(40, 40))
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 100)  # Pillow would fail at 2 x 100 pixels
    assert image.load(path).shape == (40, 40, 3)
    assert Image.MAX_IMAGE_PIXELS == 100


def test_limit_from_the_environment(tmp_path):
    path = _file(tmp_path, "a.png", "PNG")
    code = ("import sys, patina; from patina import image\n"
            "try: image.load(sys.argv[1])\n"
            "except patina.InputError as e: print(e)\n"
            "else: print('loaded')\n")
    for value, expected in (("199", "at most 199 pixels"), ("200", "loaded"),
                            ("lots", "PATINA_MAX_PIXELS: expected a positive whole number")):
        env = {**os.environ, "PATINA_MAX_PIXELS": value}
        out = subprocess.run([sys.executable, "-c", code, str(path)], env=env, text=True,
                             capture_output=True, check=True).stdout
        assert expected in out, (value, out)


def test_arrays_over_the_limit_are_refused_without_a_copy(small_limit):
    # A zero-stride view: 400 megapixels that take no memory; converting it would take 4.8 GB.
    validate.MAX_PIXELS = 200_000_000
    big = np.broadcast_to(np.zeros((1, 1, 3), np.float32), (20000, 20000, 3))
    with pytest.raises(InputError, match="20000 x 20000 = 400,000,000 pixels"):
        validate.as_image(big)
    with pytest.raises(InputError, match="image: expected an image of at most 200,000,000"):
        patina.water_stains(big, [np.array([[1.0, 1.0], [100.0, 1.0]])])


def test_working_set_is_refused_up_front(monkeypatch):
    monkeypatch.setattr(validate, "available_memory", lambda: 50_000_000)
    wall = np.zeros((1000, 1000, 3), np.float32)  # stains need ~64 B/pixel: 64 MB > 50 MB
    with pytest.raises(InputError, match=r"working set fits in memory.*GiB available"):
        patina.water_stains(wall, [np.array([[1.0, 1.0], [900.0, 1.0]])])
    small = np.zeros((100, 100, 3), np.float32)
    assert patina.water_stains(small, [np.array([[1.0, 1.0], [90.0, 1.0]])]).steps > 0
    layer = np.zeros((200, 200, 4), np.float32)
    layer[5:20, 5:20] = [1, 0, 0, 1]
    layer[150:170, 150:170] = [0, 0, 1, 1]
    strokes = patina.read_scribbles(layer)
    with pytest.raises(InputError, match="working set fits in memory"):  # ~2 kB/pixel: 80 MB
        patina.segment(np.zeros((200, 200, 3), np.float32), strokes)
    photo = np.zeros((500, 500, 3), np.float32)  # weathering, reflection: ~0.2 kB/pixel: 56 MB
    with pytest.raises(InputError, match="image: expected an image whose working set fits"):
        patina.WeatheringSession(photo, np.ones((500, 500), np.float32), (10, 10), (400, 400))
    with pytest.raises(InputError, match="image: expected an image whose working set fits"):
        patina.reflection_matte(photo, np.ones((500, 500), bool),
                                np.zeros((500, 500, 4), np.float32))


def test_decoding_is_refused_when_it_cannot_fit(tmp_path, monkeypatch):
    path = _file(tmp_path, "a.png", "PNG", size=(100, 100))
    monkeypatch.setattr(validate, "available_memory", lambda: 100_000)  # decoding needs 240 kB
    with pytest.raises(InputError, match=r"path: expected an image whose working set fits"):
        image.load(path)
    monkeypatch.setattr(validate, "available_memory", lambda: 300_000)
    assert image.load(path).shape == (100, 100, 3)


def test_available_memory_is_a_plausible_number():
    available = validate.available_memory()
    assert available is None or 0 < available < 2**50


def test_content_decides_the_format(tmp_path):
    gif = tmp_path / "really_a_gif.png"
    Image.new("RGB", (4, 4)).save(gif, format="GIF")
    with pytest.raises(InputError, match=r"PNG, JPEG, TIFF or BMP image.*its content is GIF"):
        image.load(gif)
    webp = tmp_path / "w.png"
    Image.new("RGB", (4, 4)).save(webp, format="WEBP")
    with pytest.raises(InputError, match="its content is WebP"):
        image.load(webp)
    data = np.random.default_rng(1).random((6, 5, 3)).astype(np.float32)
    image.save(tmp_path / "true.png", data)
    (tmp_path / "png_named.jpg").write_bytes((tmp_path / "true.png").read_bytes())
    np.testing.assert_array_equal(image.load(tmp_path / "png_named.jpg"),
                                  image.load(tmp_path / "true.png"))
    buffer = io.BytesIO()
    Image.new("RGB", (7, 3), (255, 0, 0)).save(buffer, format="JPEG")
    (tmp_path / "jpeg_named.png").write_bytes(buffer.getvalue())
    assert image.load(tmp_path / "jpeg_named.png").shape == (3, 7, 3)


def test_truncated_and_folder_inputs_are_one_clear_error(tmp_path):
    whole = _file(tmp_path, "a.png", "PNG", size=(64, 64))
    (tmp_path / "cut.png").write_bytes(whole.read_bytes()[:60])
    with pytest.raises(InputError, match="path: expected a readable PNG file"):
        image.load(tmp_path / "cut.png")
    (tmp_path / "head.png").write_bytes(whole.read_bytes()[:20])
    with pytest.raises(InputError, match="no image size in it"):
        image.load(tmp_path / "head.png")
    with pytest.raises(InputError, match=r"path: expected an image file.*it is a directory"):
        image.load(tmp_path)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"alpha_threshold": "x"}, "alpha_threshold: expected a number"),
    ({"alpha_threshold": 1.0}, r"alpha_threshold: expected a number in \[0, 1\)"),
    ({"tolerance": None}, "tolerance: expected a number"),
    ({"tolerance": np.zeros(3)}, "tolerance: expected a number"),
])
def test_read_scribbles_options_are_input_errors(kwargs, match):
    layer = np.zeros((8, 8, 4), np.float32)
    layer[2:5, 2:5] = [1, 0, 0, 1]
    with pytest.raises(InputError, match=match):
        patina.read_scribbles(layer, **kwargs)


def test_propagation_options_are_input_errors():
    img = np.random.default_rng(0).random((24, 32, 3)).astype(np.float32)
    layer = np.zeros((24, 32, 4), np.float32)
    layer[2:6, 2:10] = [1, 0, 0, 1]
    layer[15:20, 20:30] = [0, 0, 1, 1]
    strokes = patina.read_scribbles(layer)
    import torch

    if not torch.cuda.is_available():
        with pytest.raises(InputError, match=r"device: .*sees no CUDA GPU.*'cuda'"):
            patina.segment(img, strokes, device="cuda")
    for kwargs, match in (({"device": 3}, "device: expected"),
                          ({"device": "tpu"}, "device: expected"),
                          ({"smoothing": "no"}, "smoothing: expected a SmoothingOptions"),
                          ({"method": ["ip"]}, "method: expected one of"),
                          ({"keep": 1}, "keep: expected a sequence of labels"),
                          ({"keep": [5]}, r"keep: expected an integer in \[0, 1\]")):
        with pytest.raises(InputError, match=match):
            patina.recolor(img, strokes, **kwargs)
    with pytest.raises(InputError, match="refine: expected True or False"):
        patina.FusionOptions(refine="no")
    floats = patina.Scribbles(strokes.labels.astype(np.float64), strokes.colors)
    with pytest.raises(InputError, match="scribbles: expected integer labels"):
        patina.segment(img, floats)
    with pytest.raises(InputError, match="colors: expected a K x 3 array"):
        patina.Scribbles.from_labels(np.zeros((3, 3), int), "red")
    with pytest.raises(InputError, match="bits: expected one of 8, 16"):
        image.encode(img, ".png", bits=np.zeros(3))


_WRONG = ["x", None, [1, 2], [[1, 2], [3]], float("nan"), -1, 1e308, 10**400, True, {},
          np.zeros(3), np.zeros((2, 2, 2, 2)), object()]
_IMG = np.random.default_rng(0).random((24, 32, 3)).astype(np.float32)
_LINE = [np.array([[2.0, 2.0], [30.0, 2.0]])]
_PUBLIC = {
    "image.lab_to_rgb": lambda v: image.lab_to_rgb(v),
    "image.rgb_to_lab": lambda v: image.rgb_to_lab(v),
    "image.luminance": lambda v: image.luminance(v),
    "image.save bits": lambda v: image.encode(_IMG, ".png", bits=v),
    "image.save overwrite_input": lambda v: 1 / 0 if v is True else image.save(
        "never.png", _IMG, overwrite_input=v),
    "validate.as_image channels": lambda v: validate.as_image(_IMG, channels=v),
    "validate.as_image min_size": lambda v: validate.as_image(_IMG, min_size=v),
    "validate.as_mask shape": lambda v: validate.as_mask(np.zeros((3, 3)), shape=v),
    "validate.parse_color": lambda v: validate.parse_color(v),
    "validate.check_seed": lambda v: validate.check_seed(v) if v is not None else 1 / 0,
    "read_mask like": lambda v: patina.read_mask(np.zeros((24, 32)), like=v),
    "clip_polyline": lambda v: patina.inputs.clip_polyline(v, (0, 0, 1, 1)),
    "clip_polyline box": lambda v: patina.inputs.clip_polyline(_LINE[0], v),
    "water_stains mesh": lambda v: patina.water_stains(_IMG, _LINE, mesh=v),
    "water_stains color": lambda v: patina.water_stains(_IMG, _LINE, color=v),
    "water_stains color_at": lambda v: patina.water_stains(_IMG, _LINE, color_at=v),
    "water_stains terminals": lambda v: patina.water_stains(_IMG, _LINE, v),
    "read_paths": lambda v: patina.read_paths(v),
    "Scribbles.from_labels colors": lambda v: patina.Scribbles.from_labels(
        np.zeros((3, 3), int), v),
}


@pytest.mark.parametrize("name", sorted(_PUBLIC))
def test_wrong_public_arguments_are_input_errors(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for value in _WRONG:
        try:
            _PUBLIC[name](value)
        except InputError:
            pass
        except ZeroDivisionError:  # a valid value (seed None draws a seed): not a wrong one
            pass
        except Exception as err:  # the point: nothing else may escape
            pytest.fail(f"{name}({value!r:.40}) raised {type(err).__name__}: {err}")
    assert os.listdir(tmp_path) == []
