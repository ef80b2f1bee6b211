"""The host conventions, the same in every host, and collecting a job's inputs.

- The layer the filter runs on is the image; results go above it.
- The selection is the region of interest, read as a mask over that layer.
- A layer named ``scribbles`` holds the strokes (colour on transparency).
- Paths named ``source...`` and ``terminal...`` are control lines (each stroke a
  polyline); the anchors of the path named ``mesh`` are the control mesh's points
  (4 corners, or 16 points row by row).
- A path named like a ``point_pair`` input (``weathering``) gives two points, its
  first and last anchor, in the order drawn.
- A layer named like a ``mask_layer`` input (``brush``) is a mask: its alpha when
  it has transparency (strokes on transparency), else its grey value.
- Layers whose names start with a ``layers_by_prefix`` input's name (``object``)
  are read whole, each with its offset from the image layer.
- A ``file`` input is what an earlier job stored with the image under that name.

Each role is a handler registered in :data:`ROLES` (:func:`role`): its
``collect`` reads the host (through :class:`Host`) into the :class:`Request`,
its ``convert`` (run in the core, with numpy) turns the request's values into
what the job's runner receives. A host implements :class:`Host`; :func:`collect`
checks every required input and words what is missing in the host-neutral
terms above. Standard-library only (``convert`` imports numpy when called).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

from .jobs import Input, Job, Param, get_job
from .protocol import JobError, Raster, Request

try:  # the core: the naming rules live below both the SVG reader and this layer
    from ..naming import PATH_ROLES, POINT_ROLES, SCRIBBLES_LAYER, is_named, path_role
except ImportError:  # a plug-in's copy of this package, with naming.py copied into it
    from .naming import PATH_ROLES, POINT_ROLES, SCRIBBLES_LAYER, is_named, path_role

__all__ = ["PATH_ROLES", "POINT_ROLES", "ROLES", "SCRIBBLES_LAYER", "Host", "PlacedLayer",
           "Role", "action_name", "check_params", "collect", "is_named", "path_role",
           "procedure_name", "property_name", "role"]



def procedure_name(job: Job) -> str:
    """A job's procedure name in GIMP's registry: ``patina-water-stains``."""
    return "patina-" + job.name.replace("_", "-")


def action_name(job: Job) -> str:
    """A job's action name in Krita: ``patina_water_stains``."""
    return "patina_" + job.name


def property_name(param: Param) -> str:
    """A parameter's name in hosts that spell with dashes: ``water-amount``."""
    return param.name.replace("_", "-")


class Host(Protocol):
    """What a host adapter gives :func:`collect`. Rasters are aligned with the image layer."""

    def image(self) -> Raster:
        """The pixels of the layer the filter runs on."""

    def layer(self, name: str) -> Raster | None:
        """An RGBA raster of another layer over the image layer, None if there is none.

        ``name`` is matched with case and surrounding spaces ignored.
        """

    def layers(self, prefix: str) -> Sequence[tuple[str, Raster, tuple[int, int]]]:
        """Every layer whose name starts with ``prefix`` (case ignored), bottom first.

        Each as (name, its own RGBA pixels, (x, y) of its top-left pixel relative
        to the image layer's), never the image layer itself.
        """

    def region(self) -> Raster | None:
        """The selection as a one-channel mask over the image layer; None without selection."""

    def paths(self) -> Sequence[tuple[str, list[list[float]], list[list[float]], bool]]:
        """Every path stroke as (path name, polyline, anchors, closed), in image-layer pixels.

        The polyline follows the curve within a fraction of a pixel; the anchors
        are the points the user placed.
        """

    def file(self, name: str) -> bytes | None:
        """The bytes a job's ``file`` output stored with this image, None if none."""


class PlacedLayer(NamedTuple):
    """A ``layers_by_prefix`` input as the runner gets it."""

    name: str
    pixels: Any   # (h, w, 4) float32 array
    offset: tuple[int, int]  # (x, y) of its top-left pixel in the image layer


@dataclass(frozen=True)
class Role:
    """A registered input role.

    Attributes
    ----------
    name : str
        The role, as :class:`Input` names it.
    collect : callable
        ``collect(item, job, host, request)``: read the host, store what it found in
        ``request`` (``rasters``, ``values``, ``files`` or ``paths``) under
        ``item.key``; raise :class:`JobError` when a required input is missing.
    convert : callable
        ``convert(item, request, arrays)``: the runner's value for ``item``, or None
        when the request holds none (``arrays`` maps raster keys to float arrays).
    """

    name: str
    collect: Callable[[Input, Job, Host, Request], None]
    convert: Callable[[Input, Request, Mapping[str, Any]], object]


#: Every input role by name.
ROLES: dict[str, Role] = {}


def role(name: str, convert: Callable | None = None) -> Callable[[Callable], Callable]:
    """Decorator: register the decorated ``collect`` function as the role ``name``.

    ``convert`` defaults to the raster stored under the input's key.
    """

    def add(collect_fn: Callable) -> Callable:
        ROLES[name] = Role(name, collect_fn, convert or _raster_value)
        return collect_fn

    return add


def _raster_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    return arrays.get(item.key)


def _missing(job: Job, item: Input, how: str) -> JobError:
    return JobError(f"{job.label} needs {item.help}: {how}")


@role("image")
def _collect_image(item: Input, job: Job, host: Host, request: Request) -> None:
    request.rasters[item.key] = host.image()


@role("scribbles")
def _collect_scribbles(item: Input, job: Job, host: Host, request: Request) -> None:
    _collect_named_layer(SCRIBBLES_LAYER, "strokes", item, job, host, request)


