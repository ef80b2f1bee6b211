"""Fusion of propagated probabilities with an edge-aware discrete step (not in the thesis).

The thesis binarises its maps at 0.5 after Eq. 6.15, a local decision. Here
the maps are the data term of a Potts energy over the 8-connected pixel grid
(Boykov and Jolly 2001; the contrast term of Rother et al.'s GrabCut, 2004):

    E(f) = sum_i -ln p_i(f_i) + s sum_{ij} [f_i != f_j] exp(-b ||I_i - I_j||^2) / d_ij

with b = 1 / (2 <||I_i - I_j||^2>), d_ij the pixel distance and stroke pixels
fixed to their label. Two labels take one minimum s-t cut; more labels take
alpha-expansion moves (Boykov, Veksler and Zabih 2001), each a cut. With
superpixels (on which the network's maps are constant, §6.3.1) the energy is
first minimised on the superpixel graph, a few thousand nodes, and then on the
pixels of a band around that labeling's boundaries only, the rest held: a
sixth of the pixel grid's max-flow time at the same F1 (benchmarks'
ablation). The cuts use Boykov and Kolmogorov's max-flow on integer capacities
(:mod:`.maxflow`, a numba kernel: Debian has no max-flow package for the hosts'
Python).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from ..progress import Progress, report
from ..specs.propagation import SPEC
from .maxflow import source_side

__all__ = ["Fusion", "PixelGraph", "data_costs", "fuse_labels", "soft_masks"]

_DIRECTIONS = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, 2 ** -0.5), (1, -1, 2 ** -0.5))
_FLOOR = 1e-4  # probabilities are clipped here: a data term of at most 9.2 nats
_MAX_CAPACITY = 2 ** 30  # bound on the sum of the cut's integer capacities


@dataclass(frozen=True)
class PixelGraph:
    """The 8-neighbour edges of an image and their contrast weights (built once per image).

    Attributes
    ----------
    shape : (H, W)
    first, second : (E,) ndarray of int64
        The two pixels (flat indices) of each edge, each pair once.
    weight : (E,) ndarray of float64
        exp(-b ||I_i - I_j||^2) / d_ij.
    degree : (H W,) ndarray of float64
        Each pixel's summed edge weights (every fusion's bound on a pairwise total).
    """

    shape: tuple[int, int]
    first: np.ndarray
    second: np.ndarray
    weight: np.ndarray
    degree: np.ndarray

    @classmethod
    def from_image(cls, image: np.ndarray) -> PixelGraph:
        """Edges of ``image`` ((H, W, c) float32 in [0, 1])."""
        h, w = image.shape[:2]
        index = np.arange(h * w).reshape(h, w)
        # Channel by channel, summed in channel order (numpy's own order over a few
        # channels), into arrays made once: a fraction of the memory of (H, W, c)
        # differences and their concatenation, on a one-off cost that was a quarter
        # of a large image's first fusion.
        planes = [image[:, :, c].astype(np.float64) for c in range(image.shape[2])]
        shifts = list(_shifts(h, w))
        bounds = np.cumsum([0] + [index[at_first].size for at_first, _, _ in shifts])
        first, second = np.empty(bounds[-1], np.int64), np.empty(bounds[-1], np.int64)
        squared, distance = np.empty(bounds[-1]), np.empty(bounds[-1])
        for (at_first, at_second, inverse_distance), lo, hi in zip(shifts, bounds[:-1],
                                                                    bounds[1:], strict=True):
            first[lo:hi] = index[at_first].ravel()
            second[lo:hi] = index[at_second].ravel()
            squared[lo:hi] = functools.reduce(
                np.add, [(plane[at_first] - plane[at_second]) ** 2 for plane in planes]).ravel()
            distance[lo:hi] = inverse_distance
        mean = float(squared.mean())
        contrast = 1.0 / (2.0 * mean) if mean > 0 else 0.0
        weight = np.exp(-contrast * squared)
        weight *= distance
        degree = np.bincount(first, weight, h * w) + np.bincount(second, weight, h * w)
        return cls((h, w), first, second, weight, degree)

    # The edges are the grid's shifts: reading both ends by slicing is several times
    # faster than gathering them by index, on every fusion call.

    def ends(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``values[first]`` and ``values[second]`` for per-pixel ``values`` ((H W,))."""
        grid = values.reshape(self.shape)
        firsts, seconds = zip(*((grid[at_first].ravel(), grid[at_second].ravel())
                                for at_first, at_second, _ in _shifts(*self.shape)), strict=True)
        return np.concatenate(firsts), np.concatenate(seconds)

    def boundary(self, labels: np.ndarray) -> np.ndarray:
        """The pixels with a neighbour of another label ((H W,) bool) for labels (H W,)."""
        grid = labels.reshape(self.shape)
        out = np.zeros(self.shape, dtype=bool)
        for at_first, at_second, _ in _shifts(*self.shape):
            change = grid[at_first] != grid[at_second]
            out[at_first] |= change
            out[at_second] |= change
        return out.ravel()


