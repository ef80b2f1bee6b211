"""Multi-scale shading decomposition after Subr, Soler and Durand (2009) (§4.2.1, Eq. 4.2).

Detail is oscillation between local extrema: at each level, the local
minima and maxima of the current image (a pixel is a maximum when at most
k - 1 pixels of its k x k window exceed it) are interpolated edge-aware
into a lower and an upper envelope, and their mean is the smoothed image.
Levels run on the previous level's mean with growing k; the coarse features
S_c are the last mean and the fine features S_f = S - S_c, so
S = S_c + S_f holds to rounding (Eq. 4.2).

Subr et al. interpolate the envelopes with Levin et al.'s colorization
solve (a sparse system per envelope and level); here the interpolation is
an edge-aware normalised convolution with OpenCV's domain-transform filter
(Gastal and Oliveira 2011, guided by the image being smoothed), which
spreads the extrema's values over about k pixels without crossing strong
edges, in linear time. That keeps the preprocessing interactive (issue 10).
"""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit
from scipy import ndimage

from .appearance import BAND, FIT_PIXELS, inside_by
from .render import blur

__all__ = ["decompose", "local_extrema", "split_materials"]

# Edge sensitivity of the envelope interpolation: a fraction of the shading's 5-95 % range.
EDGE_COLOR = 0.5
REACHED = 1e-3  # interpolation weight below which no extremum reaches a pixel


@njit(cache=True, nogil=True)
def _extrema(image, k):  # pragma: no cover - compiled
    """(is_max, is_min): at most k - 1 pixels of the k x k window above / below, edges clamped."""
    height, width = image.shape
    half = k // 2
    is_max = np.zeros((height, width), np.bool_)
    is_min = np.zeros((height, width), np.bool_)
    for y in range(height):
        for x in range(width):
            v = image[y, x]
            above = 0
            below = 0
            for dy in range(-half, half + 1):
                yy = min(max(y + dy, 0), height - 1)
                for dx in range(-half, half + 1):
                    w = image[yy, min(max(x + dx, 0), width - 1)]
                    if w > v:
                        above += 1
                    elif w < v:
                        below += 1
            is_max[y, x] = above <= k - 1
            is_min[y, x] = below <= k - 1
    return is_max, is_min


