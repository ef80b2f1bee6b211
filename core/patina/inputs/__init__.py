"""The user's controls: control lines from SVG paths or text, scribbles, masks.

- A polyline is a float64 N x 2 array of (x, y) pixel coordinates; a closed
  one repeats its first point at the end (:mod:`.polyline`, :mod:`.svg`).
- :func:`read_paths` gives ``{role: [polyline, ...]}`` from SVG, the role being
  the path's ``inkscape:label`` (else its ``id``) up to its first ``-`` or digit.
- :class:`Scribbles` is an int32 H x W label map (-1 where there is no
  stroke) with the RGB colour of each label, labels numbered in the order
  their colour first appears in raster order (:mod:`.scribbles`).
- :func:`read_mask` gives a float32 H x W mask in [0, 1] (:mod:`.masks`).
- :mod:`._source`: an input given as a file path or as an array.
"""

from .masks import read_mask
from .polyline import clip_polyline, parse_polyline
from .scribbles import Scribbles, read_scribbles
from .svg import read_paths

__all__ = [
    "Scribbles",
    "clip_polyline",
    "parse_polyline",
    "read_mask",
    "read_paths",
    "read_scribbles",
]
