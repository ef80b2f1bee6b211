"""What each method needs from a host and gives back: one job description per method.

A :class:`Job` lists its inputs (each read by a role of :mod:`.roles`), its
parameters (kind, range, default, label) and its outputs (new layers with
their blend mode, the selection, files kept with the image). The GIMP and
Krita plug-ins build their procedures, dialogs and argument lists from these
descriptions; the jobs themselves are defined, with their runners, in
:mod:`patina.hosts.methods` from the core's own constants.

This module is standard-library only and imports nothing outside
``patina.hosts``: a host Python without numpy carries a copy of it, with the
job table as JSON (:func:`dump_jobs`, :func:`load_jobs`) written by
``patina install-plugin`` from the installed core.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Iterator, Mapping, MutableMapping
from dataclasses import asdict, dataclass, fields
from typing import Any

__all__ = [
    "BLEND_MODES",
    "COMPOSITE_SPACES",
    "IMAGE",
    "JOBS",
    "OUTPUT_KINDS",
    "PARAM_KINDS",
    "PREVIEWS",
    "REGION",
    "RUNNERS",
    "SEED",
    "Input",
    "Job",
    "JobTable",
    "Output",
    "Param",
    "dump_jobs",
    "get_job",
    "load_jobs",
    "register",
]

#: Parameter kinds a host must be able to show.
PARAM_KINDS = ("float", "int", "bool", "choice", "color", "floats")
#: Output kinds: a new layer above the source, the host's selection, or a file kept with
#: the image (a GIMP parasite, a Krita annotation) that a later job reads by name.
OUTPUT_KINDS = ("layer", "selection", "file")
#: How a job is previewed (:attr:`Job.preview`): not at all, through its session at full
#: size, or on the image and paths reduced to the preview's size.
PREVIEWS = ("", "session", "reduced")
#: How a layer output is blended over what is below it.
BLEND_MODES = ("normal", "multiply")
#: Where a layer output is composited: on the sRGB-encoded values, as the core's own
#: composites and ``patina ... --out`` are ("perceptual"), or in linear light ("linear").
COMPOSITE_SPACES = ("perceptual", "linear")


@dataclass(frozen=True)
class Param:
    """One parameter of a job.

    Attributes
    ----------
    name : str
        Keyword of the method (``snake_case``); hosts derive their own spelling.
    label : str
        What the dialog shows.
    kind : str
        One of :data:`PARAM_KINDS`: ``float``, ``int``, ``bool``, ``choice`` (one of
        ``choices``), ``color`` (RGB in [0, 1]), ``floats`` (a comma-separated list,
        e.g. one value per scribble label).
    default : object
        Default value (a list of three floats for ``color``, text for ``floats``).
    low, high : float, optional
        Inclusive range of ``float`` and ``int`` parameters (and of each ``floats`` item).
    choices : tuple of (value, label)
        The values of a ``choice`` parameter with what the dialog shows.
    help : str
        One sentence for the tooltip.
    unless : str
        The name of a ``bool`` parameter of the same job that, while true, leaves this
        one unused: a dialog greys this one then (Flat water: no wave filter size).
    """

    name: str
    label: str
    kind: str
    default: object
    low: float | None = None
    high: float | None = None
    choices: tuple[tuple[str, str], ...] = ()
    help: str = ""
    unless: str = ""

    def __post_init__(self) -> None:
        if self.kind not in PARAM_KINDS:
            raise ValueError(f"Param {self.name}: unknown kind {self.kind!r}")
        if self.kind in ("float", "int") and not self.low <= self.default <= self.high:
            raise ValueError(f"Param {self.name}: default outside [{self.low}, {self.high}]")
        if self.kind == "choice" and self.default not in [v for v, _ in self.choices]:
            raise ValueError(f"Param {self.name}: default is not one of the choices")


@dataclass(frozen=True)
class Input:
    """One input of a job, read by its role (a handler of :data:`patina.hosts.roles.ROLES`).

    Attributes
    ----------
    role : str
        ``image`` (the layer the filter runs on), ``scribbles`` (the layer named
        ``scribbles``), ``region`` (the selection, as a mask over the image layer),
        ``paths`` (named paths: control lines by role), ``point_pair`` (the two
        anchors of the path called ``name``), ``mask_layer`` (the layer called
        ``name`` as a float mask), ``layers_by_prefix`` (every layer whose name
        starts with ``name``, with its offset), ``file`` (what an earlier job
        stored with the image under ``name``).
    name : str
        The host-side name the role looks for (path, layer, prefix or file name)
        when the user chose no layer or path for it (:func:`patina.hosts.choices`),
        and the key the runner finds the value under; empty for the roles that
        have a fixed name (their key is the role).
    required : bool
        Whether the job fails without it (a missing optional input is absent).
    path_roles : tuple of str
        For ``paths``: the path roles read (``source``, ``terminal``, ``mesh``).
    required_paths : tuple of str
        For ``paths``: the roles that must have at least one path.
    help : str
        What the user must provide, for messages and documentation.
    alias : str
        The key the runner finds the value under when two inputs look for the same
        host name in different roles (the ``exemplar`` layer and the ``exemplar``
        path); empty: ``name``.
    """

    role: str
    name: str = ""
    required: bool = True
    path_roles: tuple[str, ...] = ()
    required_paths: tuple[str, ...] = ()
    help: str = ""
    alias: str = ""

    @property
    def key(self) -> str:
        """Where the runner finds this input: ``alias``, ``name``, or the role."""
        return self.alias or self.name or self.role


@dataclass(frozen=True)
class Output:
    """One output of a job.

    Attributes
    ----------
    kind : str
        ``layer`` (a new layer called ``name`` above the source), ``selection``
        (replaces the host's selection) or ``file`` (bytes kept with the image under
        ``name``; a later job reads them with an input of role ``file``).
    name : str
        The layer's or file's name; the runner returns the output under this key
        (``selection`` for the selection).
    help : str
        What it holds.
    blend : str
        For layers: one of :data:`BLEND_MODES`.
    opacity : float
        For layers: in [0, 1].
    space : str
        For layers: one of :data:`COMPOSITE_SPACES`, the space the host blends and
        composites the layer in, so its rendering of the stack equals the core's.
    """

    kind: str
    name: str = ""
    help: str = ""
    blend: str = "normal"
    opacity: float = 1.0
    space: str = "perceptual"

    def __post_init__(self) -> None:
        if self.kind not in OUTPUT_KINDS:
            raise ValueError(f"Output: unknown kind {self.kind!r}")
        if self.blend not in BLEND_MODES or self.space not in COMPOSITE_SPACES:
            raise ValueError(f"Output {self.name}: blend {self.blend!r} or space "
                             f"{self.space!r} unknown")
        if not 0 <= self.opacity <= 1:
            raise ValueError(f"Output {self.name}: opacity {self.opacity} outside [0, 1]")
        if self.kind != "selection" and not self.name:
            raise ValueError(f"Output: a {self.kind} needs a name")

    @property
    def key(self) -> str:
        """The key of this output in a runner's returned dict."""
        return self.name or self.kind


