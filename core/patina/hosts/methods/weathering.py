"""The weathering jobs (thesis chapter 4): weather, deweather, transfer and the brush.

The selection is the region of interest (one material); the path named
``weathering`` gives the least- then the most-weathered point. The
decomposition and synthesis of a region are kept in the job's session, so
running a job again on the same layer, selection and points (a new amount, a
repainted ``brush`` layer) skips the preprocessing.
"""

from __future__ import annotations

from dataclasses import replace

from ...specs.weathering import SPEC, TRANSFER
from ...weathering import weathering_transfer
from ..jobs import IMAGE, SEED, Input, Job, Output, Param, register
from . import host_param

REGION = Input("region", help="the selection: the region to work on, one material")
POINTS = Input("point_pair", "weathering",
               help="a path of two points: the least, then the most weathered")
DETAILS = host_param(SPEC["geometric_details"])
MODES = (("weather", "Weather"), ("deweather", "Deweather"))


def _amount(text: str) -> Param:
    """The spec's amount, with what it does in this job as the tooltip."""
    return host_param(replace(SPEC["amount"], help=text))


def _layer(name: str) -> Output:
    # The core's result is the whole layer (unchanged outside the region): normal blend.
    return Output("layer", name, blend="normal", space="perceptual")


def _session(session: dict, inputs: dict, params: dict, progress):
    """The session's WeatheringSession of these inputs (a new one when any changed)."""
    from ...progress import subrange
    from ...weathering import WeatheringSession
    from ..run import fingerprint

    image, region, points = inputs["image"], inputs["region"], inputs["weathering"]
    key = (fingerprint(image, region, points), params["geometric_details"], params["seed"])
    if session.get("key") != key:
        session.clear()
        session["weathering"] = WeatheringSession(
            image, region, points[0], points[1], geometric_details=params["geometric_details"],
            seed=params["seed"], progress=subrange(progress, 0.0, 0.9))
        session["key"] = key
    return session["weathering"]


WEATHERED = _layer("Patina weathered")


@register(Job(
    "weather", "Weather",
    "Weathers the selected region (thesis chapter 4): each pixel's weathering degree lies "
    "between the least- and the most-weathered point of the path 'weathering'; the degrees "
    "rise by the amount, the colours follow the region's own appearance map and the "
    "weathered surface's fine shading (rust, moss) is added where weathering progresses.",
    inputs=(IMAGE, REGION, POINTS),
    params=(_amount("Weathering time: 0 leaves the layer as it is, 1 weathers every pixel "
                    "fully."), DETAILS, SEED),
    outputs=(WEATHERED,),
    preview="session", command="weather",
))
def weather_job(inputs, params, session, progress):
    state = _session(session, inputs, params, progress)
    return {WEATHERED.name: state.set_amount(params["amount"], mode="weather")}


DEWEATHERED = _layer("Patina deweathered")


@register(Job(
    "deweather", "Deweather",
    "Deweathers the selected region (thesis chapter 4): the weathering degrees between the "
    "points of the path 'weathering' fall by the amount, the colours return to the least "
    "weathered ones and the weathered surface's roughness is smoothed away.",
    inputs=(IMAGE, REGION, POINTS),
    params=(_amount("Time going back: 1 takes every pixel to the least weathered state."),
            DETAILS, SEED),
    outputs=(DEWEATHERED,),
    preview="session", command="deweather",
))
def deweather_job(inputs, params, session, progress):
    state = _session(session, inputs, params, progress)
    return {DEWEATHERED.name: state.set_amount(params["amount"], mode="deweather")}


BRUSHED = _layer("Patina weathering brush")


@register(Job(
    "weathering_brush", "Weathering Brush",
    "De/weathers the selected region where the layer 'brush' is painted (thesis §4.4): "
    "its grey value (or, on transparency, its paint) is the weathering speed K_w, white "
    "full. The region's decomposition is kept, so repainting the brush and running again "
    "is fast.",
    inputs=(IMAGE, REGION, POINTS,
            Input("mask_layer", "brush", help="a layer named 'brush': white (or paint) where "
                  "to weather")),
    params=(_amount("Weathering time where the brush is white."),
            Param("mode", "Mode", "choice", "weather", choices=MODES,
                  help="Weather or deweather under the brush."), DETAILS, SEED),
    outputs=(BRUSHED,),
    preview="session", command="weather",
))
def weathering_brush(inputs, params, session, progress):
    state = _session(session, inputs, params, progress)
    return {BRUSHED.name: state.set_amount(params["amount"], mode=params["mode"],
                                           brush=inputs["brush"])}


TRANSFERRED = _layer("Patina weathering transfer")


@register(Job(
    "weathering_transfer", "Weathering Transfer",
    "Weathers the selected region with the weathering of another photograph (thesis §4.3): "
    "a layer named 'exemplar...' holds it (its opaque pixels are the weathered material) "
    "and a path named 'exemplar' gives its least- then most-weathered point. Without a path "
    "'weathering' the region counts as unweathered and takes the exemplar's pattern of "
    "weathering.",
    inputs=(IMAGE, REGION,
            Input("layers_by_prefix", "exemplar", help="a layer named 'exemplar' with the "
                  "weathered material (transparent around it)"),
            Input("point_pair", "exemplar", alias="exemplar points",
                  help="a path of two points on the exemplar: least, then most weathered"),
            Input("point_pair", "weathering", required=False,
                  help="the region's own least and most weathered points (optional)")),
    params=(host_param(TRANSFER["amount"]), DETAILS, SEED),
    outputs=(TRANSFERRED,),
    command="weather-transfer",
))
def transfer_job(inputs, params, session, progress):
    import numpy as np

    exemplar = inputs["exemplar"][0]          # the topmost layer named exemplar...
    pixels = exemplar.pixels
    points = inputs["exemplar points"] - np.asarray(exemplar.offset, np.float64)
    own = inputs["weathering"]
    least, most = (None, None) if own is None else (own[0], own[1])
    result = weathering_transfer(
        inputs["image"], inputs["region"], pixels[:, :, :3], (pixels[:, :, 3] >= 0.5),
        points[0], points[1], least=least, most=most, amount=params["amount"],
        geometric_details=params["geometric_details"], seed=params["seed"], progress=progress)
    return {TRANSFERRED.name: result.image}
