"""From deposit density to an RGBA stain layer and the composited photograph.

Two blends: ``"normal"`` ("over", the thesis model: the layer's colour
replaces the photo by alpha) and ``"multiply"`` (the realistic model:
grime darkens the wall, ``I (1 - alpha (1 - C))``, which is the colour
layer multiplied onto the photo at opacity alpha, in the image's own
(sRGB-encoded) values, so that the wall's texture shows through).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..image import luminance
from ..specs.stains import SPEC
from ..validate import CONVERSION_ERRORS, check_number, parse_color, split_alpha

__all__ = ["BLENDS", "DEFAULT_COLOR", "composite", "parse_color", "pick_color", "stain_layer"]

BLENDS = ("normal", "multiply")
DEFAULT_COLOR = SPEC["color"].default  # dirty-water brown
_PICK_RADIUS = 1  # colour picks average a 3 x 3 neighbourhood


def pick_color(image: np.ndarray, at: object, name: str = "color_at") -> np.ndarray:
    """The mean colour (3,) of ``image`` (H, W, C float32) in a 3 x 3 window around (x, y)."""
    try:
        x, y = (float(check_number(c, name)) for c in at)  # type: ignore[union-attr]
    except CONVERSION_ERRORS:
        raise InputError(name, "a point (x, y) in pixels", at) from None
    height, width = image.shape[:2]
    # The image covers [-0.5, W - 0.5] x [-0.5, H - 0.5] (pixel centres at integers): a
    # point anywhere on a pixel picks around that pixel.
    if not (-0.5 <= x <= width - 0.5 and -0.5 <= y <= height - 0.5):
        raise InputError(name, f"a point inside the {width} x {height} image", at)
    color, _ = split_alpha(image)
    ix, iy = min(max(round(x), 0), width - 1), min(max(round(y), 0), height - 1)
    patch = color[max(0, iy - _PICK_RADIUS):iy + _PICK_RADIUS + 1,
                  max(0, ix - _PICK_RADIUS):ix + _PICK_RADIUS + 1]
    mean = patch.reshape(-1, patch.shape[2]).mean(axis=0)
    return np.resize(mean, 3).astype(np.float32)  # grey -> (g, g, g)


def stain_layer(density: np.ndarray, color: np.ndarray) -> np.ndarray:
    """The stain as an H x W x 4 float32 RGBA layer: ``color`` with alpha 1 - exp(-density).

    Put over the untouched photograph with normal ("over") blending, it
    gives :func:`composite`'s result.
    """
    alpha = np.exp(-density)
    np.subtract(1.0, alpha, out=alpha)
    layer = np.empty((*density.shape, 4), np.float32)
    layer[:, :, :3] = color
    layer[:, :, 3] = alpha
    return layer


def composite(image: np.ndarray, layer: np.ndarray, *, blend: str = "normal",
              out: np.ndarray | None = None) -> np.ndarray:
    """``layer`` (H, W, 4) on ``image`` (H, W, C); an alpha channel passes.

    ``blend="normal"``: ``out = image * (1 - a) + colour * a``;
    ``blend="multiply"``: ``out = image * (1 - a (1 - colour))``, per colour
    channel. A grey image takes the luminance of the layer's colour, and the
    alpha channel of a 2- or 4-channel image is left as it is. Pixels where
    the layer's alpha is 0 keep their values exactly. ``out`` may be
    ``image`` itself to composite in place.
    """
    result = image.copy() if out is None else out
    color, _ = split_alpha(result)
    alpha = layer[:, :, 3]
    stain = [layer[:, :, c] for c in range(3)]
    if color.shape[2] == 1:
        stain = [luminance(layer[:, :, :3])]
    for channel, paint in zip(np.moveaxis(color, 2, 0), stain, strict=True):
        if blend == "multiply":
            channel *= 1.0 - alpha * (1.0 - paint)
        else:
            channel -= channel * alpha
            channel += paint * alpha
    return result
