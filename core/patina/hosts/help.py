"""Help pages of the jobs, made from their descriptions, for the hosts' Help buttons.

:func:`write_help` writes one HTML page per job, an index, and the map of GIMP's
help system (``gimp-help.xml``: a procedure's help id to its page), in the layout
GIMP reads a plug-in's help domain from (``FOLDER/en/``); the Krita docker opens
the same pages. The plug-ins' installers call it, so the pages always describe
the jobs of the core they were installed from. Standard-library only: the plug-ins
find a page with :func:`help_page` without the core.
"""

from __future__ import annotations

import html
from collections.abc import Iterable
from pathlib import Path

from .jobs import Job, Param
from .roles import procedure_name

__all__ = ["HELP_FOLDER", "LOCALE", "help_page", "page_name", "write_help"]

#: The folder of the pages in an installed plug-in's folder.
HELP_FOLDER = "help"
#: The one locale of the pages (GIMP falls back to it from the user's language).
LOCALE = "en"


def page_name(job: Job) -> str:
    """The file name of ``job``'s page (``water_stains.html``)."""
    return f"{job.name}.html"


def help_page(plugin_folder: str | Path, job: Job) -> Path:
    """Where ``job``'s page is in an installed plug-in's folder."""
    return Path(plugin_folder) / HELP_FOLDER / LOCALE / page_name(job)


def _value(param: Param, value: object) -> str:
    if param.kind == "bool":
        return "on" if value else "off"
    if param.kind == "choice":
        return dict(param.choices).get(value, str(value))
    if param.kind == "color":
        return "#" + "".join(f"{round(255 * float(c)):02x}" for c in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def _range(param: Param) -> str:
    if param.kind in ("float", "int") and param.low is not None and param.high is not None:
        return f"{_value(param, param.low)} to {_value(param, param.high)}"
    if param.kind == "choice":
        return ", ".join(label for _, label in param.choices)
    return ""


def _page(job: Job, jobs: list[Job]) -> str:
    e = html.escape
    inputs = "".join(f"<li>{e(item.help)}{'' if item.required else ' (optional)'}</li>"
                     for item in job.inputs)
    rows = "".join(f"<tr><td>{e(p.label)}</td><td>{e(_value(p, p.default))}</td>"
                   f"<td>{e(_range(p))}</td><td>{e(p.help)}</td></tr>" for p in job.params)
    others = " | ".join(f'<a href="{page_name(j)}">{e(j.label)}</a>' for j in jobs)
    return (f'<!DOCTYPE html>\n<html lang="{LOCALE}"><head><meta charset="utf-8">'
            f"<title>Patina: {e(job.label)}</title></head><body>\n"
            f"<h1>{e(job.label)}</h1>\n<p>{e(job.help)}</p>\n"
            f"<h2>What it reads</h2>\n<ul>{inputs}</ul>\n"
            f"<h2>Parameters</h2>\n<table><tr><th>Parameter</th><th>Default</th>"
            f"<th>Range</th><th>What it does</th></tr>{rows}</table>\n"
            f'<p><a href="index.html">Patina</a>: {others}</p>\n</body></html>\n')


def write_help(folder: Path, jobs: Iterable[Job]) -> Path:
    """Write the pages of ``jobs`` into ``folder/en/``; returns that folder.

    Besides ``NAME.html`` per job: ``index.html`` (every job, in menu order) and
    ``gimp-help.xml``, which maps each GIMP procedure's help id (its name,
    ``patina-water-stains``) to its page.
    """
    jobs = list(jobs)
    target = Path(folder) / LOCALE
    target.mkdir(parents=True, exist_ok=True)
    for job in jobs:
        (target / page_name(job)).write_text(_page(job, jobs), encoding="utf-8")
    items = "".join(f'<li><a href="{page_name(j)}">{html.escape(j.label)}</a>: '
                    f"{html.escape(j.help)}</li>" for j in jobs)
    (target / "index.html").write_text(
        f'<!DOCTYPE html>\n<html lang="{LOCALE}"><head><meta charset="utf-8"><title>Patina'
        f"</title></head><body>\n<h1>Patina</h1>\n<ul>{items}</ul>\n</body></html>\n",
        encoding="utf-8")
    mapping = "".join(f'  <help-item id="{procedure_name(j)}" ref="{page_name(j)}"/>\n'
                      for j in jobs)
    (target / "gimp-help.xml").write_text(
        f'<?xml version="1.0" encoding="UTF-8"?>\n<gimp-help>\n'
        f'  <help-item id="patina" ref="index.html"/>\n{mapping}</gimp-help>\n',
        encoding="utf-8")
    return target
