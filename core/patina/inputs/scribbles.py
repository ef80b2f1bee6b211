"""Scribbles: user strokes as a label map with a colour per label.

From an RGBA stroke layer (colour on transparency) or from a Levin-style
marked image (the original with strokes painted over it).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import InputError
from ..image import to_rgb
from ..validate import CONVERSION_ERRORS, check_number
from ._source import as_array

__all__ = ["Scribbles", "read_scribbles"]


@dataclass(frozen=True)
class Scribbles:
    """User strokes: a label map and the colour of each label.

    Attributes
    ----------
    labels : (H, W) ndarray of int32
        Label of each stroke pixel, ``-1`` where there is no stroke.
    colors : (K, 3) ndarray of float32
        RGB colour in [0, 1] of each label, in order of first appearance.
    """

    labels: np.ndarray
    colors: np.ndarray

    @property
    def n_labels(self) -> int:
        """Number of labels K."""
        return len(self.colors)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the label map."""
        return self.labels.shape

    def mask(self, label: int) -> np.ndarray:
        """Boolean H x W mask of one label's stroke pixels."""
        return self.labels == label

    @classmethod
    def from_labels(cls, labels: np.ndarray, colors: np.ndarray | None = None) -> Scribbles:
        """Scribbles from an integer label map (-1 = none) and optional K x 3 colours.

        Labels are renumbered 0..K-1 in their order of first appearance; without
        colours, distinct ones are chosen.
        """
        array = np.asarray(labels)
        if array.ndim != 2 or not np.issubdtype(array.dtype, np.integer):
            raise InputError("labels", "an H x W integer label map (-1 = no stroke)", labels)
        flat = array.ravel()
        present = flat[flat >= 0]
        if present.size == 0:
            raise InputError("labels", "at least one stroke pixel (label >= 0)", labels,
                             "the label map is empty")
        _, first = np.unique(present, return_index=True)
        order = present[np.sort(first)]
        lut = {int(v): i for i, v in enumerate(order)}
        out = np.full(array.shape, -1, dtype=np.int32)
        for old, new in lut.items():
            out[array == old] = new
        if colors is None:
            palette = _default_palette(len(order))
        else:
            try:
                palette = np.asarray(colors, dtype=np.float64)
            except CONVERSION_ERRORS:
                raise InputError("colors", "a K x 3 array of RGB colours in [0, 1]",
                                 colors) from None
            if palette.ndim != 2 or not np.all(np.isfinite(palette)) or (palette.size and (
                    palette.min() < 0 or palette.max() > 1)):
                raise InputError("colors", "a K x 3 array of RGB colours in [0, 1]", colors)
            palette = palette.astype(np.float32)
            if palette.ndim != 2 or palette.shape[1] != 3 or len(palette) <= int(order.max()):
                raise InputError("colors", "a K x 3 array with a row for every label", colors)
            palette = palette[order.astype(int)]
        return cls(out, np.ascontiguousarray(palette, dtype=np.float32))


def _default_palette(n: int) -> np.ndarray:
    """Distinct, saturated colours (golden-angle hues)."""
    from skimage.color import hsv2rgb

    hues = (np.arange(n) * 0.618033988749895) % 1.0
    hsv = np.stack([hues, np.full(n, 0.85), np.full(n, 0.95)], axis=1)[None]
    return hsv2rgb(hsv)[0].astype(np.float32)


