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
holds a stroke of its own label.

Regions of a label separated by a seam of at most ``2 gap`` pixels count as
one. The fusion passes half a superpixel's side, so a seam of another label
narrower than a superpixel, below the network's own resolution (its maps are
constant per superpixel, §6.3.1), cuts nothing off (F1 on the even half of the
GrabCut images, set 1: 0.883 without, 0.886 at half a side, 0.889 at 0.8 and
1.2 sides).

Every label is treated alike: no label is the background. So a region of any
label cut off from its strokes is reassigned the same way, and that is also
this step's failure mode: a hole of the background inside an object, with no
stroke in it and behind a rim wider than the gap, joins the object (the
handles of scissors), and a part of an object that the cut separated from its
stroked part by a band of the other label is lost (legs below shorts the cut
gave away). A stroke in the part keeps it.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["connect_to_strokes"]

_EIGHT = np.ones((3, 3), np.uint8)


def _disc(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1,) * 2)


def connect_to_strokes(labels: np.ndarray, strokes: np.ndarray, n_labels: int, *,
                       gap: int = 0) -> np.ndarray:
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
    gap : int
        Regions of a label separated by at most ``2 gap`` pixels (each dilated
        by a disc of radius ``gap``, and the discs touch) are one region.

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
        own = (out == k).astype(np.uint8)
        count, regions, stats, _ = cv2.connectedComponentsWithStats(own, connectivity=8)
        # Regions at most 2 gap pixels apart are one: a cut's thin seam of another label
        # (a shadow line across a leg) does not cut a part off.
        reach = cv2.dilate(own, _disc(gap)) if gap else own
        _, joined = cv2.connectedComponents(reach, connectivity=8)
        stroked_joined = np.zeros(int(joined.max()) + 1, dtype=bool)
        stroked_joined[joined[mine & (out == k)]] = True
        group = np.zeros(count, dtype=np.int64)
        group[regions.ravel()] = joined.ravel()
        stroked = stroked_joined[group]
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
