"""Estimating probability maps with the learned DNN (§6.3.1).

The network runs at one pixel per SLIC superpixel (the member nearest the
superpixel's centroid) and each superpixel takes that pixel's probabilities;
``superpixels=None`` evaluates every pixel instead (the full-resolution mode).
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np
import torch
from numba import njit

from ..progress import Progress, report
from ..specs.propagation import SPEC
from .features import extract
from .network import one_thread

__all__ = ["estimate", "network_estimator", "superpixel_centres", "superpixels"]

Estimator = Callable[[np.ndarray], np.ndarray]


def superpixels(image: np.ndarray, fraction: float = SPEC["superpixel_fraction"].default,
                iterations: int = 10, max_count: int = 4_000) -> np.ndarray:
    """SLIC superpixels (Achanta et al.; OpenCV-contrib's implementation).

    Parameters
    ----------
    image : (H, W, c) ndarray of float32
        Colour images are segmented in CIELAB after a 3 x 3 Gaussian blur (as
        OpenCV's documentation recommends), grey ones on their value x 100.
    fraction : float
        Superpixels per pixel (1 % by default; the thesis finds 1-2 % as good
        as per-pixel estimation, Fig. 6.9).
    iterations : int
        SLIC iterations.
    max_count : int
        Budget cap on the number of superpixels (4,000 is 1.3 % of the fusion's
        grid of at most 307,200 pixels, 0.19 % of 1800 x 1200): evaluating the
        network at the centres dominates on large images. On the GrabCut images
        (640 x 480 at most) 1 % never reaches it; on those
        images upscaled 2.6 times (10 of them, 1.2-1.9 Mpx), 4,000 and 6,000
        superpixels gave the same F1 within noise (0.780 and 0.773).

    Returns
    -------
    (H, W) ndarray of int32
        Superpixel index of each pixel, 0..S-1.
    """
    blurred = cv2.GaussianBlur(image, (3, 3), 0)
    if image.shape[2] == 3:
        space = cv2.cvtColor(blurred, cv2.COLOR_RGB2Lab)
    else:
        space = np.ascontiguousarray(blurred.reshape(image.shape[:2]) * 100.0)
    count = min(fraction * image.shape[0] * image.shape[1], max_count)
    size = max(2, round(np.sqrt(image.shape[0] * image.shape[1] / count)))
    slic = cv2.ximgproc.createSuperpixelSLIC(space, cv2.ximgproc.SLIC, size, 10.0)
    slic.iterate(iterations)
    slic.enforceLabelConnectivity(max(1, size * size // 4))
    labels = slic.getLabels().astype(np.int32)
    # Renumber to 0..S-1 (connectivity enforcement can leave gaps).
    _, labels = np.unique(labels, return_inverse=True)
    return labels.reshape(image.shape[:2]).astype(np.int32)


def superpixel_centres(segments: np.ndarray) -> np.ndarray:
    """Flat index of each superpixel's centre pixel: its member nearest the centroid, (S,).

    Ties go to the first member in raster order.
    """
    return _nearest_members(np.ascontiguousarray(segments.ravel()), segments.shape[1],
                            int(segments.max()) + 1)


@njit(cache=True, nogil=True)
def _nearest_members(flat, width, count):
    """Two passes over the pixels: centroids, then the nearest member (a sort by superpixel,
    as before, took 0.4 s at 1800 x 1200)."""
    size = np.zeros(count)
    cx = np.zeros(count)
    cy = np.zeros(count)
    for i in range(flat.size):
        y, x = divmod(i, width)
        size[flat[i]] += 1.0
        cx[flat[i]] += x
        cy[flat[i]] += y
    cx /= size
    cy /= size
    best = np.full(count, np.inf)
    nearest = np.zeros(count, np.int64)
    for i in range(flat.size):
        s = flat[i]
        y, x = divmod(i, width)
        d = (x - cx[s]) ** 2 + (y - cy[s]) ** 2
        if d < best[s]:
            best[s] = d
            nearest[s] = i
    return nearest


def estimate(predict: Estimator, shape: tuple[int, int], segments: np.ndarray | None,
             *, centres: np.ndarray | None = None, chunk: int = 8192,
             progress: Progress = None) -> np.ndarray:
    """Probability maps Z from a per-pixel estimator.

    Parameters
    ----------
    predict : callable
        Flat pixel indices (M,) -> (M, K) probabilities.
    shape : (H, W)
    segments : (H, W) ndarray of int32 or None
        Superpixels from :func:`superpixels`, or None for every pixel.
    centres : (S,) ndarray, optional
        :func:`superpixel_centres` of ``segments``, when already computed.

    Returns
    -------
    (H, W, K) ndarray of float32
    """
    h, w = shape
    if segments is None:
        points = np.arange(h * w)
    else:
        points = superpixel_centres(segments) if centres is None else centres
    parts = []
    for start in range(0, len(points), chunk):
        parts.append(predict(points[start:start + chunk]))
        report(progress, (start + chunk) / len(points), "estimating probabilities")
    probs = np.concatenate(parts).astype(np.float32)
    if segments is None:
        return probs.reshape(h, w, -1)
    return np.take(probs, segments, axis=0)  # probs[segments], in half the time


def network_estimator(net: torch.nn.Module, features, cache=None) -> Estimator:
    """The DNN as an estimator: pixels -> soft-max probabilities (Eq. 6.9).

    ``features`` (a :class:`.features.FeatureImage`) gives the patches and
    coordinates; ``cache`` (a :class:`.features.FeatureCache`), when given, the
    feature extractors' outputs instead, computed once per pixel while they
    keep their parameters (the superpixel centres, a few thousand pixels).
    """

    def predict(index: np.ndarray) -> np.ndarray:
        if cache is not None:
            with torch.no_grad(), one_thread(features.device):
                return torch.softmax(net.head(*cache(index)), dim=1).cpu().numpy()
        parts = []
        for extracted in extract(net, features, index):
            with torch.no_grad(), one_thread(features.device):
                parts.append(torch.softmax(net.head(*extracted), dim=1).cpu().numpy())
        return np.concatenate(parts) if parts else np.zeros((0, net.n_labels), np.float32)

    return predict
