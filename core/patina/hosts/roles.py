"""The host conventions, the same in every host, and collecting a job's inputs.

- The layer the filter runs on is the image; results go above it.
- The selection is the region of interest, read as a mask over that layer.
- A layer named ``scribbles`` holds the strokes (colour on transparency).
- Paths named ``source...`` and ``terminal...`` are control lines (each stroke a
  polyline); the anchors of the path named ``mesh`` are the control mesh's points
  (4 corners, or 16 points row by row).

A host implements :class:`Host` (read its image layer, a layer by name, the
selection, the paths); :func:`collect` turns that into a :class:`Request`
for a job, checking every required input and wording what is missing in the
host-neutral terms above. Standard-library only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Protocol

from .jobs import Job, Param, get_job
from .protocol import JobError, Raster, Request

__all__ = ["PATH_ROLES", "POINT_ROLES", "SCRIBBLES_LAYER", "Host", "check_params", "collect",
           "path_role", "procedure_name", "property_name"]

SCRIBBLES_LAYER = "scribbles"
PATH_ROLES = ("source", "terminal", "mesh")
#: Roles whose path gives its anchor points (all strokes joined), not polylines.
POINT_ROLES = ("mesh",)


def path_role(name: str) -> str | None:
    """The role of a path from its name: ``Source 2`` -> ``source``; None if it has none."""
    text = name.strip().lower()
    return next((role for role in PATH_ROLES if text.startswith(role)), None)


def is_scribbles_layer(name: str) -> bool:
    """Whether a layer of this name holds the scribbles (case and spaces ignored)."""
    return name.strip().lower() == SCRIBBLES_LAYER


def procedure_name(job: Job) -> str:
    """A job's procedure name in a host's registry: ``patina-water-stains``."""
    return "patina-" + job.name.replace("_", "-")


def property_name(param: Param) -> str:
    """A parameter's name in hosts that spell with dashes: ``water-amount``."""
    return param.name.replace("_", "-")


class Host(Protocol):
    """What a host adapter gives :func:`collect`. Rasters are aligned with the image layer."""

    def image(self) -> Raster:
        """The pixels of the layer the filter runs on."""

    def layer(self, name: str) -> Raster | None:
        """An RGBA raster of another layer over the image layer, None if there is none."""

    def region(self) -> Raster | None:
        """The selection as a one-channel mask over the image layer; None without selection."""

    def paths(self) -> Sequence[tuple[str, list[list[float]], list[list[float]], bool]]:
        """Every path stroke as (path name, polyline, anchors, closed), in image-layer pixels.

        The polyline follows the curve within a fraction of a pixel; the anchors
        are the points the user placed.
        """


def _number(param: Param, value: object, integer: bool) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise JobError(f"{param.label}: expected a number, got {value!r}")
    if integer and value != int(value):
        raise JobError(f"{param.label}: expected a whole number, got {value!r}")
    if not param.low <= value <= param.high:
        raise JobError(f"{param.label}: expected a value from {param.low:g} to {param.high:g}, "
                       f"got {value:g}")
    return int(value) if integer else float(value)


def _check_param(param: Param, value: object) -> object:
    kind = param.kind
    if kind in ("float", "int"):
        return _number(param, value, kind == "int")
    if kind == "bool":
        if not isinstance(value, bool):
            raise JobError(f"{param.label}: expected true or false, got {value!r}")
        return value
    if kind == "choice":
        allowed = [v for v, _ in param.choices]
        if value not in allowed:
            raise JobError(f"{param.label}: expected one of {', '.join(allowed)}, got {value!r}")
        return value
    if kind == "color":
        if (not isinstance(value, (list, tuple)) or len(value) != 3
                or not all(isinstance(c, (int, float)) and 0 <= c <= 1 for c in value)):
            raise JobError(f"{param.label}: expected three values in [0, 1], got {value!r}")
        return [float(c) for c in value]
    # floats: "1, -0.5" (or a list)
    items = value.replace(";", ",").split(",") if isinstance(value, str) else value
    try:
        numbers = [float(v) for v in items if not isinstance(v, str) or v.strip()]
    except (TypeError, ValueError):
        raise JobError(f"{param.label}: expected numbers separated by commas, got {value!r}") \
            from None
    if not numbers:
        raise JobError(f"{param.label}: expected at least one number, got {value!r}")
    return [_number(param, v, False) for v in numbers]


def check_params(job: Job, values: Mapping[str, object]) -> dict[str, object]:
    """Validate parameter values against the job's description, filling defaults.

    Returns
    -------
    dict
        Every parameter by name, ``floats`` as a list and ``color`` as three floats.

    Raises
    ------
    JobError
        An unknown parameter, a value of the wrong type or outside its range.
    """
    unknown = set(values) - {p.name for p in job.params}
    if unknown:
        raise JobError(f"{job.label}: unknown parameter(s) {', '.join(sorted(unknown))}")
    return {p.name: _check_param(p, values.get(p.name, p.default)) for p in job.params}


def collect(job: Job | str, host: Host, params: Mapping[str, object] | None = None) -> Request:
    """Gather a job's inputs from a host, by the conventions above.

    Raises
    ------
    JobError
        A required input is missing (no ``scribbles`` layer, no path of a required
        role), the selection does not touch the layer, or a parameter is wrong.
    """
    job = get_job(job) if isinstance(job, str) else job
    request = Request(job.name, check_params(job, params or {}))
    image = host.image()
    request.rasters["image"] = image
    for item in job.inputs:
        if item.role == "scribbles":
            strokes = host.layer(SCRIBBLES_LAYER)
            if strokes is None:
                raise JobError(f"{job.label} needs {item.help}: add a layer named "
                               f"'{SCRIBBLES_LAYER}' and paint strokes on it.")
            request.rasters["scribbles"] = strokes
        elif item.role == "region":
            region = host.region()
            if region is not None and region.is_zero():
                raise JobError(f"{job.label}: the selection does not cover any pixel of the "
                               "layer; select part of the layer, or select none to work on all "
                               "of it.")
            if region is None and item.required:
                raise JobError(f"{job.label} needs {item.help}: make a selection first.")
            if region is not None:
                request.rasters["region"] = region
        elif item.role == "paths":
            for name, points, anchors, closed in host.paths():
                role = path_role(name)
                if role not in item.path_roles:
                    continue
                if role in POINT_ROLES:
                    joined = request.paths.setdefault(role, [[]])[0]
                    joined.extend([float(x), float(y)] for x, y in anchors)
                elif len(points) >= 2:
                    line = [[float(x), float(y)] for x, y in points]
                    if closed and line[0] != line[-1]:
                        line.append(list(line[0]))
                    request.paths.setdefault(role, []).append(line)
            for role in item.required_paths:
                if role not in request.paths:
                    raise JobError(f"{job.label} needs {item.help}: draw a path and name it "
                                   f"'{role}' (or '{role} 1', '{role} 2', ...).")
    return request
