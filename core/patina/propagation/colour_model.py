"""The labels' colour models, a second data term of the graph-cut fusion (not in the thesis).

The network's maps are confident far from the strokes where they extrapolate:
a part of the object whose colour no stroke covers (an ocelot's white chest
and head from a stroke on its back) comes out as background at p ~ 1e-4, and
the fusion's cut, whose data term is -ln p alone, cannot recover it. GrabCut
(Rother, Kolmogorov and Blake 2004, §3) labels such parts from colour alone: a
Gaussian mixture per label fitted to the current labeling, alternated with a
cut. Here both are combined, the network's term tempered:

    D_i(k) = w (-ln p_i(k)) - ln GMM_k(I_i) + ln max_j GMM_j(I_i)

(the last term only shifts each pixel's costs; w = 0.3). The mixtures are fitted
to a labeling (strokes included), the cut is repeated with D, and the two steps
alternate as GrabCut's do. D goes to :func:`.graphcut.fuse_labels` as the maps
exp(-D) normalised per pixel, so the fusion's probability floor caps it as it
caps -ln p.

Where the alternation starts decides where it ends: a part that no stroke
covers and whose colours are ambiguous (a jacket below a stroked face, an
ocelot's head in the rock's colours) keeps the label it starts with. A fresh
fusion starts as GrabCut does (§3.1 of Rother et al.): every unstroked pixel
the background's (the label the network gives most of the image's border,
which GrabCut's rectangle leaves out), then colour-only cuts, GrabCut's own
iterations, so that a label grows from its strokes only as far as its colours
carry it. On GrabCut-50 with the benchmark's strokes, starting from the
network's cut instead left 3 of 50 images more than 0.10 F1 below cv2.grabCut
(0 with this start, seeds 0, 1, 2) at the same mean F1. An update resumes from
the last fusion's labels (the edited strokes on them), in the basin GrabCut's
start chose, at a tenth of a fresh start's time: with one stroke added there,
F1 0.890 and 0.994 of the pixels labelled as a fresh fit labels them, against
0.876 and 0.975 when it started from the network's cut.

The mixture of a label is GrabCut's: five components, found by k-means
(OpenCV's) on a seeded sample of at most 4,000 of the label's pixels, each a
full-covariance Gaussian of its members weighted by their share.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.special import logsumexp

from ..progress import Progress, subrange
from ..specs.propagation import SPEC
from .graphcut import _FLOOR, Fusion, _label_sum, data_costs

__all__ = ["Palette", "colour_costs", "fuse_with_colour"]

_COMPONENTS = 5  # GrabCut's
_SAMPLES = 4000  # pixels per label that fit its mixture
_RIDGE = 1e-4  # added to each covariance's diagonal: a flat region's is singular
_LEVELS = 63  # colour quantisation of the mixtures' evaluation
_KMEANS = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 10, 1e-4)


@dataclass(frozen=True)
class Palette:
    """An image's pixels and their colours quantised to 1/63, made once per image.

    The mixtures are evaluated once per colour present (an error of at most 0.004
    per channel against a component's standard deviation of at least 0.01): tens
    of thousands of colours instead of every pixel. Each fit of the same image
    reuses the quantisation.

    Attributes
    ----------
    pixels : (H W, C) ndarray of float64
        The image's colours.
    colours : (M, C) ndarray of float64
        The quantised colours present.
    index : (H W,) ndarray of int64
        Each pixel's row in ``colours``.
    """

    pixels: np.ndarray
    colours: np.ndarray
    index: np.ndarray

    @classmethod
    def from_image(cls, image: np.ndarray) -> Palette:
        """The palette of ``image`` ((H, W, C) in [0, 1])."""
        pixels = image.reshape(-1, image.shape[2]).astype(np.float64)
        grid = (_LEVELS + 1,) * pixels.shape[1]
        code = np.ravel_multi_index(tuple(np.rint(pixels * _LEVELS).astype(np.int64).T), grid)
        counts = np.bincount(code, minlength=(_LEVELS + 1) ** pixels.shape[1])
        present = np.flatnonzero(counts)
        colours = np.stack(np.unravel_index(present, grid), axis=1) / _LEVELS
        row = np.cumsum(counts > 0) - 1  # each present code's row in colours
        return cls(pixels, colours, row[code])


def colour_costs(image: np.ndarray | Palette, labels: np.ndarray, n_labels: int, *,
                 rng: np.random.Generator, components: int = _COMPONENTS,
                 samples: int = _SAMPLES) -> np.ndarray:
    """-ln GMM_k(I_i) per pixel and label, each label's mixture fitted to its pixels.

    Parameters
    ----------
    image : (H, W, C) ndarray or Palette
        Colours in [0, 1], or their :class:`Palette` (kept by a caller that fits
        the same image again).
    labels : (H, W) ndarray of int
        The labeling the mixtures are fitted to (0..n_labels-1); each label
        needs at least one pixel.
    n_labels : int
        K.
    rng : numpy.random.Generator
        Draws the pixels each mixture is fitted to and k-means' first centres.
    components, samples : int
        Components per mixture; pixels per label that fit it.

    Returns
    -------
    (H W, K) ndarray of float64
        Each row shifted so that its smallest cost is 0.
    """
    palette = image if isinstance(image, Palette) else Palette.from_image(image)
    flat = labels.ravel()
    cost = np.empty((len(palette.colours), n_labels))
    for k in range(n_labels):
        members = np.flatnonzero(flat == k)
        if len(members) > samples:
            members = rng.choice(members, samples, replace=False)
        cost[:, k] = -_log_mixture(palette.colours, palette.pixels[members], components, rng)
    cost -= _row_min(cost)
    # np.take, not cost[palette.index]: the same rows, a tenth of the time (2.4 ms a call at
    # 620 x 413; numpy's fancy indexing is slow on rows of a few values).
    return np.take(cost, palette.index, axis=0)


def _row_min(values: np.ndarray) -> np.ndarray:
    """``values.min(axis=1, keepdims=True)`` for (N, K) ``values``, as a minimum of the K
    columns: the same numbers, several times faster for a few labels than numpy's
    reduction along short rows."""
    return np.minimum.reduce(list(values.T))[:, None]


def _log_mixture(colours: np.ndarray, fit: np.ndarray, components: int,
                 rng: np.random.Generator) -> np.ndarray:
    """ln of the density, at ``colours``, of a Gaussian mixture fitted to ``fit`` as GrabCut's."""
    m = max(1, min(components, len(fit) // 10))
    sample = fit.astype(np.float32)
    # Seeded first centres (OpenCV's own k-means++ draws from its global RNG).
    centres = sample[rng.choice(len(sample), m, replace=False)]
    start = np.argmin(((sample[:, None] - centres[None]) ** 2).sum(axis=2), axis=1)
    _, assign, _ = cv2.kmeans(sample, m, start.astype(np.int32).reshape(-1, 1), _KMEANS, 1,
                              cv2.KMEANS_USE_INITIAL_LABELS)
    assign = assign.ravel()
    logs = []
    dims = colours.shape[1]
    for j in range(m):
        group = fit[assign == j]
        if not len(group):
            continue
        spread = np.atleast_2d(np.cov(group.T)) if len(group) > 1 else np.zeros((dims, dims))
        covariance = spread + _RIDGE * np.eye(dims)
        chol = np.linalg.cholesky(covariance)
        y = (colours - group.mean(axis=0)) @ np.linalg.inv(chol).T
        logs.append(np.log(len(group) / len(fit)) - 0.5 * np.einsum("ij,ij->i", y, y)
                    - np.log(np.diag(chol)).sum() - 0.5 * dims * np.log(2 * np.pi))
    return logsumexp(np.stack(logs), axis=0)


def fuse_with_colour(image: np.ndarray | Palette, probabilities: np.ndarray, strokes: np.ndarray,
                     fuse: Callable[..., Fusion], *,
                     iterations: int = SPEC["colour_iterations"].default,
                     network_weight: float = SPEC["network_weight"].default,
                     start: Callable[..., Fusion] | None = None,
                     start_iterations: int = 0, start_from_maps: bool = False,
                     start_maps: np.ndarray | None = None,
                     previous: Fusion | None = None, rng: np.random.Generator,
                     progress: Progress = None) -> Fusion:
    """The fusion of ``probabilities`` alternated with the labels' colour models (module doc).

    Parameters
    ----------
    image : (H, W, C) ndarray or Palette
        The image at the fusion's size, or its :class:`Palette`.
    probabilities : (H, W, K) ndarray
        The network's maps.
    strokes : (H, W) ndarray of int32
        Stroke labels, -1 off the strokes.
    fuse : callable
        ``fuse(maps, cost=..., previous=..., progress=...)`` -> Fusion:
        :func:`.graphcut.fuse_labels` with its graph, strokes and options bound.
    iterations : int
        Colour fits, each followed by a cut with D; 0 is the network's term alone.
    network_weight : float
        w, the network's term's weight against the colour term.
    start : callable, optional
        Like ``fuse``: the cuts of GrabCut's start (the colour term alone), ``fuse``
        itself when not given.
    start_iterations : int
        Colour-only cuts from GrabCut's start before the first cut with D, in a
        fresh fusion (no ``previous``); 0 starts the colour models from the
        network's cut instead (fresh, or resumed from ``previous``).
    start_from_maps : bool
        GrabCut's start gives every unstroked pixel its most probable label in
        ``probabilities`` instead of the background's (with a learned encoder's masks
        in the maps, :mod:`.encoder`: a start from its mask).
    start_maps : (H, W, K) ndarray, optional
        The maps whose most probable labels start it, instead of ``probabilities``.
    previous : Fusion, optional
        The last fusion of this image (an update's): with ``start_iterations``
        the colour models start from its labels (the strokes on them), without
        from the network's cut resumed from it; each cut reuses the one before
        it away from where labels changed.
    rng : numpy.random.Generator
        Seeds the colour fits.
    progress : callable, optional
        ``progress(fraction, message)``, once per cut.

    Returns
    -------
    Fusion
        The last cut's; its ``probabilities`` are the maps its data term came from.
    """
    palette = image if isinstance(image, Palette) else Palette.from_image(image)
    network = data_costs(probabilities)
    k = probabilities.shape[2]
    colour_start = iterations > 0 and start_iterations > 0
    labels = None
    if previous is None and colour_start:
        # GrabCut's start: the strokes, every other pixel the background's. A label
        # whose strokes the fusion's grid lost has no colours to fit: no such start.
        labels = np.where(strokes >= 0, strokes, np.argmax(
            probabilities if start_maps is None else start_maps, axis=2)
            if start_from_maps else _background(probabilities))
        if not _all_present(labels, k):
            labels = None
    grabcut = labels is not None
    steps = iterations + (start_iterations if grabcut else 1)
    if grabcut:
        fusion = None
        for step in range(start_iterations):
            maps, cost = _colour_maps(colour_costs(palette, labels, k, rng=rng))
            fusion = (start or fuse)(maps.reshape(probabilities.shape), cost=cost,
                                     previous=fusion, progress=subrange(
                                         progress, step / steps, (step + 1) / steps))
            labels = np.where(strokes >= 0, strokes, fusion.labels)
        fusion = None  # the first cut with D is a fresh one (not a grid cut's resumption)
    elif previous is not None and colour_start:
        # An update resumes where the last fusion ended, in the basin GrabCut's start chose
        # (the network's cut first would undo that choice: module doc).
        steps = iterations
        fusion = previous
        labels = np.where(strokes >= 0, strokes, previous.labels)
    else:
        fusion = fuse(probabilities, cost=network, previous=previous,
                      progress=subrange(progress, 0.0, 1 / steps))
        labels = np.where(strokes >= 0, strokes, fusion.labels)
    for step in range(steps - iterations, steps):
        if not _all_present(labels, k):
            break  # a label the cut removed everywhere has no colours to fit
        # In place where it can be: each new (H W, K) array pays its page faults.
        data = colour_costs(palette, labels, k, rng=rng)
        data += network_weight * network
        maps, cost = _colour_maps(data)
        fusion = fuse(maps.reshape(probabilities.shape), cost=cost, previous=fusion,
                      progress=subrange(progress, step / steps, (step + 1) / steps))
        labels = np.where(strokes >= 0, strokes, fusion.labels)
    return fusion


def _colour_maps(data: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The maps exp(-D) normalised per pixel, and their data term (-ln of them, capped as
    :func:`.graphcut.data_costs` caps -ln p), from D ((H W, K), overwritten)."""
    data -= _row_min(data)
    maps = np.negative(data)
    np.exp(maps, out=maps)
    total = _label_sum(maps)[:, None]
    maps /= total
    # From D itself: a log of one plane instead of one per label, and no clip.
    data += np.log(total)
    return maps, np.minimum(data, -np.log(_FLOOR), out=data)


def _all_present(labels: np.ndarray, k: int) -> bool:
    return bool((np.bincount(labels.ravel(), minlength=k) > 0).all())


def _background(probabilities: np.ndarray) -> int:
    """The label the maps give most of the image's border pixels."""
    border = np.concatenate([probabilities[0], probabilities[-1], probabilities[1:-1, 0],
                             probabilities[1:-1, -1]])  # (border pixels, K): no argmax inside
    return int(np.bincount(np.argmax(border, axis=1),
                           minlength=probabilities.shape[2]).argmax())
