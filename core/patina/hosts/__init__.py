"""The host-neutral layer between Patina's methods and the GIMP and Krita plug-ins.

- :mod:`.jobs`: one description per method (inputs, parameters, outputs) from
  which the plug-ins build their procedures and dialogs.
- :mod:`.roles`: the conventions (selection, the ``scribbles`` layer, paths named
  ``source...``, ``terminal...``, ``mesh``) and :func:`collect`, which gathers a
  job's inputs from a host adapter.
- :mod:`.protocol`: rasters (raw bytes, no numpy needed), requests, results,
  the .npy files and stdout lines of the bridge.
- :mod:`.remote`: running a job through ``python -m patina.bridge`` in another Python.
- :mod:`.run`: running a job with the core in this Python (:func:`run_job`).

Everything but :mod:`.run` is standard-library only and imports nothing outside
this package, so ``patina install-plugin`` copies it next to a plug-in whose
host Python has no numpy; :func:`run_job` is imported on first use.
"""

from __future__ import annotations

from typing import Any

from .jobs import JOBS, Input, Job, Output, Param, get_job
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
from .remote import CONFIG_NAME, read_config, run_remote, write_config
from .roles import (
    PATH_ROLES,
    SCRIBBLES_LAYER,
    Host,
    check_params,
    collect,
    path_role,
    procedure_name,
    property_name,
)

#: The modules a plug-in needs without the core (what ``install-plugin`` copies).
STDLIB_MODULES = ("__init__", "jobs", "protocol", "remote", "roles")

__all__ = [
    "CONFIG_NAME", "JOBS", "PATH_ROLES", "SCRIBBLES_LAYER", "STDLIB_MODULES", "Host", "Input",
    "Job", "JobCancelled", "JobError", "Output", "Param", "Raster", "Request", "Result",
    "check_params", "collect", "get_job", "load_request", "load_result", "parse_line",
    "path_role", "procedure_name", "progress_line", "property_name", "read_config", "read_npy",
    "run_job", "run_remote", "save_request", "save_result", "write_config", "write_npy",
]


def __getattr__(name: str) -> Any:
    if name == "run_job":
        from .run import run_job

        return run_job
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
