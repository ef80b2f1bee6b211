"""The edit-propagation jobs (thesis chapter 6): segment, colorize, recolor, tone.

The segment job keeps a session: the :class:`patina.Propagator` of the image,
so running it again after editing the strokes continues the learning
(:meth:`~patina.Propagator.update`, §6.2.1) instead of starting over.
"""

from __future__ import annotations

import numpy as np

from ...specs.propagation import SPEC, VALUES
from ..jobs import IMAGE, REGION, SEED, Input, Job, Output, Param, register
from . import host_param

_SCRIBBLES = Input("scribbles", help="a layer named 'scribbles' with one colour of strokes per "
                   "region, painted on transparency")
_REGIONS = Output("layer", "Patina regions", "each pixel in its region's stroke colour")


def _scribbles(inputs: dict):
    from ...inputs import read_scribbles

    return read_scribbles(inputs["scribbles"], like=inputs["image"])


def _propagator(session: dict, image: np.ndarray, params: dict):
    """The session's Propagator of ``image`` with these parameters (a new one if they changed)."""
    from ...propagation import Propagator
    from ..run import fingerprint

    key = (fingerprint(image), params["method"], params["seed"])
    if session.get("key") != key:
        session.clear()
        session["key"] = key
        session["propagator"] = Propagator(image, method=params["method"], seed=params["seed"])
    return session["propagator"]


@register(Job(
    "segment", "Segment by Scribbles",
    "Splits the layer into the regions marked by the strokes on the 'scribbles' layer "
    "(edit propagation, thesis chapter 6) and adds a layer coloured like the strokes. Run it "
    "again after editing the strokes: it goes on from what it learned.",
    inputs=(IMAGE, _SCRIBBLES),
    params=(
        host_param(SPEC["method"]),
        Param("select_label", "Select region", "int", -1, -1, 255,
              help="Set the selection to this region (0 = first stroke colour); -1 leaves "
                   "the selection as it is."),
        SEED,
    ),
    outputs=(_REGIONS, Output("selection", help="the chosen region, when Select region >= 0")),
    command="segment",
))
def segment(inputs, params, session, progress):
    from ...errors import InputError
    from ...progress import subrange
    from ..run import fingerprint

    image = inputs["image"]  # alpha takes no part; the regions layer carries it
    scribbles = _scribbles(inputs)
    label = params["select_label"]
    if label >= scribbles.n_labels:
        raise InputError("select_label", f"a region from 0 to {scribbles.n_labels - 1} (one per "
                         "stroke colour) or -1", label)
    propagator = _propagator(session, image, params)
    strokes = fingerprint(scribbles.labels, scribbles.colors)
    if session.get("strokes") != strokes:  # the same strokes again: the same regions
        # patina.segment's steps: fit (here: update when there is a fit) and predict.
        propagator.update(scribbles, subrange(progress, 0.0, 0.6))
        session["segmentation"] = propagator.predict(subrange(progress, 0.6, 1.0))
        session["strokes"] = strokes
    seg = session["segmentation"]
    return {_REGIONS.name: seg.label_image(),  # as `patina segment` writes LABELS.png
            "selection": seg.mask(label).astype(np.float32) if label >= 0 else None}


def _value_job(name: str, label: str, layer: str, help: str,
               params: tuple[Param, ...] = ()) -> Job:
    return Job(name, label, help, inputs=(IMAGE, _SCRIBBLES, REGION),
               params=(host_param(VALUES["method"]), *params, SEED),
               outputs=(Output("layer", layer),),
               command=name)


_COLORIZE = _value_job("colorize", "Colorize by Scribbles", "Patina colorized",
                       "Colours a grey layer from a few colour strokes on the 'scribbles' "
                       "layer.")


@register(_COLORIZE)
def colorize(inputs, params, session, progress):
    import patina

    from ..run import within_region

    colored = patina.colorize(inputs["image"], _scribbles(inputs), method=params["method"],
                              seed=params["seed"], progress=progress)
    return {_COLORIZE.outputs[0].name:
            within_region(colored, inputs["image"], inputs["region"])}


_RECOLOR = _value_job("recolor", "Recolor by Scribbles", "Patina recolored",
                      "Gives each region marked on the 'scribbles' layer the hue of its stroke "
                      "colour, keeping the photograph's shading.")


@register(_RECOLOR)
def recolor(inputs, params, session, progress):
    import patina

    from ..run import within_region

    out = patina.recolor(inputs["image"], _scribbles(inputs), method=params["method"],
                         seed=params["seed"], progress=progress)
    return {_RECOLOR.outputs[0].name: within_region(out, inputs["image"], inputs["region"])}


_TONE = _value_job(
    "tone", "Tone by Scribbles", "Patina toned",
    "Changes the exposure of each region marked on the 'scribbles' layer.",
    # One value per stroke colour: a comma-separated list, starting as an example of two.
    (Param("exposure", VALUES["exposure"].label, "floats", "1.0, -1.0",
           VALUES["exposure"].low, VALUES["exposure"].high,
           help="One exposure change in stops per stroke colour, in the order the colours "
                "first appear from the top-left, separated by commas."),))


@register(_TONE)
def tone(inputs, params, session, progress):
    import patina

    from ..run import within_region

    out = patina.tone(inputs["image"], _scribbles(inputs), params["exposure"],
                      method=params["method"], seed=params["seed"], progress=progress)
    return {_TONE.outputs[0].name: within_region(out, inputs["image"], inputs["region"])}