@dataclass(frozen=True)
class Job:
    """A method as the hosts see it.

    Attributes
    ----------
    name : str
        Identifier (``water_stains``); GIMP names the procedure ``patina-water-stains``,
        Krita the action ``patina_water_stains``.
    label : str
        Menu label.
    help : str
        A paragraph for the procedure's documentation.
    inputs, params, outputs : tuple
        :class:`Input`, :class:`Param` and :class:`Output` entries, in dialog order.
    command : str
        The ``patina`` command of the same method (``stains``), whose options must
        agree with the parameters (the tests check it); empty if there is none.
    preview : str
        How the dialogs preview it as a control moves (:data:`PREVIEWS`): ``session``,
        a run at full size that the job's session makes fast (a new weathering amount, a
        moved object); ``reduced``, a run on the image and paths reduced to the
        preview's size (the water's simulation); empty: no preview (the job takes
        seconds whatever changed: learning from strokes, a matte's fit).
    """

    name: str
    label: str
    help: str
    inputs: tuple[Input, ...]
    params: tuple[Param, ...] = ()
    outputs: tuple[Output, ...] = ()
    command: str = ""
    preview: str = ""

    def __post_init__(self) -> None:
        if self.preview not in PREVIEWS:
            raise ValueError(f"Job {self.name}: preview {self.preview!r} is not one of "
                             f"{PREVIEWS}")
        if self.preview == "reduced" and {i.role for i in self.inputs} - {"image", "paths"}:
            raise ValueError(f"Job {self.name}: a reduced preview scales the image and paths "
                             "only")
        bools = {p.name for p in self.params if p.kind == "bool"}
        for p in self.params:
            if p.unless and p.unless not in bools:
                raise ValueError(f"Job {self.name}: {p.name}'s unless={p.unless!r} names no "
                                 "bool parameter of the job")

    def input(self, role: str) -> Input | None:
        """The first input with this role, or None."""
        return next((i for i in self.inputs if i.role == role), None)

    def output(self, key: str) -> Output:
        """The output called ``key`` (a layer's or file's name, or ``selection``)."""
        for o in self.outputs:
            if o.key == key:
                return o
        raise KeyError(key)

    def param(self, name: str) -> Param:
        """The parameter called ``name`` (KeyError if none)."""
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    def defaults(self) -> dict[str, object]:
        """``{name: default}`` of every parameter."""
        return {p.name: p.default for p in self.params}


