"""GIMP 3: where its plug-ins go, installing Patina's there and reporting on it.

The plug-in folder gets the plug-in file (executable, in a folder of the same
name, as GIMP requires), a copy of the standard-library part of
:mod:`patina.hosts` with this core's job table (so the plug-in runs even where
GIMP's Python has no numpy) and a config naming the Python the jobs run in
when GIMP's own cannot import this Patina.
"""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

from .. import __version__
from ..hosts import HELP_FOLDER, JOBS, read_config, write_config, write_help
from ..hosts.protocol import JobError
from ._plugins import PluginHost, plugin_source, python_ok, register, vendor_hosts

__all__ = ["PLUGIN_NAME", "folder", "install", "report"]

PLUGIN_NAME = "patina-gimp"     # plug-ins/patina-gimp/patina-gimp.py (not importable as patina)


def folder() -> Path:
    """The user's GIMP 3 plug-ins folder (``$GIMP3_DIRECTORY/plug-ins`` when set)."""
    if os.environ.get("GIMP3_DIRECTORY"):
        return Path(os.environ["GIMP3_DIRECTORY"]) / "plug-ins"
    config = Path(os.environ.get("XDG_CONFIG_HOME", Path.home() / ".config"))
    return config / "GIMP" / "3.0" / "plug-ins"


def install(plugins: Path, python: str) -> Path:
    """Install the GIMP plug-in into the plug-ins folder ``plugins``; return its folder."""
    source = plugin_source("gimp") / PLUGIN_NAME
    target = plugins / PLUGIN_NAME
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    script = target / f"{PLUGIN_NAME}.py"
    shutil.copyfile(source / f"{PLUGIN_NAME}.py", script)
    script.chmod(script.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    vendor_hosts(target)
    write_help(target / HELP_FOLDER, JOBS.values())  # the Help buttons' pages
    write_config(target, python, __version__)
    return target


def _gimp_python() -> str | None:
    """The Python GIMP starts the plug-in with: ``python3`` on PATH (its shebang)."""
    return shutil.which("python3")


def report(plugins: Path) -> list[tuple[str, str]]:
    """(item, value) rows: is the plug-in where GIMP looks, and which mode it would run in."""
    target = plugins / PLUGIN_NAME
    script = target / f"{PLUGIN_NAME}.py"
    if not script.is_file():
        return [("gimp plug-in", f"not installed in {plugins} (run `patina install-plugin "
                                 "gimp`)")]
    if not os.access(script, os.X_OK):
        return [("gimp plug-in", f"{script} is not executable: GIMP skips it")]
    rows = [("gimp plug-in", f"{script} (GIMP will find it)")]
    try:
        config = read_config(target)
    except JobError as err:
        return [*rows, ("gimp mode", f"broken: {err}")]
    python, version = config["python"], config.get("version", "")
    host_python = _gimp_python()
    if host_python and python_ok(host_python, "-c", "import patina, sys; "
                                 f"sys.exit(patina.__version__ != {version!r})")[0]:
        return [*rows, ("gimp mode", f"in-process ({host_python} imports Patina {version})")]
    ok, line = python_ok(python, "-m", "patina.hosts.server", "check")
    state = f"bridge through {python}" if ok else f"broken: the bridge Python fails ({line})"
    return [*rows, ("gimp mode", state)]


register(PluginHost("gimp", "GIMP 3", folder, install, report,
                    after="restart GIMP; the filters are under Filters > Patina"))
