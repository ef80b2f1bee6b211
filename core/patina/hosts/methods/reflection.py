"""The reflection jobs (thesis chapter 5): matte the water, then composite objects into it.

``reflection_matte`` keeps the matte with the image (the ``reflection matte``
file), so ``reflection_composite`` runs later, even after the image was saved
and opened again; the composite job keeps the matte it read, with its traced
rays, in its session, so moving an object layer and running it again costs
only the billboard intersection.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...specs.reflection import COMPOSITE as COMPOSITE_SPEC
from ...specs.reflection import SPEC
from ..jobs import IMAGE, Input, Job, Output, Param, register
from . import host_param, job_params

MATTE = "reflection matte"
_MATTE_OUT = Output("file", MATTE, "the matte, kept with the image for Reflection Composite")
ALPHA = Output("layer", "Patina reflection alpha", "the Fresnel alpha over the water")
REFLECTION = Output("layer", "Patina reflection", "the reflection component R")
TRANSMISSION = Output("layer", "Patina transmission", "the water's own colour T")
COMPOSITE = Output("layer", "Patina reflection composite",
                   "the objects standing in the water, with their reflections")


@register(Job(
    "reflection_matte", "Reflection Matte",
    "Separates the selected water (or glossy floor) into its own colour, the reflection and "
    "the Fresnel alpha, and fits the camera (thesis chapter 5). Draw on a layer named "
    "'scribbles' one green stroke on a real object above the water and one red stroke on its "
    "reflection. The matte is kept with the image for Reflection Composite.",
    inputs=(IMAGE,
            Input("region", help="the selection: the water surface, below the objects it "
                  "mirrors"),
            Input("scribbles", help="a layer named 'scribbles': a green stroke on a real "
                  "object, a red stroke on its reflection")),
    params=(
        *job_params(SPEC, ("ior", "flat")),
        replace(host_param(SPEC["kernel"]), unless="flat"),  # flat water: no wave filter
        # The core estimates T when it is None: a dialog has a switch for that, and a
        # colour to start from when it is off (a dark blue-grey water).
        Param("estimate_transmission", "Estimate the water colour", "bool", True,
              help="Off: use the colour below (pick it from the near water)."),
        replace(host_param(replace(SPEC["transmission"], default=(0.1, 0.15, 0.2))),
                unless="estimate_transmission"),
        *job_params(SPEC, ("gradient_min",)),
    ),
    outputs=(ALPHA, REFLECTION, TRANSMISSION, _MATTE_OUT),
    command="reflection-matte",
))
def reflection_matte(inputs, params, session, progress):
    from ...reflection import reflection_matte

    kernel = params["kernel"] or None
    transmission = None if params["estimate_transmission"] else tuple(params["transmission"])
    matte = reflection_matte(
        inputs["image"], inputs["region"], inputs["scribbles"], ior=params["ior"],
        flat=params["flat"], kernel=kernel, transmission=transmission,
        gradient_min=params["gradient_min"], progress=progress)
    water = matte.region[:, :, None].astype(np.float32)
    alpha = np.concatenate([np.repeat(matte.alpha[:, :, None], 3, axis=2), water], axis=2)
    colour = np.broadcast_to(matte.transmission, matte.reflection.shape)
    return {ALPHA.name: alpha, REFLECTION.name: np.concatenate([matte.reflection, water], 2),
            TRANSMISSION.name: np.concatenate([colour, water], axis=2),
            MATTE: matte.to_arrays()}


def _contact_mask(lines, shape: tuple[int, int]) -> np.ndarray | None:
    """The ``contact`` paths as a stroke mask (a band of about 1/80 of the longer side)."""
    import cv2

    if not lines:
        return None
    mask = np.zeros(shape, np.uint8)
    width = max(3, round(max(shape) / 80))
    for line in lines:
        points = np.round(np.asarray(line)).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(mask, [points], False, 1, thickness=width)
    return mask.astype(np.float32)


def _full_layer(pixels: np.ndarray, offset: tuple[int, int], shape: tuple[int, int]
                ) -> np.ndarray:
    """An object layer's pixels placed at ``offset`` in an image-size transparent layer."""
    h, w = shape
    out = np.zeros((h, w, 4), np.float32)
    x, y = offset
    ph, pw = pixels.shape[:2]
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + pw, w), min(y + ph, h)
    if x1 > x0 and y1 > y0:
        out[y0:y1, x0:x1] = pixels[y0 - y:y1 - y, x0 - x:x1 - x]
    return out


@register(Job(
    "reflection_composite", "Reflection Composite",
    "Stands every layer named 'object...' in the matted water where it is drawn (its lowest "
    "opaque row touches the surface, unless a path named 'contact' marks where it does) and "
    "adds the picture with the objects and their ray-traced reflections as a layer (thesis "
    "§5.2). Run Reflection Matte first; move an object and run this again.",
    inputs=(IMAGE,
            Input("layers_by_prefix", "object", help="layers named 'object...': the objects "
                  "on transparency, each where it stands"),
            Input("paths", path_roles=("contact",), required=False,
                  help="a path named 'contact' along where an object touches the water"),
            Input("file", MATTE, help="the matte Reflection Matte kept with the image")),
    params=job_params(COMPOSITE_SPEC),
    outputs=(COMPOSITE,),
    preview="session", command="reflection-composite",
))
def reflection_composite(inputs, params, session, progress):
    from ...reflection import ReflectionMatte, ReflectionObject
    from ..run import fingerprint

    stored = inputs[MATTE]
    key = fingerprint(*(stored[k] for k in sorted(stored)))
    if session.get("key") != key:  # a new or re-made matte: read it, trace its rays again
        session.clear()
        session["matte"], session["key"] = ReflectionMatte.from_arrays(stored), key
    matte = session["matte"]
    image = inputs["image"]
    shape = image.shape[:2]
    contact = _contact_mask((inputs.get("paths") or {}).get("contact", []), shape)
    objects = []
    for placed in inputs["object"]:
        layer = _full_layer(placed.pixels, placed.offset, shape)
        touches = contact is not None and np.any((contact > 0) & (layer[:, :, 3] > 0.5))
        objects.append(ReflectionObject(layer, height=params["height"],
                                        contact=contact if touches else None))
    return {COMPOSITE.name: matte.composite(image, objects, blur=params["blur"])}