def _shifts(h: int, w: int):
    """For each edge direction, the slices of the grid at its edges' first and second
    pixels (in the edges' order) and its inverse pixel distance."""
    for dy, dx, inverse_distance in _DIRECTIONS:
        x0, x1 = max(0, -dx), w - max(0, dx)
        yield (np.s_[:h - dy, x0:x1], np.s_[dy:, x0 + dx:x1 + dx], inverse_distance)


def _min_cut(cost0: np.ndarray, cost1: np.ndarray, first: np.ndarray, second: np.ndarray,
             pair01: np.ndarray, pair10: np.ndarray,
             flow: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """argmin over x in {0, 1}^n of sum_i cost_{x_i}(i) + sum_e pair01_e [x_first = 0, x_second = 1]
    + pair10_e [x_first = 1, x_second = 0], as a bool array (True: x = 1), and the
    maximum flow that found it (each edge's, first -> second, in nats).

    Pair terms must be non-negative (the energy is then submodular); unary
    costs may be any real numbers: only cost1 - cost0 matters. Costs are scaled
    to integers for the max-flow (exact to 1 / 100 of a nat on images up to
    about 2 Mpx, coarser beyond: their total stays below _MAX_CAPACITY). ``flow``, an
    earlier cut's on the same edges (in nats), is where the max-flow starts: the
    same minimiser (:func:`.maxflow.source_side`), fewer augmenting paths.
    """
    diff = cost1 - cost0
    total = float(np.abs(diff).sum() + pair01.sum() + pair10.sum()) or 1.0
    scale = min(100.0, _MAX_CAPACITY / total)
    terminal = np.round(diff * scale).astype(np.int64)  # from the source where x = 1 is cut
    forward = np.round(pair01 * scale).astype(np.int64)  # first -> second: cut at (0, 1)
    backward = np.round(pair10 * scale).astype(np.int64)
    cut = source_side(terminal, first, second, forward, backward,
                      flow=None if flow is None else np.round(flow * scale))
    return ~cut.side, cut.flow / scale  # the source's side is x = 0


@dataclass(frozen=True)
class Fusion:
    """A fusion's result, and what a later fusion of the same image can reuse.

    Attributes
    ----------
    labels : (H, W) ndarray of int32
        The labels.
    probabilities : (H, W, K) ndarray
        The maps they came from.
    strokes : (H, W) ndarray of int32
        The strokes they kept.
    coarse : (S,) ndarray of int64 or None
        The superpixels' labels (None without superpixels).
    edges : tuple or None
        The superpixel graph's structure (of the pixel edges between two
        superpixels: each one's superpixel pair, the pairs' endpoints and the
        edges' weights), built once per image.
    flow : (E,) ndarray of float32 or None
        The maximum flow of the last two-label cut on each pixel edge
        (``graph.first`` -> ``graph.second``, in nats): of a cut on the whole
        grid, or of one in a boundary band (an earlier cut's off that band),
        where the next fusion's cut starts.
    """

    labels: np.ndarray
    probabilities: np.ndarray
    strokes: np.ndarray
    coarse: np.ndarray | None = None
    edges: tuple | None = None
    flow: np.ndarray | None = None


def data_costs(probabilities: np.ndarray) -> np.ndarray:
    """The fusion's data term -ln p, p clipped to [1e-4, 1], as (H W, K) float64."""
    k = probabilities.shape[-1]
    return -np.log(np.clip(probabilities.reshape(-1, k).astype(np.float64), _FLOOR, 1.0))


def fuse_labels(probabilities: np.ndarray, strokes: np.ndarray, graph: PixelGraph, *,
                smoothness: float = SPEC["smoothness"].default, segments: np.ndarray | None = None,
                band: float = 0.5, previous: Fusion | None = None, sweeps: int = 2,
                cost: np.ndarray | None = None, progress: Progress = None) -> Fusion:
    """Labels minimising the energy in the module's docstring.

    Parameters
    ----------
    probabilities : (H, W, K) ndarray
        Label probabilities (each pixel's summing to 1), K >= 2.
    strokes : (H, W) ndarray of int32
        Stroke labels, -1 off the strokes; stroke pixels keep their label.
    graph : PixelGraph
        Edges of the image the maps belong to.
    smoothness : float
        s, the weight of a label change across an edge of no contrast, in nats.
    segments : (H, W) ndarray of int32, optional
        Superpixels (0..S-1). With them the energy is first minimised over
        labelings constant on each superpixel (the same energy, its data terms
        summed over each superpixel's pixels and its pairwise terms over the
        pixel edges between two superpixels), then again over the pixels in a
        band around that labeling's boundaries (and in every superpixel whose
        label disagrees with a stroke in it), the pixels outside it held
        fixed. Without them the cut runs on the whole pixel grid.
    band : float
        Half-width of that band, in superpixel sides (sqrt(H W / S) pixels). Half
        a side scored as one side and as the whole grid (F1 0.8437, 0.8438, 0.8435
        on the 50 GrabCut images, benchmarks' ablation) at two thirds of one side's time.
    previous : Fusion, optional
        The last fusion of this image with these superpixels and labels (an
        update's): the pixel cut then runs only within two band widths of the
        superpixels whose label or strokes changed; elsewhere the previous
        pixel labels stay (their band's data terms moved, but not enough to
        change a superpixel's label). With two labels the pixel cut's max-flow
        starts from the previous one's flow (the same labels as from zero); so
        does a cut on the whole grid from a previous one on the grid.
    sweeps : int
        Alpha-expansion sweeps over the labels (K > 2 only).
    cost : (H W, K) ndarray of float64, optional
        ``data_costs(probabilities)``, where the caller has it (the colour
        models' fusion): not computed again.

    Returns
    -------
    Fusion
    """
    h, w, k = probabilities.shape
    cost = data_costs(probabilities) if cost is None else cost.copy()
    flat = strokes.ravel()
    fixed = np.flatnonzero(flat >= 0)  # indices: a few thousand of the grid's pixels
    # A cost above every pixel's possible pairwise total is as good as infinite.
    cost[fixed] = (smoothness * graph.degree[fixed, None] + 2 * -np.log(_FLOOR)) * (
        np.arange(k)[None] != flat[fixed, None])
    if segments is None:
        # Only the data terms differ from a previous grid cut's (GrabCut's iterations): its
        # flow is where this max-flow starts, as in the band below.
        start = previous.flow if previous is not None and previous.coarse is None \
            and previous.probabilities.shape == probabilities.shape else None
        labels, flow = _potts(cost, graph.first, graph.second, smoothness * graph.weight,
                              None, sweeps, start)
        report(progress, 1.0, "graph cut")
        return Fusion(labels.reshape(h, w).astype(np.int32), probabilities, strokes, flow=flow)
    seg = segments.ravel()
    count = int(seg.max()) + 1
    reuse = previous is not None and previous.coarse is not None and \
        previous.probabilities.shape == probabilities.shape
    edges = previous.edges if reuse else _superpixel_edges(graph, seg, count)
    coarse, _ = _potts(*_contract(cost, smoothness, seg, count, edges), None, sweeps)
    labels = coarse[seg]
    report(progress, 0.3, "graph cut on superpixels")
    radius = band * np.sqrt(h * w / count)
    inside = _band(labels, seg, flat, graph, (h, w), radius)
    if reuse:
        changed = coarse != previous.coarse
        changed[seg[flat != previous.strokes.ravel()]] = True
        near = _dilate(changed[seg], (h, w), 2 * radius)
        labels = np.where(near, labels, previous.labels.ravel())
        inside &= near
    flow = previous.flow if reuse else None
    if inside.any():
        sub, first, second, pair, both = _restrict(cost, graph, smoothness, labels, inside)
        # The last cut's flow on these edges is a flow of this graph too (only the data terms
        # moved): from it, the max-flow finds the same cut in about half the time (an
        # update's cuts and each colour iteration's, benchmarks' speed).
        x, band_flow = _potts(sub, first, second, pair, labels[inside], sweeps,
                              None if flow is None else flow[both])
        if band_flow is not None:
            flow = np.zeros(len(graph.first), np.float32) if flow is None else flow.copy()
            flow[both] = band_flow
        labels[inside] = x
    report(progress, 1.0, "graph cut in the boundary band")
    return Fusion(labels.reshape(h, w).astype(np.int32), probabilities, strokes, coarse, edges,
                  flow)


def _superpixel_edges(graph: PixelGraph, seg: np.ndarray, count: int) -> tuple:
    """Of the pixel edges between two superpixels: each one's superpixel pair, the pairs'
    endpoints and the edges' weights."""
    a, b = graph.ends(seg)
    cross = np.flatnonzero(a != b)
    low, high = np.minimum(a[cross], b[cross]), np.maximum(a[cross], b[cross])
    keys, inverse = np.unique(low.astype(np.int64) * count + high, return_inverse=True)
    return inverse, keys // count, keys % count, graph.weight[cross]


def _contract(cost: np.ndarray, smoothness: float, seg: np.ndarray, count: int,
              edges: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The energy over labelings constant on each superpixel: costs, edges and weights.

    Here and in :func:`_restrict` the pairwise weights are made for the edges used only.
    """
    k = cost.shape[1]
    summed = np.stack([np.bincount(seg, cost[:, c], count) for c in range(k)], axis=1)
    inverse, first, second, weight = edges
    return summed, first, second, np.bincount(inverse, smoothness * weight, len(first))


def _dilate(mask: np.ndarray, shape: tuple[int, int], radius: float) -> np.ndarray:
    size = 2 * max(1, int(np.ceil(radius))) + 1
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    return cv2.dilate(mask.reshape(shape).astype(np.uint8), kernel).ravel() > 0


def _band(labels: np.ndarray, seg: np.ndarray, strokes: np.ndarray, graph: PixelGraph,
          shape: tuple[int, int], radius: float) -> np.ndarray:
    """Pixels within ``radius`` of a label change, or in a superpixel that overrides a stroke."""
    near = graph.boundary(labels)
    overridden = np.zeros(int(seg.max()) + 1, dtype=bool)
    overridden[seg[(strokes >= 0) & (strokes != labels)]] = True
    near |= overridden[seg]
    return _dilate(near, shape, radius)


def _restrict(cost: np.ndarray, graph: PixelGraph, smoothness: float, labels: np.ndarray,
              inside: np.ndarray) -> tuple[np.ndarray, ...]:
    """The energy over the pixels ``inside`` with the others held at ``labels``.

    An edge from a free pixel to a held one becomes a data term of the free
    pixel: pair [f_i != held label]. The last array returned is the kept edges'
    indices in ``graph``.
    """
    k = cost.shape[1]
    nodes = np.flatnonzero(inside)
    local = np.full(labels.size, -1, dtype=np.int64)
    local[nodes] = np.arange(len(nodes))
    sub = np.take(cost, nodes, axis=0)  # cost[nodes], several times faster on rows of K
    a_in, b_in = graph.ends(inside)
    # Edge indices, not masks: a band's edges are a few of the grid's, told apart among
    # those that touch it (the grid's edges are read once).
    touching = np.flatnonzero(a_in | b_in)
    a_in, b_in = a_in[touching], b_in[touching]
    for free, held, edge in ((graph.first, graph.second, touching[a_in & ~b_in]),
                             (graph.second, graph.first, touching[b_in & ~a_in])):
        node, weight = local[free[edge]], smoothness * graph.weight[edge]
        sub += np.bincount(node, weight, len(sub))[:, None]
        sub -= np.bincount(node * k + labels[held[edge]], weight, len(sub) * k).reshape(-1, k)
    both = touching[a_in & b_in]
    return (sub, local[graph.first[both]], local[graph.second[both]],
            smoothness * graph.weight[both], both)


def _potts(cost: np.ndarray, first: np.ndarray, second: np.ndarray, pair: np.ndarray,
           labels: np.ndarray | None, sweeps: int, flow: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray | None]:
    """Labels of the Potts energy sum_i cost_i(f_i) + sum_e pair_e [f_first != f_second].

    One exact cut for two labels, its max-flow started from ``flow`` (an earlier
    cut's on the same edges), returned with the labels as float32 (a few
    megabytes a fusion keeps, precise enough for a start); alpha-expansion moves
    for more, from ``labels`` (or each node's cheapest label), and no flow.
    """
    k = cost.shape[1]
    if k == 2:
        x, flow = _min_cut(cost[:, 0], cost[:, 1], first, second, pair, pair, flow)
        return x.astype(np.int64), flow.astype(np.float32)
    labels = np.argmin(cost, axis=1) if labels is None else labels.copy()
    for move in range(sweeps * k):
        labels = _expand(labels, move % k, cost, first, second, pair)
    return labels, None


def _expand(labels: np.ndarray, alpha: int, cost: np.ndarray, i: np.ndarray, j: np.ndarray,
            pair: np.ndarray) -> np.ndarray:
    """One alpha-expansion move: each node keeps its label (x = 0) or takes alpha (x = 1).

    A Potts edge (i, j) costs E00 = pair [f_i != f_j], E01 = pair [f_i != alpha],
    E10 = pair [alpha != f_j], E11 = 0, which is E00 + (E10 - E00) x_i - E10 x_j
    + (E01 + E10 - E00) [x_i = 0, x_j = 1]; E01 + E10 >= E00 makes the move
    submodular, so one cut finds its best.
    """
    n = labels.size
    fi, fj = labels[i], labels[j]
    e00 = pair * (fi != fj)
    e01 = pair * (fi != alpha)
    e10 = pair * (fj != alpha)
    cost0 = cost[np.arange(n), labels]
    cost1 = cost[:, alpha] + np.bincount(i, e10 - e00, n) - np.bincount(j, e10, n)
    x = _min_cut(cost0, cost1, i, j, e01 + e10 - e00, np.zeros_like(pair))[0]
    return np.where(x, alpha, labels)


def soft_masks(image: np.ndarray, labels: np.ndarray, n_labels: int, *, radius: int = 2,
               eps: float = 1e-3) -> np.ndarray:
    """Soft masks from hard labels: each one-hot map through He et al.'s guided filter.

    The filter (OpenCV-contrib's) is edge-aware: the masks follow the image's
    edges within ``radius`` pixels of a label change and stay 0 or 1 elsewhere,
    so a mask composites without a hard seam at a fraction of Eq. 6.15's cost.

    Returns
    -------
    (H, W, K) ndarray of float32
        Each pixel's values in [0, 1], summing to 1.
    """
    guide = np.ascontiguousarray(image[:, :, :3], dtype=np.float32)
    maps = np.empty((*labels.shape, n_labels), dtype=np.float32)
    for k in range(n_labels - 1):
        maps[:, :, k] = cv2.ximgproc.guidedFilter(guide, (labels == k).astype(np.float32),
                                                  radius, eps)
    # The filter is linear in its input and keeps constants, so the last one-hot map
    # (1 minus the others) filters to 1 minus the others' results: one filter fewer.
    maps[:, :, -1] = 1.0 - _label_sum(maps[:, :, :-1])
    maps = np.clip(maps, 0.0, 1.0)
    return maps / np.maximum(_label_sum(maps)[..., None], 1e-6)


def _label_sum(values: np.ndarray) -> np.ndarray:
    """``values.sum(axis=-1)`` over a few labels, as a sum of the K planes in label order.

    numpy adds fewer than 8 values along an axis in that order too, so the numbers are
    the same (checked for K = 2..7), but its reduction along a short last axis took
    3.5 ms on a 620 x 413 image against 0.2 ms for the planes' sum, on every fusion.
    """
    return functools.reduce(np.add, [values[..., k] for k in range(values.shape[-1])])

