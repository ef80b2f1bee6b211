"""Tuning parameters of the weathering method (thesis chapter 4).

The thesis gives the weathering threshold t = 0.5 (Eq. 4.3) and leaves the
rest to the implementer; the defaults here were chosen on the rusty-machinery
and mossy-bark photographs and are documented field by field.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields

from ..errors import InputError
from ..specs.weathering import FIELDS, SPEC
from ..validate import check_parameters

__all__ = ["RANGES", "WeatheringParameters", "parameters"]

# name -> (low, high) of each numeric field, from the spec (where the open ends are).
RANGES: dict[str, tuple[float, float]] = {name: (SPEC[name].low, SPEC[name].high)
                                          for name in FIELDS}
SCALE_RANGE = (3, 31)  # each extrema window of detail_scales (odd)


@dataclass(frozen=True)
class WeatheringParameters:
    """Parameters of the appearance map, the decomposition and the synthesis.

    Parameters
    ----------
    threshold : float, in (0, 1], default 0.5
        The weathering threshold t of Eqs. 4.3-4.5: pixels of degree >= t
        form the binary mask M whose fine shading is the texture source, and
        a pixel gains (Eq. 4.4) or loses (Eq. 4.5) geometric details once
        its degree has moved by at least t.
    luminance_weight : float, in [0, 1], default 0.5
        Weight of L against a and b in the Lab distance that places a pixel
        between the least- and the most-weathered colour (§4.1). Below 1 it
        keeps shading from passing for weathering; 0 uses chroma only.
    bins : int, in [4, 1024], default 64
        Degree bins of the appearance map: the reflectance of a degree is the
        mean Lab of the region's pixels in its bin (§4.1).
    detail_scales : tuple of int, default (5,)
        Extrema window sizes k (odd, 3 to 31) of the successive levels of the
        multi-scale decomposition after Subr et al. (Eq. 4.2): the coarse
        features are the smoothed mean after the last level, the fine
        features everything above it.
    smoothness : float, in (0, 100], default 1
        Reach of the edge-aware envelope interpolation between extrema, in
        multiples of the level's window k.
    neighbourhood : int, in [3, 15], odd, default 5
        Side of Ashikhmin's square neighbourhood (its causal L-shaped half in
        the first pass).
    passes : int, in [1, 4], default 1
        Synthesis passes; later passes compare the full neighbourhood.
    spread : float, in [1, 200], default 4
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
        checked = check_parameters(SPEC, {name: getattr(self, name) for name in FIELDS})
        for name, value in checked.items():
            object.__setattr__(self, name, value)
        scales = self.detail_scales
        low, high = SCALE_RANGE
        if (isinstance(scales, str) or not hasattr(scales, "__len__") or not scales
                or any(isinstance(k, bool) or not isinstance(k, int) or not low <= k <= high
                       or k % 2 == 0 for k in scales)):
            raise InputError("detail_scales",
                             f"a non-empty tuple of odd integers in [{low}, {high}]", scales)
        object.__setattr__(self, "detail_scales", tuple(int(k) for k in scales))


def parameters(params: object, fields_given: dict[str, object]) -> WeatheringParameters:
    """``params`` (default: the defaults) with the fields given as keywords replaced.

    ``fields_given`` maps field names to values, None meaning "keep"; an
    unknown name raises :class:`InputError`.
    """
    if params is None:
        params = WeatheringParameters()
    elif not isinstance(params, WeatheringParameters):
        raise InputError("params", "a WeatheringParameters or None", params)
    names = {f.name for f in fields(WeatheringParameters)}
    for name in fields_given:
        if name not in names:
            raise InputError(name, "a field of WeatheringParameters (" + ", ".join(sorted(names))
                             + ")", fields_given[name], "unknown keyword")
    given = {k: v for k, v in fields_given.items() if v is not None}
    return dataclasses.replace(params, **given) if given else params
