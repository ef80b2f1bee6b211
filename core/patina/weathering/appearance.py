"""Weathering degrees, the appearance map and the shading split (§4.1, after Bandeira and Walter).

In CIE L*a*b*, a pixel's weathering degree is its place between the
least-weathered and the most-weathered sample colour (0 and 1). The
appearance map gives, for each degree, the mean L*a*b* of the region's
pixels of about that degree (those near the line through the samples: see
:func:`like_the_samples`): its L is the reflectance luminance W_l, and the
shading is S = I_l / W_l (Eq. 4.1); chroma is the pixel's own ab.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import cv2
import numpy as np
from numba import njit
from scipy import ndimage

from ..errors import InputError

__all__ = ["AppearanceMap", "degree_map", "inside_by", "like_the_samples", "material_degree",
           "material_features", "region_mask", "sample_color", "sample_pixels"]

# Two samples closer than this (Delta E, after the luminance weight) are "the same colour".
MIN_SAMPLE_DISTANCE = 2.0
POINT_RADIUS = 2  # a picked point averages the region's pixels in its 5 x 5 window
POINT_TOLERANCE = 10.0  # ... those within this Delta E of the picked pixel
MAP_DISTANCE = 0.5  # the appearance map's pixels: this far from the samples' line, at most
# Two materials (issue 21): the boundary band's half-width, the share of the region's pixels
# outside it that may look intermediate before the photo counts as holding stages, and the
# ridge (in Lab units squared) added to each material's covariance; and the radius of the
# disc that a material's part must hold to be that material and not the other's shading.
BAND = 2
STAGES_UNCERTAIN, STAGES_PROJECTED = 0.05, 0.095
RIDGE = 1.0
THIN = 4
# Of the pixels that looked intermediate, the share that the chroma alone must call clean for
# them to count as the clean material's light (a cast shadow and a sunlit face: 99.5 %; lichen
# on bark, whose stages they are: 84 %).
SHADED = 0.95


def region_mask(roi: np.ndarray, name: str = "roi") -> np.ndarray:
    """The region of interest as a bool mask (roi > 0); refuses an empty one."""
    region = roi > 0
    if not region.any():
        raise InputError(name, "a region of interest with at least one pixel", "an empty mask")
    return region


def sample_pixels(sample: object, region: np.ndarray, name: str) -> np.ndarray:
    """The region's pixels that a least- or most-weathered sample names, as a bool mask.

    ``sample`` is a point (x, y), a stroke as an (N, 2) polyline of (x, y)
    points (its rasterised pixels), or an H x W mask of the stroke's pixels.
    """
    from skimage.draw import line

    height, width = region.shape
    array = np.asarray(sample, dtype=np.float64) if not isinstance(sample, np.ndarray) \
        else sample
    pixels = np.zeros((height, width), bool)
    if array.ndim == 2 and array.shape == (height, width):
        if not np.all(np.isfinite(array.astype(np.float64))):
            raise InputError(name, "a finite stroke mask", sample)
        pixels = array > 0.5 if array.dtype != bool else array.copy()
        if not pixels.any():
            raise InputError(name, "a stroke mask with at least one pixel", "an empty mask")
        outside = pixels & ~region
        if outside.any():
            raise InputError(name, "a stroke inside the region of interest",
                             f"{int(outside.sum())} pixel(s) outside it")
        return pixels
    points = array.reshape(1, 2) if array.shape == (2,) else array
    if points.ndim != 2 or points.shape[1] != 2 or len(points) == 0 \
            or not np.all(np.isfinite(points)):
        raise InputError(name, "a point (x, y), an N x 2 stroke or an H x W stroke mask", sample)
    cells = np.round(points).astype(np.int64)
    for x, y in cells:
        if not (0 <= x < width and 0 <= y < height) or not region[y, x]:
            raise InputError(name, "a sample inside the region of interest",
                             f"({x}, {y}), outside it")
    if len(cells) == 1:
        x, y = cells[0]
        pixels[max(0, y - POINT_RADIUS): y + POINT_RADIUS + 1,
               max(0, x - POINT_RADIUS): x + POINT_RADIUS + 1] = True
        return pixels & region
    for (x0, y0), (x1, y1) in pairwise(cells):
        rr, cc = line(y0, x0, y1, x1)
        pixels[rr, cc] = True
    return pixels & region


def sample_color(lab: np.ndarray, pixels: np.ndarray, centre: tuple[int, int] | None = None
                 ) -> np.ndarray:
    """Mean L*a*b* of a sample's pixels, float64 (3,).

    For a picked point (``centre`` = (y, x)) only the window's pixels within
    POINT_TOLERANCE of the picked pixel's colour count, so a pick next to an
    edge or in a tiny region takes the colour it was made on.
    """
    values = lab[pixels].astype(np.float64)
    if centre is not None:
        near = np.linalg.norm(values - lab[centre], axis=1) <= POINT_TOLERANCE
        values = values[near]
    return values.mean(axis=0)


def degree_map(lab: np.ndarray, least: np.ndarray, most: np.ndarray, *,
               luminance_weight: float, name: str = "most") -> np.ndarray:
    """Weathering degree of every pixel: its projection between the two sample colours (§4.1).

    Returns float32 H x W in [0, 1]: 0 at (and beyond) the least-weathered
    colour, 1 at (and beyond) the most-weathered one.
    """
    weight = np.array([luminance_weight, 1.0, 1.0])
    axis = (most - least) * weight
    length2 = float(axis @ axis)
    if length2 < MIN_SAMPLE_DISTANCE**2:
        raise InputError(name, "a most-weathered colour different from the least-weathered one",
                         f"Delta E {np.sqrt(length2):.2f} between them (at least "
                         f"{MIN_SAMPLE_DISTANCE:g} needed)")
    unit = (axis * weight / length2).astype(np.float32)
    offset = np.float32(least @ (weight * axis) / length2)
    degree = lab @ unit - offset
    return np.clip(degree, 0.0, 1.0, out=degree).astype(np.float32, copy=False)


def like_the_samples(lab: np.ndarray, least: np.ndarray, most: np.ndarray, *,
                     luminance_weight: float) -> np.ndarray:
    """Pixels of the colours along the samples' axis, as a bool mask (§4.1).

    A pixel's distance (Delta E with the luminance weight) from the line
    through the two samples, at most ``MAP_DISTANCE`` of their distance. The
    appearance map learns from these only. Off the line lie colours the
    samples do not describe, such as the shadows in a gear's gaps: their
    projection takes degree 1, but averaged into W_l(1) they pulled it far
    below the most-weathered sample's own L, so that S = I_l / W_l (Eq. 4.1)
    of the rust itself reached 1.9 and deweathering it clipped to white.
    Along the line, beyond a sample (brighter lichen, deeper rust), colours
    still count: they are that material more so.
    """
    weight = np.array([luminance_weight, 1.0, 1.0], np.float32)
    axis = ((most - least) * weight).astype(np.float32)
    relative = (lab - least.astype(np.float32)) * weight
    along = relative @ (axis / float(axis @ axis))
    offset = relative - along[..., None] * axis
    return np.linalg.norm(offset, axis=-1) <= MAP_DISTANCE * np.linalg.norm(axis)


FIT_PIXELS = 40_000  # the materials' Gaussians are refitted on this many of the region's pixels


def _gaussian(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Mean, inverse covariance (ridged) and log-determinant of ``values`` (N, 3)."""
    cov = np.cov(values.T.astype(np.float64)) + RIDGE * np.eye(3)
    return values.mean(axis=0).astype(np.float32), np.linalg.inv(cov).astype(np.float32), \
        float(np.linalg.slogdet(cov)[1])


