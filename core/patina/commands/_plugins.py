"""The hosts ``patina install-plugin`` and ``patina doctor`` know, and what they share.

Each host is a module ``_host_<name>.py`` next to this one, listed in
:data:`HOSTS`, that calls :func:`register` with a :class:`PluginHost`: where
the user's plug-ins go, how to install the plug-in there and what to report
about it. :func:`hosts` imports them, so neither command names a host (and
they do not import each other).
"""

from __future__ import annotations

import importlib
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

__all__ = ["HOSTS", "VENDORED", "PluginHost", "hosts", "plugin_source", "python_ok", "register",
           "vendor_hosts"]

#: The folder, next to a plug-in, holding its copy of the standard-library part of patina.hosts.
VENDORED = "patina_hosts"
#: The hosts by name, with the module that registers each, in the order users see them.
HOSTS = {"gimp": "_host_gimp", "krita": "_host_krita"}


@dataclass(frozen=True)
class PluginHost:
    """A host the plug-in commands know.

    Attributes
    ----------
    name : str
        As the commands spell it (``gimp``).
    label : str
        For messages (``GIMP 3``).
    folder : callable
        ``folder() -> Path``: the user's plug-in folder (what ``--dir`` replaces).
    install : callable
        ``install(folder, python) -> Path``: install the plug-in there, naming
        ``python`` for the bridge; returns where it went.
    report : callable
        ``report(folder) -> [(item, value)]``: whether the plug-in is there and in
        which mode it would run.
    after : str
        What the user does next (``restart GIMP; ...``).
    """

    name: str
    label: str
    folder: Callable[[], Path]
    install: Callable[[Path, str], Path]
    report: Callable[[Path], list[tuple[str, str]]]
    after: str = ""


_HOSTS: dict[str, PluginHost] = {}


def register(host: PluginHost) -> PluginHost:
    """Add ``host`` to the registry (from its ``_host_<name>`` module)."""
    _HOSTS[host.name] = host
    return host


def hosts() -> dict[str, PluginHost]:
    """Every host of :data:`HOSTS` by name, importing its module on first use."""
    for module in HOSTS.values():
        importlib.import_module(f"{__package__}.{module}")
    return {name: _HOSTS[name] for name in HOSTS}


def plugin_source(host: str) -> Path:
    """The plug-in sources of ``host``: inside the package (a wheel) or the checkout's.

    Raises
    ------
    InputError
        Neither is there.
    """
    packaged = Path(__file__).resolve().parents[1] / "plugins" / host
    checkout = Path(__file__).resolve().parents[3] / "plugins" / host
    for folder in (packaged, checkout):
        if folder.is_dir():
            return folder
    raise InputError("host", f"a Patina with its {host} plug-in (a wheel ships it in "
                     "patina/plugins/, a checkout in plugins/)", str(packaged), "not found")


def vendor_hosts(target: Path) -> Path:
    """Copy the standard-library part of :mod:`patina.hosts` into ``target/patina_hosts``
    with the job table of this core (``jobs.json``); returns that folder."""
    from ..hosts import JOBS, JOBS_FILE, SHARED_MODULES, STDLIB_MODULES, dump_jobs

    package = Path(__file__).resolve().parents[1]
    folder = target / VENDORED
    folder.mkdir(parents=True)
    for module in STDLIB_MODULES:
        shutil.copyfile(package / "hosts" / f"{module}.py", folder / f"{module}.py")
    for module in SHARED_MODULES:
        shutil.copyfile(package / f"{module}.py", folder / f"{module}.py")
    (folder / JOBS_FILE).write_text(dump_jobs(JOBS.values()), encoding="utf-8")
    return folder


def python_ok(python: str, *args: str) -> tuple[bool, str]:
    """Whether ``python args...`` exits with 0 (within a minute), with its last output line."""
    try:
        out = subprocess.run([python, *args], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as err:
        return False, str(err)
    lines = (out.stdout.strip() or out.stderr.strip()).splitlines()
    return out.returncode == 0, lines[-1] if lines else ""
