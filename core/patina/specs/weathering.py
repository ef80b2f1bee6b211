"""The parameters of weathering with geometric details (thesis chapter 4).

:data:`SPEC`: :func:`patina.weather` and :func:`patina.deweather` (``patina weather``,
``deweather``; Weather, Deweather, Weathering Brush) and the fields of
``WeatheringParameters``; :data:`TRANSFER`: :func:`patina.weathering_transfer`
(``patina weather-transfer``, Weathering Transfer), whose amount starts at 0. The
thesis gives t = 0.5 (Eq. 4.3) and leaves the rest to the implementer; the
defaults were chosen on the rusty-machinery and mossy-bark photographs.
"""

from __future__ import annotations

from dataclasses import replace

from . import Parameter, Spec

_AMOUNT = Parameter("amount", "float", 0.5, 0.0, 1.0, label="Amount", metavar="T",
                    symbol="§4.1", help="Weathering time: 0 leaves the image as it is, 1 "
                    "weathers (or deweathers) every pixel fully where K_w = 1.")
_DETAILS = Parameter("geometric_details", "bool", True, label="Geometric details",
                     cli="--no-details",
                     help="Add (or smooth away) the weathered surface's fine shading; off: "
                     "reflectance only (Bandeira and Walter).")

#: The fields of ``WeatheringParameters`` (the tuning of the maps and the synthesis).
FIELDS = ("threshold", "luminance_weight", "bins", "smoothness", "neighbourhood", "passes",
          "spread")

SPEC = Spec("weather", "Weather and deweather (`patina.weather`, `patina.deweather`, "
            "`patina weather`, `patina deweather`, Weather, Deweather, Weathering Brush)", (
    _AMOUNT,
    _DETAILS,
    Parameter("threshold", "float", 0.5, 0.0, 1.0, low_open=True, label="Threshold",
              metavar="T", symbol="t, Eqs. 4.3-4.5",
              help="Weathering threshold: pixels of degree >= t are the texture source, and a "
              "pixel gains or loses geometric details once its degree has moved by t."),
    Parameter("luminance_weight", "float", 0.5, 0.0, 1.0, cli="", label="Luminance weight",
              symbol="§4.1", help="Weight of L against a and b in the Lab distance that "
              "places a pixel between the least- and the most-weathered colour."),
    Parameter("bins", "int", 64, 4, 1024, cli="", label="Degree bins", symbol="§4.1",
              help="Degree bins of the appearance map."),
    Parameter("smoothness", "float", 1.0, 0.0, 100.0, low_open=True, cli="", label="Smoothness",
              symbol="Eq. 4.2", help="Reach of the edge-aware envelope interpolation between "
              "extrema, in multiples of the level's window."),
    Parameter("neighbourhood", "int", 5, 3, 15, odd=True, unit="px", cli="",
              label="Neighbourhood",
              help="Side of Ashikhmin's square neighbourhood in the synthesis."),
    Parameter("passes", "int", 1, 1, 4, cli="", label="Synthesis passes",
              help="Synthesis passes; later passes compare the full neighbourhood."),
    Parameter("spread", "float", 4.0, 1.0, 200.0, unit="%", cli="", label="Spread",
              help="Size of the neighbourhood, in percent of the region's larger side, over "
              "which weathered surroundings speed weathering up."),
))

TRANSFER = Spec("weathering_transfer", "Weathering transfer (`patina.weathering_transfer`, "
                "`patina weather-transfer`, Weathering Transfer)", (
    replace(_AMOUNT, default=0.0, help="Weathering time added to the exemplar's pattern of "
            "weathering."),
    _DETAILS,
))

SPECS = (SPEC, TRANSFER)
#: The default of ``geometric_details`` (every signature's).
DETAILS = SPEC["geometric_details"].default
