"""The water-stains job (thesis chapter 3)."""

from __future__ import annotations

from ...specs.stains import SPEC, USER_PARAMETERS
from ..jobs import IMAGE, SEED, Input, Job, Output, register
from . import job_params

# The default (realistic) model's grime multiplies the wall's colour, on sRGB values as
# stains.render.composite does: the flattened image is ``patina stains --out``.
LAYER = Output("layer", "Patina water stains", "the deposits on transparency, in Multiply mode",
               blend="multiply", space="perceptual")


@register(Job(
    "water_stains", "Water Stains",
    "Simulates water running down the wall from the paths named 'source...' and adds the "
    "deposits as a Multiply layer over the photograph, grime that darkens the wall (thesis "
    "chapter 3). Paths named 'terminal...' "
    "stop the water; a path named 'mesh' (4 corners, or 16 points row by row) sets the "
    "perspective.",
    inputs=(IMAGE, Input("paths", path_roles=("source", "terminal", "mesh"),
                         required_paths=("source",),
                         help="paths named 'source...' where the water starts")),
    params=(*job_params(SPEC, (*USER_PARAMETERS, "color")), SEED),
    outputs=(LAYER,),
    preview="reduced", command="stains",
))
def water_stains(inputs, params, session, progress):
    from ...stains import water_stains

    mesh = inputs["paths"].get("mesh")
    result = water_stains(
        inputs["image"], inputs["paths"]["source"], inputs["paths"].get("terminal", ()),
        mesh=None if mesh is None else mesh[0], color=params["color"], seed=params["seed"],
        progress=progress, **{name: params[name] for name in USER_PARAMETERS})
    return {LAYER.name: result.layer}
