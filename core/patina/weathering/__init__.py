"""Example-based weathering with geometric details (thesis chapter 4).

From a least- and a most-weathered sample inside a region, each pixel gets a
weathering degree and the region an appearance map (after Bandeira and
Walter, §4.1); the luminance splits into reflectance and shading
(Eq. 4.1). The shading's fine features (Eq. 4.2, after Subr et al.) are
synthesised over the region from its weathered pixels (Eq. 4.3, Ashikhmin),
and added where weathering progresses (Eq. 4.4) or replaced by smooth ones
where it recedes (Eq. 4.5), so rust and moss bring their roughness with
them. :func:`weathering_transfer` takes the weathering of another image
(§4.3); :class:`WeatheringSession` keeps the preprocessing for brush dabs
and new amounts (§4.4).

- :mod:`.appearance`: degrees, the appearance map and the shading split (§4.1).
- :mod:`.decompose`: the multi-scale shading decomposition (§4.2.1, Eq. 4.2).
- :mod:`.synthesis`: Ashikhmin's texture synthesis over a region (§4.2.2).
- :mod:`.render`: degree evolution and the de/weathered image (Eqs. 4.4-4.5).
- :mod:`.session`: :class:`WeatheringSession`, preprocessing kept for new amounts.
- :mod:`.params`: :class:`WeatheringParameters` (from :mod:`patina.specs.weathering`).
"""

from __future__ import annotations

from ..progress import Progress, report, subrange
from ..specs.weathering import DETAILS, SPEC, TRANSFER
from ..validate import check_options
from .params import WeatheringParameters
from .session import WeatheringResult, WeatheringSession

__all__ = ["WeatheringParameters", "WeatheringResult", "WeatheringSession", "deweather",
           "weather", "weathering_transfer"]


def weather(image: object, roi: object, least: object, most: object, *,
            amount: float = SPEC["amount"].default,
            brush: object = None, geometric_details: bool = DETAILS,
            sample_rect: object = "auto", params: WeatheringParameters | None = None,
            threshold: float | None = None, luminance_weight: float | None = None,
            bins: int | None = None, detail_scales: tuple[int, ...] | None = None,
            smoothness: float | None = None, neighbourhood: int | None = None,
            passes: int | None = None, spread: float | None = None,
            seed: int | None = 0, progress: Progress = None) -> WeatheringResult:
    """Weather a region of a photograph, with geometric details (§4.2.3).

    Parameters
    ----------
    image : (H, W, 3) or (H, W, 4) array_like
        The photograph, float in [0, 1] or 8/16-bit integers. Not modified.
    roi : (H, W) array_like in [0, 1]
        The region of interest (pixels > 0; the value blends the result in).
    least, most : point (x, y), (N, 2) stroke or (H, W) stroke mask
        The least- and most-weathered samples, inside ``roi``.
    amount : float
        Weathering time; 0 returns the input, 1 fully weathers every pixel
        where K_w = 1.
    brush : (H, W) array_like in [0, 1], optional
        Painted weathering factor K_w (white = full speed); default 1 (see
        :meth:`WeatheringSession.set_amount` for a surface of two materials).
    geometric_details : bool
        False gives Bandeira and Walter's reflectance-only result.
    sample_rect, params, seed, progress
        See :class:`WeatheringSession`.
    threshold, luminance_weight, bins, detail_scales, smoothness, neighbourhood, passes, \
spread
        The fields of :class:`WeatheringParameters`; each one given overrides
        that field of ``params`` (None keeps it).

    The defaults and ranges of ``amount`` and the fields are those of
    :mod:`patina.specs.weathering` (docs/parameters.md).

    Returns
    -------
    WeatheringResult

    Raises
    ------
    InputError
        An empty region, a sample outside it, the same colour picked twice,
        or another bad argument.

    Examples
    --------
    >>> import numpy as np, patina
    >>> plate = np.zeros((32, 32, 3), np.float32); plate[:] = (0.2, 0.4, 0.2)
    >>> plate[:, 24:] = (0.5, 0.25, 0.1)
    >>> roi = np.ones((32, 32), np.float32)
    >>> out = patina.weather(plate, roi, (4, 16), (28, 16), amount=1.0)
    >>> bool(out.degree.min() == 1.0), bool(np.abs(out.image[16, 4] - plate[16, 28]).max() < 0.02)
    (True, True)
    """
    params = _parameters(params, threshold, luminance_weight, bins, detail_scales, smoothness,
                         neighbourhood, passes, spread)
    session = WeatheringSession(image, roi, least, most, geometric_details=geometric_details,
                                sample_rect=sample_rect, params=params, seed=seed,
                                progress=subrange(progress, 0.0, 0.95))
    return _finish(session, amount, "weather", brush, progress)


