"""The four applications of chapter 6: segmentation, colorization, recoloring and tone.

Each one learns from the strokes (or, with ``method="levin"`` where values
are propagated, interpolates them directly), turns the probability maps into
per-pixel edit values and post-processes those with Eq. 6.15 (§6.4.2:
"the colorized results are then post-processed").
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..image import lab_to_rgb, linear_to_srgb, luminance, rgb_to_lab, srgb_to_linear
from ..progress import Progress, check_progress, report, subrange
from ..specs.propagation import VALUES
from ..validate import as_image, check_number, check_parameters, join_alpha, split_alpha
from .learning import LearningOptions
from .options import EstimationOptions, FusionOptions, SmoothingOptions
from .propagator import Propagator, Segmentation, as_scribbles

__all__ = ["colorize", "propagate_values", "recolor", "segment", "tone"]

_METHOD = VALUES["method"].default


def segment(image: object, scribbles: object, *, method: str = _METHOD, seed: int | None = 0,
            progress: Progress = None, device: str = "auto",
            estimation: EstimationOptions | None = None,
            smoothing: SmoothingOptions | None = None, fusion: FusionOptions | None = None,
            learning: LearningOptions | None = None) -> Segmentation:
    """Soft region masks from colour strokes (DeepProp, §6.3, fused with the image's edges).

    The network's probability maps, with the labels' colour models fitted to
    the labeling (GrabCut's mixtures, :mod:`patina.propagation.colour_model`),
    are the data term of a contrast-sensitive graph cut that keeps the strokes
    (:mod:`patina.propagation.graphcut`), alternated with the colour fits;
    each label keeps only the regions connected to its own strokes
    (:mod:`patina.propagation.connectivity`: stroke each object you want), and
    the labels become soft masks through a guided filter.
    ``fusion=FusionOptions(refine=False)`` gives DeepProp alone: the thesis's
    pipeline, the maps post-processed with Eq. 6.15, and the same connectivity
    (``SmoothingOptions(connected=False)`` leaves it out).

    Parameters
    ----------
    image : array_like, (H, W) or (H, W, C)
        Grey, RGB or RGBA, float in [0, 1] or 8/16-bit, at least 9 x 9. Alpha
        takes no part; ``label_image()`` of the result carries it.
    scribbles : Scribbles, (H, W, 4) array_like or path
        Strokes; each stroke colour is a label.
    method : {"deepprop", "ip", "scm"}
        The DNN, or a baseline: Instant Propagation (Li et al. 2010) or the
        Sparse Control Model (Xu et al. 2013); the baselines take
        ``EstimationOptions.sigma_c`` and ``sigma_s``, their feature weights.
    seed : int or None, default 0
        Same inputs and seed give the same result; None draws a fresh seed,
        recorded in the result's ``seed``.
    progress : callable, optional
        ``progress(fraction, message)``; may raise :class:`patina.Cancelled`.
    device, estimation, smoothing, fusion, learning
        The options of :class:`Propagator`, one frozen dataclass per step
        (:class:`EstimationOptions`, :class:`SmoothingOptions`,
        :class:`FusionOptions`, :class:`LearningOptions`); None: its defaults.

    Returns
    -------
    Segmentation
        ``probabilities`` (H, W, K), ``labels`` (H, W) and ``colors`` (K, 3).

    Raises
    ------
    InputError
        No stroke, strokes of another size, an image under 9 x 9, NaN, a bad option.

    Examples
    --------
    >>> import numpy as np, patina
    >>> image = np.zeros((20, 20, 3), np.float32); image[:, 10:] = 1
    >>> labels = np.full((20, 20), -1, np.int32); labels[5:15, 3] = 0; labels[5:15, 16] = 1
    >>> seg = patina.segment(image, patina.Scribbles.from_labels(labels),
    ...                      learning=patina.propagation.LearningOptions(max_epochs=2))
    >>> seg.labels[10, 0], seg.labels[10, 19]
    (np.int32(0), np.int32(1))
    """
    check_progress(progress)
    propagator = Propagator(image, method=method, seed=seed, device=device,
                            estimation=estimation, smoothing=smoothing, fusion=fusion,
                            learning=learning)
    propagator.fit(scribbles, subrange(progress, 0.0, 0.6))
    return propagator.predict(subrange(progress, 0.6, 1.0))


def propagate_values(image: np.ndarray, scribbles: object, table: np.ndarray, *,
                     method: str = _METHOD, seed: int | None = 0, progress: Progress = None,
                     device: str = "auto", estimation: EstimationOptions | None = None,
                     smoothing: SmoothingOptions | None = None,
                     learning: LearningOptions | None = None) -> np.ndarray:
    """Edit values per pixel from a value per label, post-processed (Eq. 6.15).

    Parameters
    ----------
    image : (H, W, c) ndarray
        The image the strokes are on (its colours guide the propagation).
    table : (K, C) ndarray
        The value of each label.
    method : {"deepprop", "ip", "scm", "levin"}
        ``"levin"`` is Levin et al.'s (2004) interpolation: Eq. 6.15 with its
        data term on the stroke pixels only, values fixed there
        (:meth:`Smoother.interpolate`).
    seed, progress, device, estimation, smoothing, learning
        As in :func:`segment` (values are post-processed, never fused).

    Returns
    -------
    (H, W, C) ndarray of float32
        sum_k z_k table_k, post-processed unless ``SmoothingOptions.postprocess``
        is off.
    """
    method = check_parameters(VALUES, {"method": method})["method"]
    propagator = Propagator(image, method="ip" if method == "levin" else method, seed=seed,
                            device=device, estimation=estimation, smoothing=smoothing,
                            learning=learning)
    strokes = as_scribbles(scribbles, propagator.shape)
    table = np.asarray(table, dtype=np.float64)
    if method == "levin":
        known = strokes.labels >= 0
        values = np.zeros((*propagator.shape, table.shape[1]))
        values[known] = table[strokes.labels[known]]
        out = propagator.smoother.interpolate(values, known,
                                              progress=subrange(progress, 0.2, 1.0))
        report(progress, 1.0, "done")
        return out
    propagator.fit(strokes, subrange(progress, 0.0, 0.6))
    z = propagator.estimate(subrange(progress, 0.6, 0.7))
    values = (z.reshape(-1, z.shape[2]) @ table).reshape(*z.shape[:2], -1)
    if propagator.smoothing.postprocess:
        values = propagator.smoother.solve(values, progress=subrange(progress, 0.7, 1.0))
    report(progress, 1.0, "done")
    return values.astype(np.float32)


def _lab_to_rgb(lab: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        # Out-of-gamut colours are clipped on purpose; scikit-image warns about it.
        warnings.simplefilter("ignore", UserWarning)
        return lab_to_rgb(lab)


def colorize(image: object, scribbles: object, *, method: str = _METHOD,
             seed: int | None = 0, progress: Progress = None, device: str = "auto",
             estimation: EstimationOptions | None = None,
             smoothing: SmoothingOptions | None = None,
             learning: LearningOptions | None = None) -> np.ndarray:
    """Colorize a grey image from colour strokes (§6.4.2).

    Each pixel's a*b* is the probability-weighted a*b* of the stroke colours
    (CIELAB), post-processed with Eq. 6.15; L* is the grey image's.

    Parameters
    ----------
    image : array_like, (H, W), (H, W, 1) or (H, W, 3|4)
        The grey image; colour input is reduced to its luma. An alpha channel
        (RGBA input) passes through untouched.
    scribbles : Scribbles, (H, W, 4) array_like or path
        Colour strokes (for a Levin-style marked image use
        ``patina.read_scribbles(marked=..., like=image)``).
    method : {"deepprop", "ip", "scm", "levin"}
        ``"levin"`` is Levin et al. 2004 (no learning).
    seed : int or None, default 0
        Same inputs and seed give the same result; None draws a fresh seed.
    progress, device, estimation, smoothing, learning
        As in :func:`segment` (values are post-processed, never fused).

    Returns
    -------
    (H, W, 3) or (H, W, 4) ndarray of float32
        sRGB in [0, 1], with the input's alpha when it had one.

    Raises
    ------
    InputError
        See :func:`segment`.
    """
    check_progress(progress)
    color, alpha = split_alpha(as_image(image, "image", min_size=1))
    grey = luminance(color)[:, :, None]
    strokes = as_scribbles(scribbles, grey.shape[:2])
    ab = rgb_to_lab(strokes.colors[None])[0, :, 1:]
    out_ab = propagate_values(grey, strokes, ab, method=method, seed=seed, progress=progress,
                              device=device, estimation=estimation, smoothing=smoothing,
                              learning=learning)
    lightness = rgb_to_lab(grey)[:, :, :1]
    return join_alpha(_lab_to_rgb(np.concatenate([lightness, out_ab], axis=2)), alpha)


def recolor(image: object, scribbles: object, *, method: str = _METHOD, seed: int | None = 0,
            progress: Progress = None, keep: Sequence[int] = (), device: str = "auto",
            estimation: EstimationOptions | None = None,
            smoothing: SmoothingOptions | None = None,
            learning: LearningOptions | None = None) -> np.ndarray:
    """Recolour a colour image from colour strokes, keeping its lightness (§6.4.2).

    Parameters
    ----------
    image : array_like, (H, W, 3) or (H, W, 4)
        RGB or RGBA; alpha passes through untouched.
    method : {"deepprop", "ip", "scm", "levin"}
    keep : sequence of int
        Labels whose regions keep their original colour (a "keep" stroke).
    seed, progress, device, estimation, smoothing, learning
        As in :func:`colorize`.

    Returns
    -------
    ndarray of float32
        The input's shape and channels.

    Raises
    ------
    InputError
        See :func:`segment`; ``keep`` not a list of labels.
    """
    check_progress(progress)
    img = as_image(image, "image", channels=(3, 4))
    color, alpha = split_alpha(img)
    strokes = as_scribbles(scribbles, color.shape[:2])
    if isinstance(keep, str) or not isinstance(keep, Sequence | np.ndarray | set | frozenset):
        raise InputError("keep", "a sequence of labels", keep)
    keep_set = {int(check_number(k, "keep", 0, strokes.n_labels - 1, integer=True))
                for k in keep}
    ab = rgb_to_lab(strokes.colors[None])[0, :, 1:]
    # Columns a, b (zero for kept labels) and the weight of the kept labels.
    table = np.zeros((strokes.n_labels, 3))
    for k in range(strokes.n_labels):
        table[k] = (0.0, 0.0, 1.0) if k in keep_set else (*ab[k], 0.0)
    values = propagate_values(color, strokes, table, method=method, seed=seed,
                              progress=progress, device=device, estimation=estimation,
                              smoothing=smoothing, learning=learning)
    lab = rgb_to_lab(color)
    new_ab = values[:, :, :2] + values[:, :, 2:3] * lab[:, :, 1:]
    out = _lab_to_rgb(np.concatenate([lab[:, :, :1], new_ab], axis=2))
    return join_alpha(out, alpha)


def tone(image: object, scribbles: object, exposure: Sequence[float], *,
         method: str = _METHOD, seed: int | None = 0, progress: Progress = None,
         curves: Sequence[np.ndarray | None] | None = None, device: str = "auto",
         estimation: EstimationOptions | None = None, smoothing: SmoothingOptions | None = None,
         learning: LearningOptions | None = None) -> np.ndarray:
    """Per-region tone adjustment: exposure (and optional curves) propagated from strokes.

    Each label's exposure (in stops) and curve are blended per pixel with the
    post-processed label weights; exposure scales linear light by 2^EV, then
    the curve maps the sRGB values.

    Parameters
    ----------
    image : array_like, (H, W), (H, W, 1|3|4)
        Alpha passes through untouched.
    exposure : sequence of float
        One EV per label, in the range of ``exposure`` in
        :data:`patina.specs.propagation.VALUES` (docs/parameters.md).
    curves : sequence of (M, 2) array_like or None, optional
        Per label, a tone curve as control points (x, y) in [0, 1] with
        increasing x (linear interpolation), or None for the identity.
    method : {"deepprop", "ip", "scm", "levin"}
    seed, progress, device, estimation, smoothing, learning
        As in :func:`colorize`.

    Returns
    -------
    ndarray of float32, the input's shape

    Raises
    ------
    InputError
        See :func:`segment`; not one exposure (or curve) per label; a bad curve.
    """
    check_progress(progress)
    img = as_image(image, "image")
    color, alpha = split_alpha(img)
    strokes = as_scribbles(scribbles, color.shape[:2])
    k = strokes.n_labels
    try:
        ev = [float(check_parameters(VALUES, {"exposure": v})["exposure"]) for v in exposure]
    except TypeError:
        raise InputError("exposure", "a sequence of EV values, one per label", exposure) from None
    if len(ev) != k:
        raise InputError("exposure", f"{k} values (one per stroke label)", exposure)
    curve_points = _check_curves(curves, k)
    weights = propagate_values(color, strokes, np.eye(k), method=method, seed=seed,
                               progress=progress, device=device, estimation=estimation,
                              smoothing=smoothing, learning=learning)
    gain = np.exp2(weights @ np.asarray(ev, dtype=np.float32))[:, :, None]
    exposed = linear_to_srgb(np.clip(srgb_to_linear(color) * gain, 0.0, 1.0))
    if curve_points is not None:
        mapped = np.zeros_like(exposed)
        for label, points in enumerate(curve_points):
            curve = exposed if points is None else np.interp(exposed, points[:, 0], points[:, 1])
            mapped += weights[:, :, label:label + 1] * curve
        exposed = np.clip(mapped, 0.0, 1.0).astype(np.float32)
    return join_alpha(exposed, alpha)


def _check_curves(curves: object, k: int) -> list[np.ndarray | None] | None:
    if curves is None:
        return None
    if len(curves) != k:
        raise InputError("curves", f"{k} curves (one per stroke label, None for identity)", curves)
    checked = []
    for curve in curves:
        if curve is None:
            checked.append(None)
            continue
        points = np.asarray(curve, dtype=np.float64)
        if (points.ndim != 2 or points.shape[1] != 2 or len(points) < 2
                or not np.all(np.isfinite(points)) or points.min() < 0 or points.max() > 1
                or np.any(np.diff(points[:, 0]) <= 0)):
            raise InputError("curves", "M x 2 control points in [0, 1] with increasing x", curve)
        checked.append(points)
    return checked
