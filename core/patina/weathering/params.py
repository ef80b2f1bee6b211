"""Tuning parameters of the weathering method (thesis chapter 4).

The thesis gives the weathering threshold t = 0.5 (Eq. 4.3) and leaves the
rest to the implementer; the defaults here were chosen on the rusty-machinery
and mossy-bark photographs and are documented field by field.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..specs.weathering import FIELDS, SPEC
from ..validate import check_fields

__all__ = ["WeatheringParameters"]

SCALE_RANGE = (3, 31)  # each extrema window of detail_scales (odd)


@dataclass(frozen=True)
class WeatheringParameters:
    """Parameters of the appearance map, the decomposition and the synthesis.

    Defaults and ranges are those of :data:`patina.specs.weathering.SPEC`
    (docs/parameters.md); ``detail_scales``, a tuple, is the one field of its own.

    Parameters
    ----------
    threshold : float
        The weathering threshold t of Eqs. 4.3-4.5: pixels of degree >= t
        form the binary mask M whose fine shading is the texture source, and
        a pixel gains (Eq. 4.4) or loses (Eq. 4.5) geometric details once
        its degree has moved by at least t.
    luminance_weight : float
        Weight of L against a and b in the Lab distance that places a pixel
        between the least- and the most-weathered colour (§4.1). Below 1 it
        keeps shading from passing for weathering; 0 uses chroma only.
    bins : int
        Degree bins of the appearance map: the reflectance of a degree is the
        mean Lab of the region's pixels in its bin (§4.1).
    detail_scales : tuple of int, default (5,)
        Extrema window sizes k (odd, 3 to 31) of the successive levels of the
        multi-scale decomposition after Subr et al. (Eq. 4.2): the coarse
        features are the smoothed mean after the last level, the fine
        features everything above it.
    smoothness : float
        Reach of the edge-aware envelope interpolation between extrema, in
        multiples of the level's window k.
    neighbourhood : int
        Side of Ashikhmin's square neighbourhood (its causal L-shaped half in
        the first pass).
    passes : int
        Synthesis passes; later passes compare the full neighbourhood.
    spread : float
        Size of the neighbourhood (percent of the region's larger side) over
        which already weathered surroundings speed weathering up (and
        unweathered ones speed deweathering up).
    """

    threshold: float = SPEC["threshold"].default
    luminance_weight: float = SPEC["luminance_weight"].default
    bins: int = SPEC["bins"].default
    detail_scales: tuple[int, ...] = (5,)
    smoothness: float = SPEC["smoothness"].default
    neighbourhood: int = SPEC["neighbourhood"].default
    passes: int = SPEC["passes"].default
    spread: float = SPEC["spread"].default

    def __post_init__(self) -> None:
        check_fields(self, SPEC, FIELDS)
        scales = self.detail_scales
        low, high = SCALE_RANGE
        if (isinstance(scales, str) or not hasattr(scales, "__len__") or not scales
                or any(isinstance(k, bool) or not isinstance(k, int) or not low <= k <= high
                       or k % 2 == 0 for k in scales)):
            raise InputError("detail_scales",
                             f"a non-empty tuple of odd integers in [{low}, {high}]", scales)
        object.__setattr__(self, "detail_scales", tuple(int(k) for k in scales))