def _collect_named_layer(name: str, what: str, item: Input, job: Job, host: Host,
                         request: Request) -> None:
    """The layer called ``name`` as ``item``'s raster; a clear message when it is required."""
    layer = host.layer(name)
    if layer is None:
        if item.required:
            raise _missing(job, item, f"add a layer named '{name}' and paint {what} on it.")
        return
    request.rasters[item.key] = layer


def _region_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    region = arrays.get(item.key)
    return None if region is None else region[:, :, 0]


@role("region", _region_value)
def _collect_region(item: Input, job: Job, host: Host, request: Request) -> None:
    region = host.region()
    if region is not None and region.is_zero():
        raise JobError(f"{job.label}: the selection does not cover any pixel of the layer; "
                       "select part of the layer, or select none to work on all of it.")
    if region is None:
        if item.required:
            raise _missing(job, item, "make a selection first.")
        return
    request.rasters[item.key] = region


def _paths_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    import numpy as np

    return {role: [np.asarray(line, dtype=np.float64).reshape(-1, 2) for line in lines]
            for role, lines in request.paths.items() if role in item.path_roles}


@role("paths", _paths_value)
def _collect_paths(item: Input, job: Job, host: Host, request: Request) -> None:
    for name, points, anchors, closed in host.paths():
        kind = path_role(name)
        if kind not in item.path_roles:
            continue
        if kind in POINT_ROLES:
            joined = request.paths.setdefault(kind, [[]])[0]
            joined.extend([float(x), float(y)] for x, y in anchors)
        elif len(points) >= 2:
            line = [[float(x), float(y)] for x, y in points]
            if closed and line[0] != line[-1]:
                line.append(list(line[0]))
            request.paths.setdefault(kind, []).append(line)
    for kind in item.required_paths:
        if kind not in request.paths:
            raise _missing(job, item, f"draw a path and name it '{kind}' (or '{kind} 1', "
                                      f"'{kind} 2', ...).")


def _points_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    import numpy as np

    points = request.values.get(item.key)
    return None if points is None else np.asarray(points, dtype=np.float64).reshape(2, 2)


@role("point_pair", _points_value)
def _collect_point_pair(item: Input, job: Job, host: Host, request: Request) -> None:
    anchors = [[float(x), float(y)] for name, _, points, _ in host.paths()
               if is_named(name, item.name) for x, y in points]
    if not anchors:
        if item.required:
            raise _missing(job, item, f"draw a path of two points and name it '{item.name}'.")
        return
    if len(anchors) != 2:
        raise JobError(f"{job.label}: the path '{item.name}' must have exactly two points "
                       f"({item.help}); it has {len(anchors)}.")
    request.values[item.key] = anchors


def _mask_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    import numpy as np

    layer = arrays.get(item.key)
    if layer is None:
        return None
    alpha = layer[:, :, 3]
    if np.all(alpha == 1):  # an opaque grey layer: its value (Rec. 709 luma of sRGB values)
        return (layer[:, :, :3] @ np.array([0.2126, 0.7152, 0.0722], np.float32)).clip(0, 1)
    return alpha.copy()     # strokes on transparency: the paint's coverage


@role("mask_layer", _mask_value)
def _collect_mask_layer(item: Input, job: Job, host: Host, request: Request) -> None:
    _collect_named_layer(item.name, "the mask", item, job, host, request)


def _layers_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    listed = request.values.get(item.key, [])
    return [PlacedLayer(entry["name"], arrays[f"{item.key}/{i}"], tuple(entry["offset"]))
            for i, entry in enumerate(listed)]


@role("layers_by_prefix", _layers_value)
def _collect_layers(item: Input, job: Job, host: Host, request: Request) -> None:
    found = list(host.layers(item.name))
    if not found and item.required:
        raise _missing(job, item, f"add at least one layer whose name starts with "
                                  f"'{item.name}'.")
    listed = []
    for i, (name, raster, (x, y)) in enumerate(found):
        request.rasters[f"{item.key}/{i}"] = raster
        listed.append({"name": name, "offset": [int(x), int(y)]})
    request.values[item.key] = listed


def _file_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    data = request.files.get(item.key)
    if data is None:
        return None
    from .files import unpack_file  # numpy: only where the core runs the job

    return unpack_file(data, item.key)


@role("file", _file_value)
def _collect_file(item: Input, job: Job, host: Host, request: Request) -> None:
    data = host.file(item.name)
    if data is None:
        if item.required:
            raise _missing(job, item, "run the job that makes it on this image first.")
        return
    request.files[item.key] = bytes(data)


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


def collect(job: Job | str, host: Host, params: Mapping[str, object] | None = None, *,
            document: str = "") -> Request:
    """Gather a job's inputs from a host, by the conventions above.

    Parameters
    ----------
    job : Job or str
        The job or its name.
    host : Host
        The adapter of the image and layer the job runs on.
    params : mapping, optional
        Parameter values by name; missing ones take their defaults.
    document : str
        Identifies the image (and layer) across runs, so a job can keep a session
        there (see :mod:`patina.hosts.run`); empty: no session.

    Raises
    ------
    JobError
        A required input is missing (no ``scribbles`` layer, no path of a required
        role), the selection does not touch the layer, or a parameter is wrong.
    """
    job = get_job(job) if isinstance(job, str) else job
    request = Request(job.name, check_params(job, params or {}), document=document)
    for item in job.inputs:
        handler = ROLES.get(item.role)
        if handler is None:
            raise JobError(f"{job.label}: this plug-in does not know the input role "
                           f"{item.role!r}; install the plug-in again from this Patina")
        handler.collect(item, job, host, request)
    return request
