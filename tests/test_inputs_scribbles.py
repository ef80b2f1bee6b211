"""patina.read_scribbles and read_mask: anti-aliased strokes, marked images, errors."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image, ImageDraw

from patina import InputError, Scribbles, image, read_mask, read_scribbles

RED, BLUE = (220, 30, 30), (30, 60, 230)


def _antialiased_layer(size=(120, 80)) -> np.ndarray:
    """Two thick strokes drawn 4x larger and downsampled: soft, blended edges."""
    w, h = size
    big = Image.new("RGBA", (w * 4, h * 4), (0, 0, 0, 0))
    draw = ImageDraw.Draw(big)
    draw.line([(20, 40), (400, 60)], fill=(*RED, 255), width=28)
    draw.line([(60, 100), (60, 300)], fill=(*BLUE, 255), width=28)  # crosses the red one
    small = big.resize(size, Image.Resampling.BOX)  # area averaging, as painting does
    return np.asarray(small, dtype=np.float32) / 255


def test_antialiased_strokes_give_two_labels_in_raster_order():
    layer = _antialiased_layer()
    copy = layer.copy()
    s = read_scribbles(layer)
    np.testing.assert_array_equal(layer, copy)  # the caller's array is untouched
    assert s.n_labels == 2
    np.testing.assert_allclose(s.colors[0], np.array(RED) / 255, atol=2 / 255)
    np.testing.assert_allclose(s.colors[1], np.array(BLUE) / 255, atol=2 / 255)
    # Soft edges (partial alpha) are never labelled; opaque pixels near the colours are.
    alpha = layer[..., 3]
    assert np.all(s.labels[alpha <= 0.5] == -1)
    core = alpha > 0.99
    assert np.mean(s.labels[core] >= 0) > 0.95
    # Where the strokes cross-blend, colours halfway between are dropped, not a third label.
    mixed = np.all(np.abs(layer[..., :3] - (np.array(RED) + BLUE) / 510) < 0.08, axis=2) & core
    assert np.all(s.labels[mixed] == -1)


def test_thin_strokes_still_labelled(tmp_path):
    layer = np.zeros((20, 20, 4), np.float32)
    layer[5, 2:18] = [0, 1, 0, 1]
    path = tmp_path / "s.png"
    image.save(path, layer)
    s = read_scribbles(path, like=np.zeros((20, 20, 3), np.float32))
    assert s.n_labels == 1 and int((s.labels == 0).sum()) == 16


def test_a_thin_stroke_keeps_its_label_beside_thick_ones():
    layer = np.zeros((30, 30, 4), np.float32)
    layer[2:12, 2:12] = [1, 0, 0, 1]      # thick red
    layer[20:22, 3:28] = [0, 0, 1, 1]     # 2 px blue line: no pixel has a full 3 x 3
    s = read_scribbles(layer)
    assert s.n_labels == 2
    np.testing.assert_allclose(s.colors[1], [0, 0, 1])
    assert int((s.labels == 1).sum()) == 2 * 25


def test_marked_image_against_grey(tmp_path):
    rng = np.random.default_rng(0)
    grey = rng.random((30, 40, 1), dtype=np.float32)
    marked = np.repeat(grey, 3, axis=2)
    marked[5:10, 5:30] = [1.0, 0.8, 0.0]
    marked[20:25, 5:30] = [0.0, 0.4, 1.0]
    s = read_scribbles(marked=marked, like=grey)
    assert s.n_labels == 2
    assert int((s.labels == 0).sum()) == 5 * 25 and int((s.labels == 1).sum()) == 5 * 25
    image.save(tmp_path / "g.png", grey)
    image.save(tmp_path / "m.png", marked)
    s2 = read_scribbles(marked=tmp_path / "m.png", like=tmp_path / "g.png")
    np.testing.assert_array_equal(s2.labels, s.labels)


def test_from_labels_renumbers_in_order_of_appearance():
    labels = np.full((3, 4), -1)
    labels[0, 2] = 7
    labels[1, 0] = 3
    s = Scribbles.from_labels(labels)
    assert s.labels[0, 2] == 0 and s.labels[1, 0] == 1 and s.n_labels == 2
    assert s.colors.shape == (2, 3)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"strokes": np.zeros((10, 10, 4), np.float32)}, "at least one stroke pixel"),
    ({"strokes": np.zeros((10, 10, 3), np.float32)}, "an RGBA layer"),
    ({}, "exactly one of strokes= and marked="),
    ({"marked": np.zeros((4, 4, 3), np.float32)}, "like: expected the unmarked original"),
])
def test_scribble_errors(kwargs, match):
    with pytest.raises(InputError, match=match):
        read_scribbles(**kwargs)


def test_scribbles_of_another_size_are_refused():
    layer = np.zeros((10, 12, 4), np.float32)
    layer[2:5, 2:5] = 1
    with pytest.raises(InputError, match="strokes: expected a layer of the image's size 13 x 10"):
        read_scribbles(layer, like=np.zeros((10, 13, 3), np.float32))


def test_nan_in_a_layer_is_refused():
    layer = np.zeros((10, 10, 4), np.float32)
    layer[0, 0, 0] = np.nan
    with pytest.raises(InputError, match="strokes: expected finite values"):
        read_scribbles(layer)


def test_masks(tmp_path):
    grey = np.linspace(0, 1, 20, dtype=np.float32).reshape(4, 5)
    np.testing.assert_allclose(read_mask(grey), grey)
    rgba = np.zeros((4, 5, 4), np.float32)
    rgba[..., :3] = 1
    rgba[1:3, 1:3, 3] = 1
    image.save(tmp_path / "m.png", rgba)
    mask = read_mask(tmp_path / "m.png", like=(4, 5))
    assert mask.sum() == pytest.approx(4) and mask[1, 1] == 1
    with pytest.raises(InputError, match="mask: expected a mask of the image's size 6 x 5"):
        read_mask(grey, like=np.zeros((6, 5, 3), np.float32))
    with pytest.raises(InputError, match="mask: expected an existing image file"):
        read_mask(tmp_path / "none.png")
    bad = grey.copy()
    bad[0, 0] = np.nan
    with pytest.raises(InputError, match="finite"):
        read_mask(bad)