@njit(cache=True, nogil=True)
def _log_ratio_rows(features, mean0, inverse0, logdet0, mean1, inverse1, logdet1
                    ):  # pragma: no cover - compiled
    out = np.empty(features.shape[0], np.float32)
    for n in range(features.shape[0]):
        q0 = 0.0
        q1 = 0.0
        for i in range(3):
            ci0 = features[n, i] - mean0[i]
            ci1 = features[n, i] - mean1[i]
            for j in range(3):
                q0 += inverse0[i, j] * ci0 * (features[n, j] - mean0[j])
                q1 += inverse1[i, j] * ci1 * (features[n, j] - mean1[j])
        out[n] = 0.5 * (q1 - q0) + 0.5 * (logdet1 - logdet0)
    return out


def _log_ratio(features: np.ndarray, clean: tuple, weathered: tuple) -> np.ndarray:
    """log p(x | clean) - log p(x | weathered) of each row of ``features``."""
    return _log_ratio_rows(np.ascontiguousarray(features, np.float32), *clean, *weathered)


def material_features(lab: np.ndarray, region: np.ndarray, luminance_weight: float
                      ) -> np.ndarray:
    """Weighted L*a*b* whose a*b* do not follow the light, (H, W, 3) float32.

    Shading scales a pixel's light (Eq. 4.1); scaling XYZ by s scales
    L* + 16 and a*, b* alike by s^(1/3) (their cube roots), so a*b* times
    (L*_m + 16) / (L* + 16), with L*_m the region's median (of up to FIT_PIXELS
    of its pixels), are the chroma the pixel would have at the median light: a
    shadow's, a gap's or a sunlit face's the same as the lit material's.
    """
    light = lab[:, :, 0]
    inside = light[region]
    median = float(np.median(inside[:: max(1, inside.size // FIT_PIXELS)]))
    scale = (median + 16.0) / np.maximum(light + 16.0, 1.0)
    return np.stack([light * luminance_weight, lab[:, :, 1] * scale, lab[:, :, 2] * scale],
                    axis=-1).astype(np.float32)


def inside_by(mask: np.ndarray, pixels: float) -> np.ndarray:
    """The pixels of ``mask`` further than ``pixels`` from any pixel outside it (bool)."""
    return cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 3) > pixels


def _areas(mask: np.ndarray, disc: np.ndarray) -> np.ndarray:
    """``mask`` less its parts thinner than ``disc`` (an opening) further than the disc's
    diameter from its wider parts."""
    wide = cv2.morphologyEx(mask.view(np.uint8), cv2.MORPH_OPEN, disc)
    return mask & (cv2.dilate(wide, disc, iterations=2) > 0)


def material_degree(lab: np.ndarray, degree: np.ndarray, region: np.ndarray,
                    samples: tuple[np.ndarray, np.ndarray], *,
                    luminance_weight: float) -> tuple[np.ndarray, bool]:
    """The degree of a surface of two materials, from the material and not the shading.

    Bandeira and Walter's degree is a pixel's place between the two sample
    colours (:func:`degree_map`), which suits a photo that holds every stage
    between them (lichen on bark, a rusting gear). On one clean material with
    one weathered spot it reads shading as weathering: a groove's or a shadow's
    darker paint lies part-way towards dark rust, and so do the rust's own
    pits, so W_l of those degrees (Eq. 4.1) is the darkest paint and rust and
    growing rust rings itself with them (issue 21). Here each material is a
    Gaussian in :func:`material_features` (the weighted L*a*b* with a*b* taken
    to the median light, so that a shadow or a dark gap keeps its material's
    chroma), fitted from the two halves of the projection between the
    ``samples`` (the least- and most-weathered pick's pixels) in those
    features and refitted three times (on up to FIT_PIXELS of the region's
    pixels). A material's parts thinner than a disc of radius ``THIN`` further
    than its diameter from its wider parts are the other's shading: a deck's
    gaps, grooves and joints are the clean material in the dark, a rust's
    black pits are rust (without this a deck's gaps, darker than the clean
    wood and bluish, joined the grime and carried it along every board). A
    pixel's degree is its material (0 or 1) and, within ``BAND`` pixels of the
    boundary between them, the boundary's own blend (the labels blurred by one
    pixel), so that the appearance map's intermediate degrees are the photo's
    own boundary pixels.

    Where the photo looks like one of stages (below) only for its luminance,
    the chroma decides: a cast shadow or a sunlit face of the clean material
    lies part-way to a light grime in L* alone, and Eq. 4.1 gives shading no
    chroma. The materials are refitted with ``luminance_weight`` 0, and used if
    that photo is no longer one of stages and ``SHADED`` of the pixels that
    looked intermediate are then the clean material.

    Returns ``(degree, True)``, or ``(degree, False)`` with ``degree``
    unchanged where the photo holds intermediate stages: away from the
    boundary, more than ``STAGES_UNCERTAIN`` of the region's pixels are of an
    uncertain material (posterior 0.05 to 0.95, in parts of at least the
    ``THIN`` disc; lichen on bark: 11 %) or more than ``STAGES_PROJECTED``
    project between 0.25 and 0.75 after a 5 x 5 median (the rusting gear:
    16.8 %, whose stages are areas; a rough plaster and a concrete: 2.4 and
    4.1 %: their own shading's scattered pits), or one material has under 16
    pixels, or the samples' features are under MIN_SAMPLE_DISTANCE apart.
    """
    first = _two_materials(lab, region, samples, luminance_weight)
    if first is None:
        return degree, False
    found, flagged, stages = first
    if not stages:
        return found, True
    second = _two_materials(lab, region, samples, 0.0)
    if second is None or second[2]:
        return degree, False
    return (second[0], True) if (second[0][flagged] < 0.5).mean() >= SHADED else (degree, False)


def _two_materials(lab: np.ndarray, region: np.ndarray, samples: tuple[np.ndarray, np.ndarray],
                   luminance_weight: float) -> tuple[np.ndarray, np.ndarray, bool] | None:
    """:func:`material_degree`'s degree with features of ``luminance_weight``, the pixels
    that look intermediate and whether they make the photo one of stages; None where one
    material has too few pixels or the samples are too close."""
    full = material_features(lab, region, luminance_weight)
    least, most = (full[pixels].mean(axis=0) for pixels in samples)
    axis = most - least
    if float(axis @ axis) < MIN_SAMPLE_DISTANCE**2:
        return None
    projection = np.clip((full - least) @ (axis / float(axis @ axis)), 0.0, 1.0)
    features, projected = full[region], projection[region]
    fit = slice(None, None, max(1, len(features) // FIT_PIXELS))
    sample, weathered = features[fit], projected[fit] >= 0.5
    for _ in range(3):
        if weathered.sum() < 16 or (~weathered).sum() < 16:
            return None
        models = _gaussian(sample[~weathered]), _gaussian(sample[weathered])
        weathered = _log_ratio(sample, *models) < 0
    if weathered.sum() < 16 or (~weathered).sum() < 16:
        return None
    models = _gaussian(sample[~weathered]), _gaussian(sample[weathered])
    ratio = _log_ratio(features, *models)
    label = np.zeros(region.shape, bool)
    label[region] = ratio < 0
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * THIN + 1, 2 * THIN + 1))
    label = _areas(label, disc)
    label = region & ~_areas(region & ~label, disc)
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    band = region & (cv2.dilate(label.view(np.uint8), cross, iterations=BAND) > 0) \
        & (cv2.dilate((region & ~label).view(np.uint8), cross, iterations=BAND) > 0)
    # Posterior of 0.05 to 0.95: |log ratio| below log(19).
    uncertain = np.zeros(region.shape, bool)
    uncertain[region] = np.abs(ratio) < np.log(19.0)
    uncertain = cv2.morphologyEx(uncertain.view(np.uint8), cv2.MORPH_OPEN, disc) > 0
    inner = region & ~band
    smooth = cv2.medianBlur(projection.astype(np.float32), 5)
    projected_between = inner & (smooth > 0.25) & (smooth < 0.75)
    stages = (inner & uncertain).sum() > STAGES_UNCERTAIN * region.sum() \
        or projected_between.sum() > STAGES_PROJECTED * region.sum()
    blend = cv2.GaussianBlur(label.astype(np.float32), (0, 0), 1.0,
                             borderType=cv2.BORDER_REFLECT)
    return np.where(band, blend, label).astype(np.float32), \
        (inner & uncertain) | projected_between, stages


@dataclass(frozen=True)
class AppearanceMap:
    """Mean L*a*b* of a region's pixels per weathering degree (§4.1).

    Attributes
    ----------
    table : (bins, 3) float32 ndarray
        Lab of bin ``i``, the degrees around ``(i + 0.5) / bins``; smoothed
        along the degree and filled where a bin is empty, so every degree in
        [0, 1] has a reflectance.
    """

    table: np.ndarray

    @classmethod
    def build(cls, lab: np.ndarray, degree: np.ndarray, region: np.ndarray, bins: int, *,
              robust: bool = False) -> AppearanceMap:
        """The map from the region's pixels (``lab``, ``degree`` of the same shape).

        ``robust``: the two end bins' average is their median (two materials,
        issue 21: a rust's black pits or a siding's grooves are that material's
        shading, not its reflectance, and the mean let them darken W_l by 7 L*).
        The bins between keep the mean of the boundary's pixels, a blend of the
        two materials as the photo's boundary is; their per-channel medians,
        of two colours' pixels, were a grey that ringed the grown rust.
        """
        index = np.minimum((degree[region] * bins).astype(np.int64), bins - 1)
        counts = np.bincount(index, minlength=bins).astype(np.float64)
        table = np.empty((bins, 3))
        # "The average of luminance values of pixels whose weathering degrees are
        # almost the same" (§4.1): a normalised Gaussian over neighbouring bins.
        weight = ndimage.gaussian_filter1d(counts, 1.0, mode="nearest")
        centres = (np.arange(bins) + 0.5) / bins
        filled = weight > 1e-6 * max(1.0, counts.max())
        values = lab[region].astype(np.float64)
        medians = {end: np.median(values[index == end], axis=0)
                   for end in ((0, bins - 1) if robust else ()) if counts[end]}
        for c in range(3):
            sums = np.bincount(index, weights=values[:, c], minlength=bins)
            for end, median in medians.items():
                sums[end] = counts[end] * median[c]
            mean = ndimage.gaussian_filter1d(sums, 1.0, mode="nearest")[filled] / weight[filled]
            table[:, c] = np.interp(centres, centres[filled], mean)
        # W_l divides I_l (Eq. 4.1): keep it away from 0 for black pixels.
        table[:, 0] = np.maximum(table[:, 0], 1.0)
        return cls(table.astype(np.float32))

    def lookup(self, degree: np.ndarray) -> np.ndarray:
        """Lab at each degree, (..., 3) float32, linear between bin centres."""
        bins = len(self.table)
        centres = (np.arange(bins) + 0.5) / bins
        flat = degree.reshape(-1)
        out = np.stack([np.interp(flat, centres, self.table[:, c]) for c in range(3)], axis=-1)
        return out.reshape((*degree.shape, 3)).astype(np.float32)