#: Inputs and parameters many jobs share.
IMAGE = Input("image", help="the layer to work on")
REGION = Input("region", required=False,
               help="the selection: the edit is applied inside it only (none: everywhere)")
SEED = Param("seed", "Random seed", "int", 0, 0, 2**31 - 1,  # GIMP's and Krita's int range
             help="The same inputs and seed give the same result.")

class JobTable(MutableMapping):
    """Jobs (or what belongs to each job) by name, in menu order, filled on first use by
    ``loader``.

    In the core the loader imports :mod:`patina.hosts.methods` (whose modules
    :func:`register` their jobs: importing the methods takes seconds, so it
    waits until a job is asked for); in a plug-in's copy it reads the job table.
    A table made ``loads_with`` another is filled by that one's loader (the
    runners, registered with the jobs).
    """

    def __init__(self, loads_with: JobTable | None = None) -> None:
        self._jobs: dict[str, Any] = {}
        self.loader: Callable[[], None] | None = None
        self._loads_with = loads_with

    def _load(self) -> dict[str, Any]:
        if self._loads_with is not None:
            self._loads_with._load()
        loader, self.loader = self.loader, None
        if loader is not None:
            loader()
        return self._jobs

    def __getitem__(self, name: str) -> Any:
        return self._load()[name]

    def __setitem__(self, name: str, value: Any) -> None:
        self._jobs[name] = value

    def __delitem__(self, name: str) -> None:
        del self._load()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._load())

    def __len__(self) -> int:
        return len(self._load())

    def __repr__(self) -> str:
        return f"JobTable({list(self)})"


#: Every job by name, in menu order: :func:`register` adds the core's, a plug-in's copy
#: reads them from the table ``patina install-plugin`` wrote (:func:`load_jobs`).
JOBS = JobTable()
#: The function that runs each job in the core, by job name (empty in a plug-in's copy);
#: filled when :data:`JOBS` is.
RUNNERS = JobTable(loads_with=JOBS)


def register(job: Job) -> Callable[[Callable], Callable]:
    """Decorator: make ``job`` available to the hosts, run by the decorated function.

    The runner is called as ``runner(inputs, params, session, progress)`` (see
    :mod:`patina.hosts.run`) and returns ``{output key: value}``.
    """

    def add(runner: Callable) -> Callable:
        if job.name in JOBS._jobs:
            raise ValueError(f"job {job.name!r} registered twice")
        if not job.inputs or job.inputs[0].role != "image":
            raise ValueError(f"job {job.name!r}: the first input must be the image")
        keys = [o.key for o in job.outputs]
        if len(set(keys)) != len(keys):
            raise ValueError(f"job {job.name!r}: two outputs called the same")
        JOBS[job.name] = job
        RUNNERS[job.name] = runner
        return runner

    return add


def get_job(name: str) -> Job:
    """The job called ``name`` (``water_stains`` or ``water-stains``).

    Raises
    ------
    KeyError
        No such job; the message lists the known ones.
    """
    key = name.replace("-", "_")
    if key not in JOBS:
        raise KeyError(f"no Patina job {name!r}; known: {', '.join(JOBS)}")
    return JOBS[key]


def _tuples(value: object) -> object:
    """JSON lists back to the tuples the dataclasses hold (colour defaults stay lists)."""
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def dump_jobs(jobs: Iterable[Job]) -> str:
    """The jobs as JSON text, for a plug-in's copy of this module."""
    return json.dumps([asdict(job) for job in jobs], indent=1)


def load_jobs(text: str) -> dict[str, Job]:
    """What :func:`dump_jobs` wrote, as ``{name: Job}`` equal to the dumped jobs."""

    def build(cls, doc: Mapping) -> object:
        values = {}
        for f in fields(cls):
            if f.name not in doc:
                continue
            value = doc[f.name]
            if f.name in ("inputs", "params", "outputs"):
                item = {"inputs": Input, "params": Param, "outputs": Output}[f.name]
                value = tuple(build(item, v) for v in value)
            elif f.name != "default":
                value = _tuples(value)
            values[f.name] = value
        return cls(**values)

    return {doc["name"]: build(Job, doc) for doc in json.loads(text)}
