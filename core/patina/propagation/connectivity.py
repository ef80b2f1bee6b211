"""Each label's region connected to its strokes, the fusion's last step (not in the thesis).

The network and the colour models both extrapolate by appearance, so an
object that looks like a stroked one but that no stroke touches (a second boy
of the same skin beside the stroked one, a flower's twin) comes out with the
stroked object's label, and so does any speck of its colours. A user who
strokes one object asks for that object: the connectivity prior of interactive
segmentation (Vicente, Kolmogorov and Rother, "Graph cut based image
segmentation with connectivity priors", CVPR 2008), here applied after the cut
rather than inside it. A connected region (8-neighbour, as the fusion's
pairwise term) of label k that holds no stroke pixel of label k goes to the
label most common among its kept neighbours, repeated until every region
holds a stroke of its own label. Every label is treated alike: no label is the
background, so a region of any label cut off from its strokes (a hole of one
label inside another's region, with no stroke in it) is reassigned the same
way.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["connect_to_strokes"]

_EIGHT = np.ones((3, 3), np.uint8)


def connect_to_strokes(labels: np.ndarray, strokes: np.ndarray, n_labels: int) -> np.ndarray:
    """``labels`` with every region that holds no stroke of its label given to its neighbours.

    Parameters
    ----------
    labels : (H, W) ndarray of int
        A labeling (0..n_labels-1) that keeps the strokes.
    strokes : (H, W) ndarray of int
        Stroke labels, -1 off the strokes. A label with no stroke pixel here
        keeps all its regions (it has nothing to be connected to).
    n_labels : int
        K.

    Returns
    -------
    (H, W) ndarray of int32
        A new array; ``labels`` is not modified.
    """
    out = labels.astype(np.int32)  # a copy
    h, w = out.shape
    kept = np.zeros(out.shape, dtype=bool)
    orphans = []  # (the label's regions, region number, window around it)
    for k in range(n_labels):
        mine = strokes == k
        if not mine.any():
            kept |= out == k
            continue
        count, regions, stats, _ = cv2.connectedComponentsWithStats(
            (out == k).astype(np.uint8), connectivity=8)
        stroked = np.zeros(count, dtype=bool)
        stroked[regions[mine & (out == k)]] = True
        stroked[0] = False  # 0 is the pixels of other labels
        kept |= stroked[regions]
        for r in np.flatnonzero(~stroked[1:]) + 1:
            x, y, dx, dy = stats[r, :4]  # the region's box, widened by its ring
            orphans.append((regions, r, np.s_[max(y - 1, 0):min(y + dy + 1, h),
                                              max(x - 1, 0):min(x + dx + 1, w)]))
    # A region next to a kept pixel joins that pixel's region when it takes its label, so
    # each pass makes at least one region kept (the strokes are kept) and the loop ends.
    while orphans:
        left = []
        for regions, r, box in orphans:
            region = regions[box] == r
            ring = (cv2.dilate(region.astype(np.uint8), _EIGHT) > 0) & kept[box]
            if not ring.any():
                left.append((regions, r, box))  # enclosed by other orphans: after them
                continue
            out[box][region] = np.bincount(out[box][ring], minlength=n_labels).argmax()
            kept[box] |= region
        if len(left) == len(orphans):
            break  # only where no label has a stroke pixel: nothing to connect to
        orphans = left
    return out
