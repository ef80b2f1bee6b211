"""Krita 5.2: where its Python plug-ins go, installing Patina's there and reporting on it.

The user's ``pykrita`` folder gets the ``patina_krita`` package (with a copy of
the standard-library part of :mod:`patina.hosts`, this core's job table and a
config naming the bridge's Python: official Krita builds ship no numpy) and
its ``.desktop`` file; the action file goes into ``actions/`` beside
``pykrita/`` (both in Krita's resources folder), and the plug-in is enabled in
``kritarc``. The install logic is the Krita plug-in's (branch ``krita``), moved
here onto the host registry.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

from .. import __version__
from ..hosts import CONFIG_NAME, HELP_FOLDER, JOBS, read_config, write_config, write_help
from ..hosts.protocol import JobError
from ._plugins import VENDORED, PluginHost, plugin_source, python_ok, register, vendor_hosts

__all__ = ["PLUGIN_NAME", "enable_in_kritarc", "folder", "install", "kritarc_path", "report"]

PLUGIN_NAME = "patina_krita"   # pykrita/patina_krita/ (a package), .desktop, actions/.action


def folder() -> Path:
    """The user's ``pykrita`` folder (Linux: ``${XDG_DATA_HOME:-~/.local/share}/krita/pykrita``)."""
    if sys.platform == "win32":
        return Path(os.environ.get("APPDATA", Path.home())) / "krita" / "pykrita"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Application Support" / "krita" / "pykrita"
    data = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return data / "krita" / "pykrita"


def kritarc_path() -> Path:
    """The user's kritarc (Linux: ``${XDG_CONFIG_HOME:-~/.config}/kritarc``)."""
    if sys.platform == "win32":
        return Path(os.environ.get("LOCALAPPDATA", Path.home())) / "kritarc"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Preferences" / "kritarc"
    return Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config") / "kritarc"


def _enabled(kritarc: Path, plugin: str = PLUGIN_NAME) -> bool:
    group = None
    lines = kritarc.read_text(encoding="utf-8").splitlines() if kritarc.is_file() else []
    for line in lines:
        if line.startswith("["):
            group = line.strip()
        elif group == "[python]" and line.split("=", 1)[0].strip() == f"enable_{plugin}":
            return line.split("=", 1)[1].strip().lower() == "true"
    return False


def enable_in_kritarc(kritarc: Path, plugin: str = PLUGIN_NAME) -> None:
    """Set ``enable_<plugin>=true`` in kritarc's ``[python]`` group; every other line stays.

    A line-based edit, not a config parser: Krita's file keeps its keys' case,
    comments and order exactly as they were. Written atomically.
    """
    key = f"enable_{plugin}"
    lines = kritarc.read_text(encoding="utf-8").splitlines() if kritarc.is_file() else []
    start = next((i for i, line in enumerate(lines) if line.strip() == "[python]"), None)
    if start is None:
        lines += ([""] if lines and lines[-1].strip() else []) + ["[python]", f"{key}=true"]
    else:
        end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("[")),
                   len(lines))
        found = next((i for i in range(start + 1, end)
                      if lines[i].split("=", 1)[0].strip() == key), None)
        if found is None:
            while end > start + 1 and not lines[end - 1].strip():
                end -= 1  # keep the blank line before the next group
            lines.insert(end, f"{key}=true")
        else:
            lines[found] = f"{key}=true"
    kritarc.parent.mkdir(parents=True, exist_ok=True)
    tmp = kritarc.with_name(kritarc.name + ".patina-tmp")
    tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    os.replace(tmp, kritarc)


def install(pykrita: Path, python: str, kritarc: Path | None = None) -> Path:
    """Install the Krita plug-in into the ``pykrita`` folder and enable it; return its folder."""
    source = plugin_source("krita")
    target = pykrita / PLUGIN_NAME
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(source / PLUGIN_NAME, target,
                    ignore=shutil.ignore_patterns("__pycache__", VENDORED, CONFIG_NAME))
    shutil.copyfile(source / f"{PLUGIN_NAME}.desktop", pykrita / f"{PLUGIN_NAME}.desktop")
    actions = pykrita.parent / "actions"
    actions.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(source / f"{PLUGIN_NAME}.action", actions / f"{PLUGIN_NAME}.action")
    vendor_hosts(target)
    write_help(target / HELP_FOLDER, JOBS.values())  # the Help buttons' pages
    write_config(target, python, __version__)
    enable_in_kritarc(kritarc or kritarc_path())
    return target


def report(pykrita: Path, kritarc: Path | None = None) -> list[tuple[str, str]]:
    """(item, value) rows: is the plug-in where Krita looks, enabled, and its bridge's state."""
    target = pykrita / PLUGIN_NAME
    if not (target / "__init__.py").is_file():
        return [("krita plug-in", f"not installed in {pykrita} (run `patina install-plugin "
                                  "krita`)")]
    kritarc = kritarc or kritarc_path()
    enabled = "enabled" if _enabled(kritarc) else f"not enabled in {kritarc}"
    rows = [("krita plug-in", f"{target} ({enabled})")]
    try:
        python = read_config(target)["python"]
    except JobError as err:
        return [*rows, ("krita bridge", f"broken: {err}")]
    ok, line = python_ok(python, "-m", "patina.hosts.server", "check")
    # Krita's own Python is inside Krita: the plug-in runs in-process when it imports the core
    state = f"{python} (when Krita's Python cannot import Patina)" if ok else \
        f"broken: the bridge Python fails ({line})"
    return [*rows, ("krita bridge", state)]


register(PluginHost("krita", "Krita 5", folder, install, report,
                    after="restart Krita (not while this ran: it rewrites kritarc when it "
                    "quits); the methods are under Tools > Patina and in Settings > Dockers > "
                    "Patina"))
