"""The jobs of the core's methods: one module per method, each registering its jobs.

Importing this package imports the modules of :data:`MODULES`, in menu order,
and each module's :func:`patina.hosts.jobs.register` calls add its jobs (with
their runners) to :data:`patina.hosts.JOBS`. A job's parameters are made from
the method's spec (:mod:`patina.specs`) by :func:`job_params`, so they cannot
drift from the core, the CLI or the docs.

- :mod:`.propagation`: Segment, Colorize, Recolor and Tone (thesis chapter 6).
- :mod:`.reflection`: Reflection Matte and Reflection Composite (chapter 5).
- :mod:`.stains`: Water Stains (chapter 3).
- :mod:`.weathering`: Weather, Deweather, Weathering Brush and Transfer (chapter 4).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable

from ...specs import Parameter, Spec
from ..jobs import Param

__all__ = ["MODULES", "host_param", "job_params"]

#: The job modules, in the order the hosts' menus show their jobs (as ``patina --help``
#: and the demo show the methods).
MODULES = ("propagation", "reflection", "stains", "weathering")


def host_param(p: Parameter) -> Param:
    """The dialog parameter of a spec's parameter.

    An open end shows as ``end + step`` (a dialog's range is closed); an ``int``
    whose default is None (chosen by the method) shows 0 for it. The label carries the
    unit and what 0 means there: "Wave filter size (px, 0: from the waves)"; the help (the
    tooltip) ends with the thesis's term and symbol: "Thesis: absorptivity (k_a, Eq. 3.1)."
    """
    # The tooltip names the thesis's term and symbol; the label keeps the trade's word.
    tip = (f"{p.help} Thesis: {p.name.replace('_', ' ')} ({p.symbol})." if p.symbol
           else p.help)
    if p.kind == "color":  # RGB in [0, 1], from a hex text as the core reads it
        from ...validate import parse_color

        rgb = parse_color(p.default).tolist() if isinstance(p.default, str) else p.default
        return Param(p.name, p.label, "color", list(rgb), help=tip)
    if p.kind == "choice":
        return Param(p.name, p.label, "choice", p.default, choices=p.choices, help=tip)
    if p.kind == "bool":
        return Param(p.name, p.label, "bool", p.default, help=tip)
    low = p.low + p.step if p.low_open else p.low
    high = p.high - p.step if p.high_open else p.high
    default, notes = p.default, [p.unit] if p.unit else []
    if default is None:
        low, default = 0, 0
        notes.append(f"0: {p.auto}")
    label = f"{p.label} ({', '.join(notes)})" if notes else p.label
    return Param(p.name, label, p.kind, default, low, high, help=tip)


def job_params(spec: Spec, names: Iterable[str] | None = None) -> tuple[Param, ...]:
    """The dialog parameters of ``spec``'s parameters called ``names`` (default: all)."""
    return tuple(host_param(p) for p in spec.select(names))


for _module in MODULES:
    importlib.import_module(f"{__name__}.{_module}")
