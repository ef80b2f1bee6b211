"""Graph-cut refinement of propagated probability maps (not in the thesis; on by default).

The thesis's pipeline labels each superpixel from its own 9 x 9 patch and
position, and Eq. 6.15 only smooths locally, so with sparse strokes whole
regions of a colour seen on the other label's strokes flip. Here the maps
seed OpenCV's GrabCut (Rother et al. 2004): pixels where a label is at least
as probable as 0.5 start as its "probably foreground", the strokes are
fixed, and GrabCut's colour models and contrast-sensitive graph cut are
iterated from there. Several labels are refined one against the rest, and
each pixel takes the label whose cut keeps it (the most probable one where
several or none do).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..progress import Progress, report

__all__ = ["grabcut_refine"]

_MIN_SAMPLES = 10  # GrabCut fits 5-component colour models to each side


def grabcut_refine(image: np.ndarray, probabilities: np.ndarray, strokes: np.ndarray,
                   *, iterations: int = 3, max_pixels: int = 200_000, seed: int = 0,
                   progress: Progress = None) -> np.ndarray:
    """Refined hard labels from soft maps.

    Parameters
    ----------
    image : (H, W, c) ndarray of float32
        c = 1 or 3, values in [0, 1].
    probabilities : (H, W, K) ndarray of float32
        Post-processed label probabilities, K >= 2.
    strokes : (H, W) ndarray of int32
        Stroke labels (-1 off the strokes); they stay fixed.
    iterations : int
        GrabCut iterations per label.
    max_pixels : int
        Larger images are cut at a reduced size (area-averaged image and maps,
        nearest-neighbour strokes) and the labels scaled back; the post-processing
        that follows restores the edges at full resolution.
    seed : int
        GrabCut's k-means draws from OpenCV's global generator, which is seeded
        with this before each cut so the result is reproducible.

    Returns
    -------
    (H, W) ndarray of int32
        A label per pixel.
    """
    h, w = strokes.shape
    scale = min(1.0, float(np.sqrt(max_pixels / (h * w))))
    if scale < 1.0:
        size = (max(1, round(w * scale)), max(1, round(h * scale)))
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA).reshape(
            size[1], size[0], -1)
        probabilities = cv2.resize(probabilities, size, interpolation=cv2.INTER_AREA).reshape(
            size[1], size[0], -1)
        strokes = cv2.resize(strokes, size, interpolation=cv2.INTER_NEAREST)
    bgr = np.round(np.clip(image, 0, 1) * 255).astype(np.uint8)
    bgr = np.repeat(bgr, 3, axis=2) if bgr.shape[2] == 1 else np.ascontiguousarray(bgr[:, :, ::-1])
    k = probabilities.shape[2]
    runs = [0] if k == 2 else list(range(k))
    kept = np.zeros(probabilities.shape, dtype=bool)
    for i, label in enumerate(runs):
        mask = np.where(probabilities[:, :, label] >= 0.5, cv2.GC_PR_FGD, cv2.GC_PR_BGD
                        ).astype(np.uint8)
        mask[strokes >= 0] = cv2.GC_BGD
        mask[strokes == label] = cv2.GC_FGD
        foreground = (mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD)
        if foreground.sum() >= _MIN_SAMPLES and (~foreground).sum() >= _MIN_SAMPLES:
            cv2.setRNGSeed(seed)
            cv2.grabCut(bgr, mask, None, np.zeros((1, 65)), np.zeros((1, 65)), iterations,
                        cv2.GC_INIT_WITH_MASK)
        kept[:, :, label] = (mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD)
        report(progress, (i + 1) / len(runs), "graph-cut refinement")
    if k == 2:
        kept[:, :, 1] = ~kept[:, :, 0]
    # Kept labels win; among them (or among all, if none kept the pixel) the most probable.
    score = probabilities + kept.astype(np.float32) * 2.0
    labels = np.argmax(score, axis=2).astype(np.int32)
    if scale < 1.0:
        labels = cv2.resize(labels, (w, h), interpolation=cv2.INTER_NEAREST)
    return labels
