"""The host-neutral layer between Patina's methods and the GIMP and Krita plug-ins.

- :mod:`.jobs`: what a job is (inputs, parameters, outputs), the job registry
  :data:`JOBS` and :func:`register`.
- :mod:`.methods`: the jobs of the core's methods, one module per method, with
  their runners; their parameter facts are the core's own constants.
- :mod:`.roles`: the input roles as registered handlers (selection, the
  ``scribbles`` layer, named paths, point pairs, mask layers, layers by prefix,
  files kept with the image), the :class:`Host` protocol and :func:`collect`.
- :mod:`.protocol`: rasters (raw bytes, no numpy needed), requests, results,
  the bridge's files and lines, :class:`JobError` and :class:`JobCancelled`.
- :mod:`.remote`: running a job through ``python -m patina.bridge``.
- :mod:`.run`: running a job with the core in this Python (:func:`run_job`),
  sessions kept per document; :mod:`.files`: the bytes of a ``file`` output.

:mod:`.jobs`, :mod:`.roles`, :mod:`.protocol`, :mod:`.remote` and this module are
standard-library only and import nothing outside this package but
:mod:`patina.naming` (the naming rules the core's SVG reader shares): ``patina
install-plugin`` copies them, with that module, next to a plug-in whose host Python has no numpy,
with the job table as ``jobs.json`` (written from :data:`JOBS` of the installed
core), which this module loads there instead of :mod:`.methods`.

Adding a job
------------
A method's jobs live in one new module ``core/patina/hosts/methods/<method>.py``
(found automatically; nothing else changes, neither plug-in included). Describe
the job with :class:`Job` and register its runner with :func:`register`; take
ranges and defaults from the method's constants; the runner gets
``(inputs, params, session, progress)`` and returns ``{output name: value}``
(see :mod:`.run`)::

    from ...weathering.params import DEFAULTS, RANGES
    from ..jobs import IMAGE, SEED, Input, Job, Output, Param, register

    @register(Job("weathering", "Weathering", "Ages the surface between two points.",
        inputs=(IMAGE, Input("point_pair", "weathering", help="a path of two points: least "
                             "then most weathered"),
                Input("mask_layer", "brush", required=False, help="where to weather")),
        params=(Param("age", "Age", "float", DEFAULTS.age, *RANGES["age"], help="..."), SEED),
        outputs=(Output("layer", "Patina weathered", blend="normal"),
                 Output("file", "weathering", help="the decomposition, for later jobs"))))
    def weathering(inputs, params, session, progress):
        from ...weathering import weather  # the core is imported when the job runs
        least, most = inputs["weathering"]  # (2, 2) array: two points (x, y)
        result = weather(inputs["image"], least, most, mask=inputs["brush"], age=params["age"],
                         seed=params["seed"], progress=progress)
        return {"Patina weathered": result.image, "weathering": {"shading": result.shading}}

A later job reads that file with ``Input("file", "weathering")`` (a dict of
arrays); ``Input("layers_by_prefix", "object")`` gives every layer named
``object...`` as :class:`PlacedLayer` (name, pixels, offset). Add a test that the
job's parameters equal the method's constants (``tests/test_hosts_jobs.py``).
A new input role is one :func:`role` handler in :mod:`.roles`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .jobs import (
    BLEND_MODES,
    COMPOSITE_SPACES,
    JOBS,
    Input,
    Job,
    Output,
    Param,
    dump_jobs,
    get_job,
    load_jobs,
    register,
)
from .protocol import (
    JobCancelled,
    JobError,
    Raster,
    Request,
    Result,
    load_request,
    load_result,
    parse_line,
    progress_line,
    read_npy,
    save_request,
    save_result,
    write_npy,
)
from .remote import (
    CONFIG_NAME,
    Bridge,
    bridge,
    close_bridges,
    read_config,
    run_remote,
    session_socket,
    write_config,
)
from .roles import (
    PATH_ROLES,
    ROLES,
    SCRIBBLES_LAYER,
    Host,
    PlacedLayer,
    action_name,
    check_params,
    collect,
    is_named,
    path_role,
    procedure_name,
    property_name,
    role,
)

#: The modules a plug-in needs without the core (what ``install-plugin`` copies), and
#: :mod:`patina.naming`, copied into the same folder (:mod:`.roles` imports it there).
STDLIB_MODULES = ("__init__", "jobs", "protocol", "remote", "roles")
SHARED_MODULES = ("naming",)
#: The job table next to a plug-in's copy of this package.
JOBS_FILE = "jobs.json"

_TABLE = Path(__file__).with_name(JOBS_FILE)


def _load_table() -> None:  # a plug-in's copy: the jobs of the core it was installed from
    JOBS.update(load_jobs(_TABLE.read_text(encoding="utf-8")))


def _load_methods() -> None:  # the core: every method's jobs register themselves
    import importlib

    importlib.import_module(f"{__name__}.methods")


JOBS.loader = _load_table if _TABLE.is_file() else _load_methods

__all__ = [
    "BLEND_MODES",
    "COMPOSITE_SPACES",
    "CONFIG_NAME",
    "JOBS",
    "JOBS_FILE",
    "PATH_ROLES",
    "ROLES",
    "SCRIBBLES_LAYER",
    "SHARED_MODULES",
    "STDLIB_MODULES",
    "Bridge",
    "Host",
    "Input",
    "Job",
    "JobCancelled",
    "JobError",
    "Output",
    "Param",
    "PlacedLayer",
    "Raster",
    "Request",
    "Result",
    "action_name",
    "bridge",
    "check_params",
    "close_bridges",
    "collect",
    "dump_jobs",
    "get_job",
    "is_named",
    "load_jobs",
    "load_request",
    "load_result",
    "parse_line",
    "path_role",
    "procedure_name",
    "progress_line",
    "property_name",
    "read_config",
    "read_npy",
    "register",
    "role",
    "run_job",
    "run_remote",
    "save_request",
    "save_result",
    "session_socket",
    "write_config",
    "write_npy",
]


def __getattr__(name: str) -> Any:
    if name == "run_job":
        from .run import run_job

        return run_job
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