def _cluster_strokes(
    colors: np.ndarray, stroke: np.ndarray, tolerance: float, name: str
) -> Scribbles:
    """Label stroke pixels by colour, dropping pixels whose colour is a blend.

    Label colours are taken from stroke pixels inside a stroke (all 3 x 3
    neighbours also stroke pixels of the same quantised colour), so the mixed
    colours of anti-aliased edges never become labels (a stroke too thin to
    have such pixels offers all of its own); every stroke pixel
    within ``tolerance`` (max channel difference) of a label colour takes
    the nearest one, the rest are dropped.
    """
    h, w = stroke.shape
    if not stroke.any():
        raise InputError(name, "at least one stroke pixel", "an empty stroke layer")
    quant = np.round(colors * 255).astype(np.int32)
    key = (quant[..., 0] << 16) | (quant[..., 1] << 8) | quant[..., 2]
    key = np.where(stroke, key, -1)
    padded = np.pad(key, 1, constant_values=-1)
    core = stroke.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            core &= padded[1 + dy: 1 + dy + h, 1 + dx: 1 + dx + w] == key
    # A stroke thinner than 3 px has no such pixel: all its pixels are candidates.
    _, strokes = cv2.connectedComponents(stroke.astype(np.uint8), connectivity=8)
    with_core = np.unique(strokes[core])
    core |= stroke & ~np.isin(strokes, with_core)
    flat_keys = key[core]
    flat_index = np.flatnonzero(core.ravel())
    uniq, first = np.unique(flat_keys, return_index=True)
    order = np.argsort(flat_index[first], kind="stable")
    candidates = np.stack([(uniq >> 16) & 255, (uniq >> 8) & 255, uniq & 255], 1)[order] / 255.0
    counts = np.bincount(np.searchsorted(uniq, flat_keys), minlength=len(uniq))[order]
    # Group colours, most frequent first, so the dominant colour of a stroke is its label
    # colour; a colour joins the first group whose colour it is within tolerance of.
    centers: list[np.ndarray] = []
    first_seen: list[int] = []
    for i in np.argsort(-counts, kind="stable"):
        for g, center in enumerate(centers):
            if np.max(np.abs(center - candidates[i])) <= tolerance:
                first_seen[g] = min(first_seen[g], int(i))
                break
        else:
            centers.append(candidates[i])
            first_seen.append(int(i))
    # Labels are numbered by the first appearance of any of their colours.
    centers = [centers[g] for g in np.argsort(first_seen, kind="stable")]
    palette = np.array(centers, dtype=np.float32)
    pixels = colors[stroke]
    dist = np.max(np.abs(pixels[:, None, :] - palette[None, :, :]), axis=2)
    nearest = np.argmin(dist, axis=1)
    ok = dist[np.arange(len(pixels)), nearest] <= tolerance
    labels = np.full((h, w), -1, dtype=np.int32)
    labels[stroke] = np.where(ok, nearest, -1)
    # Drop labels whose pixels all fell out, keeping order.
    return Scribbles.from_labels(labels, palette)


def read_scribbles(
    strokes: object = None,
    *,
    like: object = None,
    marked: object = None,
    alpha_threshold: float = 0.5,
    tolerance: float = 0.1,
) -> Scribbles:
    """Scribbles from an RGBA stroke layer or from a Levin-style marked image.

    Parameters
    ----------
    strokes : path or (H, W, 4) array_like, optional
        Colour strokes on transparency. Pixels with alpha above
        ``alpha_threshold`` are stroke pixels.
    like : path or array_like, optional
        The image the strokes belong to: its size is checked. With ``marked``
        it is required: the grey (or colour) original without strokes.
    marked : path or array_like, optional
        The original with colour strokes painted over it (Levin et al. 2004);
        stroke pixels are where it differs from ``like`` by more than 1/255·3
        in any channel. Give either ``strokes`` or ``marked``.
    alpha_threshold : float
        Alpha above which a pixel of ``strokes`` is a stroke pixel.
    tolerance : float
        Largest per-channel difference for a pixel to take a label's colour;
        blends of two stroke colours at anti-aliased edges are dropped.

    Returns
    -------
    Scribbles

    Raises
    ------
    InputError
        Neither or both of ``strokes`` and ``marked``; a layer without alpha;
        sizes that differ from ``like``; no stroke pixel.
    """
    if (strokes is None) == (marked is None):
        raise InputError("strokes", "exactly one of strokes= and marked=",
                         "both" if strokes is not None else "neither")
    alpha_threshold = check_number(alpha_threshold, "alpha_threshold", 0, 1)
    if alpha_threshold == 1:
        raise InputError("alpha_threshold", "a number in [0, 1)", alpha_threshold)
    tolerance = check_number(tolerance, "tolerance", 0, 1, low_open=True)
    reference = None if like is None else as_array(like, "like")
    if strokes is not None:
        layer = as_array(strokes, "strokes")
        if layer.shape[2] != 4:
            raise InputError("strokes", "an RGBA layer (strokes on transparency)", layer,
                             "use marked= for strokes painted over the image")
        stroke = layer[:, :, 3] > alpha_threshold
        colors = layer[:, :, :3]
        name = "strokes"
    else:
        if reference is None:
            raise InputError("like", "the unmarked original image to compare marked= with", None)
        painted = as_array(marked, "marked")
        if painted.shape[:2] != reference.shape[:2]:
            raise InputError("marked", f"an image of the original's size {reference.shape[1]} x "
                             f"{reference.shape[0]}", painted)
        colors = to_rgb(painted)
        stroke = np.max(np.abs(colors - to_rgb(reference)), axis=2) > 3.0 / 255
        name = "marked"
    if reference is not None and colors.shape[:2] != reference.shape[:2]:
        raise InputError(name, f"a layer of the image's size {reference.shape[1]} x "
                         f"{reference.shape[0]}", colors, f"it is {colors.shape[1]} x "
                         f"{colors.shape[0]}")
    return _cluster_strokes(colors, stroke, float(tolerance), name)
