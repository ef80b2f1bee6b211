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

Each layer or path a role reads by name can instead be chosen in the job's dialog
(a GIMP procedure argument, a Krita combo box): the role's :class:`Choice` entries
(:func:`choices`) name the arguments, and :func:`collect` reads a chosen item in
place of the named one. Where a role reads several paths of a kind (every
``source...`` path), the chosen path is the only one of that kind.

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

__all__ = ["CHOICE_KINDS", "PATH_ROLES", "POINT_ROLES", "ROLES", "SCRIBBLES_LAYER", "Choice",
           "Host", "PlacedLayer", "Role", "action_name", "check_params", "choices", "collect",
           "is_named", "path_role", "procedure_name", "property_name", "role"]



def procedure_name(job: Job) -> str:
    """A job's procedure name in GIMP's registry: ``patina-water-stains``."""
    return "patina-" + job.name.replace("_", "-")


def action_name(job: Job) -> str:
    """A job's action name in Krita: ``patina_water_stains``."""
    return "patina_" + job.name


def property_name(param: Param | Choice) -> str:
    """A parameter's (or choice's) name in hosts that spell with dashes: ``water-amount``."""
    return param.name.replace("_", "-")


class Host(Protocol):
    """What a host adapter gives :func:`collect`. Rasters are aligned with the image layer."""

    def image(self) -> Raster:
        """The pixels of the layer the filter runs on."""

    def layer(self, name: str, item: object = None) -> Raster | None:
        """An RGBA raster of another layer over the image layer, None if there is none.

        ``name`` is matched with case and surrounding spaces ignored; ``item``, a
        layer chosen in the dialog (the host's own object), is read instead when given
        (:func:`collect` passes it only then: a host without choices need not take it).
        """

    def layers(self, prefix: str, item: object = None
               ) -> Sequence[tuple[str, Raster, tuple[int, int]]]:
        """Every layer whose name starts with ``prefix`` (case ignored), bottom first.

        Each as (name, its own RGBA pixels, (x, y) of its top-left pixel relative
        to the image layer's), never the image layer itself; only the chosen layer
        ``item`` when given.
        """

    def region(self) -> Raster | None:
        """The selection as a one-channel mask over the image layer; None without selection."""

    def paths(self, item: object = None
              ) -> Sequence[tuple[str, list[list[float]], list[list[float]], bool]]:
        """Every path stroke as (path name, polyline, anchors, closed), in image-layer pixels.

        The polyline follows the curve within a fraction of a pixel; the anchors
        are the points the user placed. With ``item``, a path chosen in the dialog,
        only that path's strokes.
        """

    def unusable(self, item: object) -> str:
        """Why a chosen layer or path cannot be an input ("the layer the filter runs on");
        empty when it can."""

    def file(self, name: str) -> bytes | None:
        """The bytes a job's ``file`` output stored with this image, None if none."""

    #: How a user makes a named path in this host (optional: GIMP's words when absent):
    #: ``{what}`` is "a path" or "a path of two points", ``{name}`` the name it needs.
    path_words: str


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
    collect: Callable[[Input, Job, Host, Request, Mapping[Choice, object]], None]
    convert: Callable[[Input, Request, Mapping[str, Any]], object]
    choices: Callable[[Input], tuple[Choice, ...]]


#: What a :class:`Choice` picks.
CHOICE_KINDS = ("layer", "path")


@dataclass(frozen=True)
class Choice:
    """A layer or path the user may choose for an input instead of the one found by name.

    Attributes
    ----------
    name : str
        The argument's name (``scribbles_layer``, ``source_path``): GIMP's procedure
        argument (spelt ``scribbles-layer``), a keyword of Krita's ``run``, a key of
        :func:`collect`'s ``chosen``.
    kind : str
        One of :data:`CHOICE_KINDS`.
    label : str
        What a dialog shows: "Strokes layer".
    by_name : str
        What the input is when nothing is chosen: "the layer named scribbles".
    path_role : str
        For a ``paths`` input, the path role the chosen path takes (``source``).
    named : str
        The name of the one item read by name (``scribbles``), which a dialog may show
        chosen at first; empty where by name reads every item of a prefix (``source...``).
    """

    name: str
    kind: str
    label: str
    by_name: str
    path_role: str = ""
    named: str = ""

    def __post_init__(self) -> None:
        if self.kind not in CHOICE_KINDS:
            raise ValueError(f"Choice {self.name}: unknown kind {self.kind!r}")

    @property
    def empty_label(self) -> str:
        """The label of a dialog whose empty choice means by name: "Strokes layer (empty:
        the layer named scribbles)"."""
        return f"{self.label} (empty: {self.by_name})"

    @property
    def help(self) -> str:
        """One sentence for the tooltip."""
        return f"The {self.kind} to read, whatever its name; none: {self.by_name}."


#: Every input role by name.
ROLES: dict[str, Role] = {}


