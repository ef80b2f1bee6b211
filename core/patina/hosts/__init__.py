"""The host-neutral layer between Patina's methods and the GIMP and Krita plug-ins.

- :mod:`.jobs`: what a job is (inputs, parameters, outputs), the job registry
  :data:`JOBS` and :func:`register`.
- :mod:`.methods`: the jobs of the core's methods, one module per method, with
  their runners; their parameters are made from the methods' specs.
- :mod:`.roles`: the input roles as registered handlers (selection, the
  ``scribbles`` layer, named paths, point pairs, mask layers, layers by prefix,
  files kept with the image), the layers and paths a dialog lets the user choose
  instead (:func:`choices`), the :class:`Host` protocol and :func:`collect`.
- :mod:`.protocol`: rasters (raw bytes, no numpy needed), requests, results,
  the bridge's files and lines, :class:`JobError` and :class:`JobCancelled`.
- :mod:`.remote`: running a job through ``python -m patina.hosts.server``.
- :mod:`.server`: that command: the job server in the Python that has the core, for a
  plug-in whose host Python has none.
- :mod:`.run`: running a job with the core in this Python (:func:`run_job`),
  sessions kept per document; :mod:`.files`: the bytes of a ``file`` output.
- :mod:`.help`: the jobs' help pages, which the plug-ins' Help buttons open.

:mod:`.jobs`, :mod:`.roles`, :mod:`.protocol`, :mod:`.remote`, :mod:`.help` and this module are
standard-library only and import nothing outside this package but
:mod:`patina.naming` (the naming rules the core's SVG reader shares): ``patina
install-plugin`` copies them, with that module, next to a plug-in whose host Python has no numpy,
with the job table as ``jobs.json`` (written from :data:`JOBS` of the installed
core), which this module loads there instead of :mod:`.methods`.

Adding a job
------------
A method's jobs live in one module ``core/patina/hosts/methods/<method>.py``,
named in :data:`patina.hosts.methods.MODULES` (the menus' order; neither
plug-in changes). Its parameters come from the method's spec
(:mod:`patina.specs`) through :func:`patina.hosts.methods.job_params`; describe
the job with :class:`Job`, register its runner with :func:`register`. The
runner gets ``(inputs, params, session, progress)`` and returns ``{output
name: value}`` (see :mod:`.run`); it imports the core when it runs::

    >>> from patina.hosts.jobs import IMAGE, JOBS, RUNNERS, SEED, Input, Job, Output, register
    >>> from patina.hosts.methods import job_params
    >>> from patina.specs import Parameter, Spec
    >>> GRAIN = Spec("film_grain", "Film grain", (
    ...     Parameter("strength", "float", 0.05, 0.0, 0.5, label="Strength",
    ...               help="Standard deviation of the grain."),))
    >>> @register(Job("film_grain", "Film Grain", "Adds seeded grain to the layer.",
    ...               inputs=(IMAGE, Input("region", required=False, help="where")),
    ...               params=(*job_params(GRAIN), SEED),
    ...               outputs=(Output("layer", "Patina grain"),)))
    ... def film_grain(inputs, params, session, progress):
    ...     import numpy as np
    ...     image = inputs["image"][:, :, :3]
    ...     noise = np.random.default_rng(params["seed"]).normal(0.0, params["strength"],
    ...                                                          image.shape[:2] + (1,))
    ...     return {"Patina grain": np.clip(image + noise, 0, 1).astype(np.float32)}
    >>> job = JOBS["film_grain"]
    >>> [(p.name, p.default, p.low, p.high) for p in job.params]
    [('strength', 0.05, 0.0, 0.5), ('seed', 0, 0, 2147483647)]
    >>> import numpy as np
    >>> out = RUNNERS["film_grain"]({"image": np.full((4, 4, 3), 0.5, np.float32)},
    ...                             job.defaults(), {}, None)
    >>> out["Patina grain"].shape
    (4, 4, 3)
    >>> del JOBS["film_grain"], RUNNERS["film_grain"]  # (the example's job goes again)

A later job reads a ``file`` output with ``Input("file", name)`` (a dict of
arrays); ``Input("layers_by_prefix", "object")`` gives every layer named
``object...`` as :class:`PlacedLayer` (name, pixels, offset). A new input
role is one :func:`role` handler in :mod:`.roles`, with the :class:`Choice`
entries of what the user may pick instead of the named item (the plug-ins make
their procedure arguments and combo boxes from :func:`choices`). A job fast
enough to follow a control says how the dialogs preview it with
``Job(preview="session")`` (its session makes a change fast) or ``"reduced"``
(it runs on its image and paths reduced to the pane; those roles only); the
hosts ask for a preview with :attr:`Request.preview` and :func:`run_job`
composites its layers over the image.

Adding a method takes: its core package (``core/patina/<method>/``, validating
its parameters with :func:`patina.validate.check_parameters` and its spec), one
spec module in :mod:`patina.specs` (named in :data:`patina.specs.SPECS`), one
job module here (named in :data:`patina.hosts.methods.MODULES`) and one
command module (``register`` with :func:`patina.specs.add_options`; named in
:data:`patina.commands.MODULES`, and in ``DEMOS`` if it has a demo);
``docs/parameters.md`` follows from ``python -m patina.specs``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .help import HELP_FOLDER, help_page, write_help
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
    Choice,
    Host,
    PlacedLayer,
    action_name,
    check_params,
    choices,
    collect,
    is_named,
    path_role,
    procedure_name,
    property_name,
    role,
)

#: The modules a plug-in needs without the core (what ``install-plugin`` copies), and
#: :mod:`patina.naming`, copied into the same folder (:mod:`.roles` imports it there).
STDLIB_MODULES = ("__init__", "help", "jobs", "protocol", "remote", "roles")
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
    "HELP_FOLDER",
    "JOBS",
    "JOBS_FILE",
    "PATH_ROLES",
    "ROLES",
    "SCRIBBLES_LAYER",
    "SHARED_MODULES",
    "STDLIB_MODULES",
    "Bridge",
    "Choice",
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
    "choices",
    "close_bridges",
    "collect",
    "dump_jobs",
    "get_job",
    "help_page",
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
    "write_help",
    "write_npy",
]


def __getattr__(name: str) -> Any:
    if name == "run_job":
        from .run import run_job

        return run_job
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