def local_extrema(image: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Subr et al.'s local maxima and minima of a 2-D image at window size ``k`` (odd)."""
    return _extrema(np.ascontiguousarray(image, dtype=np.float32), int(k))


def _envelopes(image: np.ndarray, is_max: np.ndarray, is_min: np.ndarray, spatial: float,
               color: float) -> tuple[np.ndarray, np.ndarray]:
    """Edge-aware interpolation of the maxima and the minima (normalised domain transform)."""
    data = np.stack([np.where(is_max, image, 0.0), is_max,
                     np.where(is_min, image, 0.0), is_min], axis=-1).astype(np.float32)
    smooth = cv2.ximgproc.dtFilter(image, data, spatial, color, mode=cv2.ximgproc.DTF_RF,
                                   numIters=3)
    # Extrema keep their own value: Subr's interpolation constraints are hard. A pixel that
    # no extremum reaches (a smooth gradient: a painted plate's lighting) oscillates at no
    # scale here, so both envelopes are the pixel itself; dividing the vanishing weights
    # there made the coarse shading 0 and put all of the lighting into the fine features.
    reached_max, reached_min = smooth[:, :, 1] > REACHED, smooth[:, :, 3] > REACHED
    upper = np.where(is_max | ~reached_max, image,
                     smooth[:, :, 0] / np.maximum(smooth[:, :, 1], REACHED))
    lower = np.where(is_min | ~reached_min, image,
                     smooth[:, :, 2] / np.maximum(smooth[:, :, 3], REACHED))
    return upper, lower


def decompose(shading: np.ndarray, scales: tuple[int, ...], smoothness: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """Coarse and fine features of a shading image (Eq. 4.2).

    Parameters
    ----------
    shading : (H, W) float32 ndarray
    scales : tuple of odd int
        Extrema window of each level, applied in turn to the previous mean.
    smoothness : float
        Spatial reach of the envelope interpolation, ``smoothness * k`` pixels.

    Returns
    -------
    coarse, fine : (H, W) float32 ndarrays
        ``coarse + fine == shading`` (to float32 rounding).
    """
    mean = np.asarray(shading, dtype=np.float32)
    for k in scales:
        is_max, is_min = local_extrema(mean, k)
        spread = float(np.percentile(mean, 95) - np.percentile(mean, 5))
        upper, lower = _envelopes(mean, is_max, is_min, smoothness * k,
                                  max(spread, 1e-3) * EDGE_COLOR)
        mean = (0.5 * (upper + lower)).astype(np.float32)
    coarse = mean
    fine = (np.asarray(shading, np.float32) - coarse).astype(np.float32)
    return coarse, fine


MATERIAL_SIGMA = 4.0  # the clean material's own smooth shading: a Gaussian of this (pixels)
LIGHTING_RADIUS = 5  # the inpainting's radius, carrying that lighting in under the other


def split_materials(shading: np.ndarray, degree: np.ndarray, region: np.ndarray,
                    clean_below: float) -> np.ndarray:
    """Coarse features S_c of Eq. 4.2 on a surface of two materials (issue 21).

    Subr et al.'s split at the thesis's fine scale leaves a rust's pits and
    blotches, a few pixels across, in S_c: Eq. 4.4 then brought new rust a
    fifth of the rust's relief, and Eq. 4.5 left its blotches behind as a
    ghost. Here S_c is the lighting: on the clean material its own shading
    smoothed (a Gaussian of MATERIAL_SIGMA over its own pixels); under the
    weathered one the clean material's lighting carried in from the
    boundary (Bertalmio's Navier-Stokes inpainting, ``cv2.inpaint``, which
    continues its level lines, so that it meets the clean
    material's light all round the patch: a wide average there, across a
    siding's groove and the bright board beside it, left a grey ghost of the
    patch when deweathering), blended by the degree d. S_f = S - S_c then
    holds all of the weathered material's look relative to the light: its
    relief at every scale and its darkness against its reflectance W_l(1),
    so that S + S'_f (Eq. 4.4) on a clean pixel gives the rust as it would
    look under that pixel's light, and S_c + S'_f (Eq. 4.5) the clean
    material under the rust's.

    ``clean_below``: degrees at most this are the clean material's own pixels
    (those further than BAND pixels from the others carry the light in), but
    for islands of them inside the other material (a moss's pale blades
    read as clean slate, whose a*b* the inpainting spread as a green tint).
    """
    clean = region & (degree <= clean_below)
    # Inpainted from clean pixels away from the other material: its darkest edge pixels
    # that pass for clean carried a dark granite's rust in under the patch as a streak.
    known_clean = inside_by(clean, BAND)
    weight = np.where(region, 1.0 - degree, 0.0).astype(np.float32)
    own = (blur(shading * weight, MATERIAL_SIGMA) /
           np.maximum(blur(weight, MATERIAL_SIGMA), 1e-6)).astype(np.float32)
    light = own.copy()
    ys, xs = np.nonzero(region & ~clean)
    if not clean.any():
        light[:] = float(shading[region].mean())
    elif len(ys):  # the other material's box, and the inpainting's reach around it
        reach = LIGHTING_RADIUS + 2
        box = (slice(max(ys.min() - reach, 0), ys.max() + reach + 1),
               slice(max(xs.min() - reach, 0), xs.max() + reach + 1))
        known = known_clean[box] & ~ndimage.binary_fill_holes(region[box] & ~clean[box])
        # The clean material's typical light and colour (1-99 %, of up to FIT_PIXELS of its
        # pixels) carry in, not its outliers: a few
        # rust pixels that passed for dark granite were continued as an orange streak.
        values = own[clean]
        typical = np.clip(own[box], *np.percentile(values[:: max(1, values.size // FIT_PIXELS)],
                                                   (1, 99))).astype(np.float32)
        light[box] = cv2.inpaint(typical, (~known).view(np.uint8), LIGHTING_RADIUS,
                                 cv2.INPAINT_NS)
    out = degree * light + (1.0 - degree) * own
    return np.where(region, out, shading).astype(np.float32)