def role(name: str, convert: Callable | None = None,
         choices: Callable[[Input], tuple[Choice, ...]] | None = None
         ) -> Callable[[Callable], Callable]:
    """Decorator: register the decorated ``collect`` function as the role ``name``.

    ``convert`` defaults to the raster stored under the input's key; ``choices``
    gives an input's :class:`Choice` entries (default: none, nothing to choose).
    The handler is called as ``collect(item, job, host, request, chosen)``, with
    ``chosen`` the host items picked for its choices (``{Choice: item}``, only those
    picked).
    """

    def add(collect_fn: Callable) -> Callable:
        ROLES[name] = Role(name, collect_fn, convert or _raster_value, choices or _no_choice)
        return collect_fn

    return add


def _no_choice(item: Input) -> tuple[Choice, ...]:
    return ()


def choices(job: Job) -> tuple[Choice, ...]:
    """The layers and paths a dialog lets the user choose for ``job``, in input order.

    Roles this copy of the module does not know have none (:func:`collect` names them).
    """
    return tuple(c for item in job.inputs if item.role in ROLES
                 for c in ROLES[item.role].choices(item))


def _ask(method: Callable, *args: object, item: object = None) -> Any:
    """``method(*args)``, with ``item=item`` for a chosen item only: a host that lets
    nothing be chosen need not take the argument."""
    return method(*args) if item is None else method(*args, item=item)


def _one(chosen: Mapping[Choice, object]) -> object:
    """The item picked for a role with one choice, or None."""
    return next(iter(chosen.values()), None)


def _raster_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    return arrays.get(item.key)


def _missing(job: Job, item: Input, how: str) -> JobError:
    return JobError(f"{job.label} needs {item.help}: {how}")


#: GIMP's words (and the default of a host that gives none): paths are named items.
PATH_WORDS = "draw {what} and name it '{name}'"


def how_to_draw(host: Host, what: str, name: str) -> str:
    """What to do in ``host`` to make ``what`` ("a path") named ``name``, in its words."""
    return getattr(host, "path_words", PATH_WORDS).format(what=what, name=name)


@role("image")
def _collect_image(item: Input, job: Job, host: Host, request: Request,
                   chosen: Mapping[Choice, object]) -> None:
    request.rasters[item.key] = host.image()


def _named_choice(kind: str, every: bool = False) -> Callable[[Input], tuple[Choice, ...]]:
    """The choices of an input that reads the ``kind`` (layer or path) named like it
    (``brush_layer``), or, with ``every``, each one whose name starts so (``object...``)."""

    def choose(item: Input) -> tuple[Choice, ...]:
        by_name = f"the {kind}s named {item.name}..." if every else f"the {kind} named {item.name}"
        return (Choice(f"{item.name.strip().replace(' ', '_')}_{kind}", kind,
                       f"{item.name.capitalize()} {kind}", by_name,
                       named="" if every else item.name),)

    return choose


def _scribbles_choice(item: Input) -> tuple[Choice, ...]:
    return (Choice("scribbles_layer", "layer", "Strokes layer",
                   f"the layer named {SCRIBBLES_LAYER}", named=SCRIBBLES_LAYER),)


@role("scribbles", choices=_scribbles_choice)
def _collect_scribbles(item: Input, job: Job, host: Host, request: Request,
                       chosen: Mapping[Choice, object]) -> None:
    _collect_named_layer(SCRIBBLES_LAYER, "strokes", item, job, host, request, _one(chosen))


def _collect_named_layer(name: str, what: str, item: Input, job: Job, host: Host,
                         request: Request, chosen: object) -> None:
    """The chosen layer, else the one called ``name``, as ``item``'s raster; a clear message
    when it is required and there is neither."""
    layer = _ask(host.layer, name, item=chosen)
    if layer is None:
        if item.required:
            raise _missing(job, item, f"add a layer named '{name}' and paint {what} on it, "
                                      "or choose the layer above the job's parameters.")
        return
    request.rasters[item.key] = layer


def _region_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    region = arrays.get(item.key)
    return None if region is None else region[:, :, 0]


@role("region", _region_value)
def _collect_region(item: Input, job: Job, host: Host, request: Request,
                    chosen: Mapping[Choice, object]) -> None:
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


def _path_choices(item: Input) -> tuple[Choice, ...]:
    """One path per path role: the chosen path is the only one of its role."""
    return tuple(Choice(f"{kind}_path", "path", f"{kind.capitalize()} path",
                        f"the path named {kind}" if kind in POINT_ROLES
                        else f"the paths named {kind}...", path_role=kind)
                 for kind in item.path_roles)