def deweather(image: object, roi: object, least: object, most: object, *,
              amount: float = SPEC["amount"].default,
              brush: object = None, geometric_details: bool = DETAILS,
              sample_rect: object = "auto", params: WeatheringParameters | None = None,
              threshold: float | None = None, luminance_weight: float | None = None,
              bins: int | None = None, detail_scales: tuple[int, ...] | None = None,
              smoothness: float | None = None, neighbourhood: int | None = None,
              passes: int | None = None, spread: float | None = None,
              seed: int | None = 0, progress: Progress = None) -> WeatheringResult:
    """Deweather a region: degrees fall and weathered roughness is smoothed (§4.2.4, Eq. 4.5).

    The arguments are those of :func:`weather`; ``amount = 1`` takes every
    pixel with K_w = 1 to degree 0, and the fine shading of pixels whose
    degree fell by the threshold or more is synthesised from the region's
    unweathered pixels (M' = 1 - M).

    Examples
    --------
    >>> import numpy as np, patina
    >>> plate = np.zeros((32, 32, 3), np.float32); plate[:] = (0.2, 0.4, 0.2)
    >>> plate[:, 24:] = (0.5, 0.25, 0.1)
    >>> out = patina.deweather(plate, np.ones((32, 32)), (4, 16), (28, 16), amount=1.0)
    >>> bool(out.degree.max() == 0.0), bool(np.abs(out.image[16, 28] - plate[16, 4]).max() < 0.02)
    (True, True)
    """
    params = _parameters(params, threshold, luminance_weight, bins, detail_scales, smoothness,
                         neighbourhood, passes, spread)
    session = WeatheringSession(image, roi, least, most, geometric_details=geometric_details,
                                sample_rect=sample_rect, params=params, seed=seed,
                                progress=subrange(progress, 0.0, 0.95))
    return _finish(session, amount, "deweather", brush, progress)


def weathering_transfer(image: object, roi: object, exemplar: object, exemplar_roi: object,
                        exemplar_least: object, exemplar_most: object, *,
                        least: object = None, most: object = None,
                        amount: float = TRANSFER["amount"].default,
                        synthesize_degree: bool | None = None, brush: object = None,
                        geometric_details: bool = DETAILS, sample_rect: object = "auto",
                        params: WeatheringParameters | None = None,
                        threshold: float | None = None, luminance_weight: float | None = None,
                        bins: int | None = None, detail_scales: tuple[int, ...] | None = None,
                        smoothness: float | None = None, neighbourhood: int | None = None,
                        passes: int | None = None, spread: float | None = None,
                        seed: int | None = 0, progress: Progress = None) -> WeatheringResult:
    """Weather a target object with another image's weathering (§4.3).

    The exemplar's region is analysed like :func:`weather`'s (its degree and
    appearance maps, fine shading and mask M); its fine shading is
    synthesised over the target's region from its M = 1 pixels, and the
    target's pixels take the exemplar's appearance at their new degree in
    proportion to how far they have weathered.

    Parameters
    ----------
    image, roi : the target photograph and its region of interest
    exemplar, exemplar_roi : the source of the weathering and its region
    exemplar_least, exemplar_most : samples in the exemplar (as in :func:`weather`)
    least, most : samples in the target, optional
        The target's own degree map; without them the target counts as
        unweathered (degree 0).
    amount : float
        Weathering time added on top of the initial degrees.
    synthesize_degree : bool, optional
        Use the exemplar's degree map, synthesised (Ashikhmin) to the
        target's region, as the initial degree map. Default: True when the
        target has no samples.
    brush, geometric_details, sample_rect, params, threshold, ..., spread, seed, progress
        As in :func:`weather` (the sampling rectangle is in exemplar pixels).

    Returns
    -------
    WeatheringResult
        ``initial_degree`` is the target's own (0 without samples); ``degree``
        the degrees it was weathered to.

    Raises
    ------
    InputError
        As :func:`weather`, for the target and the exemplar; one target
        sample without the other.

    Examples
    --------
    >>> import numpy as np, patina
    >>> plate = np.zeros((32, 32, 3), np.float32); plate[:] = (0.2, 0.4, 0.2)
    >>> plate[:, 24:] = (0.5, 0.25, 0.1)
    >>> bowl = np.full((20, 20, 3), (0.9, 0.4, 0.1), np.float32)
    >>> out = patina.weathering_transfer(bowl, np.ones((20, 20)), plate, np.ones((32, 32)),
    ...                                  (4, 16), (28, 16), amount=1.0)
    >>> bool(np.abs(out.image[10, 10] - plate[16, 28]).max() < 0.05)
    True
    """
    session = WeatheringSession.transfer(
        image, roi, exemplar, exemplar_roi, exemplar_least, exemplar_most, least=least,
        most=most, synthesize_degree=synthesize_degree, geometric_details=geometric_details,
        sample_rect=sample_rect, params=_parameters(
            params, threshold, luminance_weight, bins, detail_scales, smoothness, neighbourhood,
            passes, spread), seed=seed, progress=subrange(progress, 0.0, 0.95))
    return _finish(session, amount, "weather", brush, progress)


def _parameters(params: object, threshold: object, luminance_weight: object, bins: object,
                detail_scales: object, smoothness: object, neighbourhood: object, passes: object,
                spread: object) -> WeatheringParameters:
    """``params`` with the fields given as keywords replaced (the shared helper)."""
    return check_options(WeatheringParameters, params, "params", {
        "threshold": threshold, "luminance_weight": luminance_weight, "bins": bins,
        "detail_scales": detail_scales, "smoothness": smoothness,
        "neighbourhood": neighbourhood, "passes": passes, "spread": spread})


def _finish(session: WeatheringSession, amount: float, mode: str, brush: object,
            progress: Progress) -> WeatheringResult:
    """The one edit of a one-shot call, after the session's preprocessing."""
    session.set_amount(amount, mode=mode, brush=brush)
    report(progress, 1.0, "done")
    return session.result()