@role("paths", _paths_value, _path_choices)
def _collect_paths(item: Input, job: Job, host: Host, request: Request,
                   chosen: Mapping[Choice, object]) -> None:
    picked = {choice.path_role: path for choice, path in chosen.items()}
    strokes = [(kind, points, anchors, closed)
               for kind, path in picked.items()
               for _, points, anchors, closed in _ask(host.paths, item=path)]
    strokes += [(path_role(name), points, anchors, closed)
                for name, points, anchors, closed in host.paths()
                if path_role(name) not in picked]
    for kind, points, anchors, closed in strokes:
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
    problems = [f"{job.label}: the {choice.label.lower()} chosen has no line of two points or "
                f"more; draw one, or choose none for {choice.by_name}."
                for choice in chosen if choice.path_role not in request.paths]
    problems += [str(_missing(job, item, f"{how_to_draw(host, 'a path', kind)} (or "
                                         f"'{kind} 1', '{kind} 2', ...), or choose one above "
                                         "the job's parameters."))
                 for kind in item.required_paths
                 if kind not in request.paths and kind not in picked]
    if problems:
        raise JobError(" Also, ".join(problems))


def _points_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    import numpy as np

    points = request.values.get(item.key)
    return None if points is None else np.asarray(points, dtype=np.float64).reshape(2, 2)


@role("point_pair", _points_value, _named_choice("path"))
def _collect_point_pair(item: Input, job: Job, host: Host, request: Request,
                        chosen: Mapping[Choice, object]) -> None:
    choice, path = next(iter(chosen.items()), (None, None))
    strokes = _ask(host.paths, item=path)
    if path is None:
        strokes = [s for s in strokes if is_named(s[0], item.name)]
    anchors = [[float(x), float(y)] for _, _, points, _ in strokes for x, y in points]
    if not anchors and path is None:
        if item.required:
            raise _missing(job, item,
                           f"{how_to_draw(host, 'a path of two points', item.name)}, or choose "
                           "it above the job's parameters.")
        return
    if len(anchors) != 2:
        which = f"path '{item.name}'" if path is None else f"{choice.label.lower()} chosen"
        raise JobError(f"{job.label}: the {which} must have exactly two points "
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


@role("mask_layer", _mask_value, _named_choice("layer"))
def _collect_mask_layer(item: Input, job: Job, host: Host, request: Request,
                        chosen: Mapping[Choice, object]) -> None:
    _collect_named_layer(item.name, "the mask", item, job, host, request, _one(chosen))


def _layers_value(item: Input, request: Request, arrays: Mapping[str, Any]) -> object:
    listed = request.values.get(item.key, [])
    return [PlacedLayer(entry["name"], arrays[f"{item.key}/{i}"], tuple(entry["offset"]))
            for i, entry in enumerate(listed)]


@role("layers_by_prefix", _layers_value, _named_choice("layer", every=True))
def _collect_layers(item: Input, job: Job, host: Host, request: Request,
                    chosen: Mapping[Choice, object]) -> None:
    found = list(_ask(host.layers, item.name, item=_one(chosen)))
    if not found and item.required:
        raise _missing(job, item, f"add at least one layer whose name starts with "
                                  f"'{item.name}', or choose one above the job's parameters.")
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
def _collect_file(item: Input, job: Job, host: Host, request: Request,
                  chosen: Mapping[Choice, object]) -> None:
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
            document: str = "", chosen: Mapping[str, object] | None = None) -> Request:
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
    chosen : mapping, optional
        The layers and paths chosen in the dialog, by :class:`Choice` name (the
        host's own objects; None or absent: the one found by name).

    Raises
    ------
    JobError
        A required input is missing (no ``scribbles`` layer, no path of a required
        role), a chosen item cannot serve (the layer the job runs on, a two-point
        path with another number of points), the selection does not touch the
        layer, or a parameter is wrong.
    """
    job = get_job(job) if isinstance(job, str) else job
    request = Request(job.name, check_params(job, params or {}), document=document)
    chosen = {name: item for name, item in (chosen or {}).items() if item is not None}
    unknown = set(chosen) - {c.name for c in choices(job)}
    if unknown:
        raise JobError(f"{job.label}: nothing to choose called {', '.join(sorted(unknown))}")
    # Every missing input is named in the one message, not one per attempt at OK.
    missing = []
    for item in job.inputs:
        handler = ROLES.get(item.role)
        if handler is None:
            raise JobError(f"{job.label}: this plug-in does not know the input role "
                           f"{item.role!r}; install the plug-in again from this Patina")
        picked = {c: chosen[c.name] for c in handler.choices(item) if c.name in chosen}
        try:
            for choice, thing in picked.items():
                why = host.unusable(thing)
                if why:
                    raise JobError(f"{job.label}: the {choice.label.lower()} chosen is {why}; "
                                   f"choose another {choice.kind}, or none for "
                                   f"{choice.by_name}.")
            handler.collect(item, job, host, request, picked)
        except JobError as err:
            missing.append(str(err))
    if missing:
        raise JobError(" Also, ".join(missing))
    return request
