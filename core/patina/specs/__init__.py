"""One description per method: every user parameter written once.

A method's spec (:class:`Spec`, one module here per method) lists its
parameters (:class:`Parameter`: name, kind, default, range and whether its ends
are open, unit, label, help text, the thesis's symbol). Everything else is made
from it:

- the core's checks: :func:`patina.validate.check_parameters`, called by the
  method (and its parameters dataclass) with the spec;
- the CLI's options and their ``--help``: :func:`add_options`;
- the host jobs' dialog parameters: :func:`patina.hosts.methods.job_params`;
- the parameter tables of ``docs/parameters.md``: :func:`markdown_table`
  (``python -m patina.specs`` rewrites the file; a test checks it is current).

This package is standard-library data only (no numpy): the CLI builds its
parser from it without importing the methods, and a host plug-in's copy of
the host layer can read it.

- :mod:`.stains`: water-flow stains (thesis chapter 3).
- :mod:`.propagation`: edit propagation (thesis chapter 6).
- :mod:`.weathering`: weathering with geometric details (thesis chapter 4).
- :mod:`.reflection`: reflection matting and compositing (thesis chapter 5).
- :mod:`.__main__`: ``python -m patina.specs docs/parameters.md``.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

__all__ = ["KINDS", "SPECS", "Parameter", "Spec", "add_options", "load", "markdown_table"]

#: Parameter kinds (the hosts' dialogs show each; see :data:`patina.hosts.jobs.PARAM_KINDS`).
KINDS = ("float", "int", "bool", "choice", "color")
#: The spec modules of this package, in the order users see the methods.
SPECS = ("propagation", "reflection", "stains", "weathering")


@dataclass(frozen=True)
class Parameter:
    """One user parameter of a method.

    Attributes
    ----------
    name : str
        The method's keyword (``snake_case``); the CLI's option is ``--name-with-dashes``.
    kind : str
        One of :data:`KINDS`.
    default : object
        The default; None for an ``auto`` parameter the method chooses itself.
    low, high : float, optional
        The range of a ``float`` or ``int`` parameter (None: unbounded).
    low_open, high_open : bool
        Whether ``low`` (``high``) itself is excluded.
    label : str
        What a dialog shows (and the docs' table).
    help : str
        One sentence: the CLI's ``--help``, the dialog's tooltip, the docs' table.
    unit : str
        The unit of the value (``px``, ``%``), empty if none.
    symbol : str
        The thesis's symbol and equation (``k_a, Eq. 3.1``), empty if none.
    odd : bool
        An ``int`` that must be odd.
    auto : str
        For a parameter that may be None: what None means (``from the waves``); a None
        default needs it.
    step : float
        The smallest step a dialog offers; an open end shows as ``low + step``.
    choices : tuple of (value, label)
        The values of a ``choice`` parameter, with what a dialog shows.
    metavar : str
        The name ``--help`` shows for the option's value (argparse's ``metavar``).
    cli : str or None
        The CLI's option where it is not :attr:`option`'s ``--name`` (``--no-name``
        for a flag that is on); "" where the CLI has none (the docs' table leaves
        its cell empty).
    """

    name: str
    kind: str
    default: object
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    label: str = ""
    help: str = ""
    unit: str = ""
    symbol: str = ""
    odd: bool = False
    auto: str = ""
    step: float = 0.0
    choices: tuple[tuple[str, str], ...] = ()
    metavar: str = "V"
    cli: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Parameter {self.name}: unknown kind {self.kind!r}")
        if self.default is None and not self.auto:
            raise ValueError(f"Parameter {self.name}: a None default needs `auto`")
        if self.kind in ("float", "int") and self.default is not None \
                and not self.contains(self.default):
            raise ValueError(f"Parameter {self.name}: default {self.default} outside "
                             f"{self.range_text()}")
        if self.kind == "choice" and self.default not in self.values():
            raise ValueError(f"Parameter {self.name}: default is not one of the choices")

    @property
    def option(self) -> str:
        """The CLI's option, ``--water-amount`` (``--no-refine`` for a flag that is on)."""
        if self.cli is not None:
            return self.cli
        flag_on = self.kind == "bool" and self.default
        return ("--no-" if flag_on else "--") + self.name.replace("_", "-")

    def values(self) -> tuple[str, ...]:
        """The values of a ``choice`` parameter."""
        return tuple(v for v, _ in self.choices)

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the range."""
        low_ok = self.low is None or (value > self.low if self.low_open else value >= self.low)
        high_ok = self.high is None or (value < self.high if self.high_open else value <= self.high)
        return low_ok and high_ok

    def range_text(self) -> str:
        """The range as an interval, ``(1, 3]``; empty for kinds without one."""
        if self.kind not in ("float", "int"):
            return ""
        low = "-inf" if self.low is None else f"{self.low:g}"
        high = "inf" if self.high is None else f"{self.high:g}"
        return (f"{'(' if self.low_open or self.low is None else '['}{low}, {high}"
                f"{')' if self.high_open or self.high is None else ']'}")

    def default_text(self) -> str:
        """The default as the docs and ``--help`` write it."""
        if self.default is None:
            return self.auto
        if isinstance(self.default, bool):
            return "on" if self.default else "off"
        if isinstance(self.default, float):
            return f"{self.default:g}"
        return str(self.default)

    def help_text(self) -> str:
        """``--help``'s text: the sentence, the range and unit, the default."""
        text = self.help.rstrip(".")
        if text[1:2].islower():  # a sentence, as --help writes it: "particles emitted ..."
            text = text[0].lower() + text[1:]
        if self.kind in ("float", "int"):
            text += f"; {self.range_text()}" + (f" {self.unit}" if self.unit else "")
            if self.odd:
                text += ", odd"
        if self.kind != "bool":
            text += f" (default {self.default_text()})"
        return text


@dataclass(frozen=True)
class Spec:
    """A method's parameters, in the order dialogs, ``--help`` and the docs show them."""

    method: str
    title: str
    parameters: tuple[Parameter, ...]

    def __post_init__(self) -> None:
        names = [p.name for p in self.parameters]
        if len(set(names)) != len(names):
            raise ValueError(f"Spec {self.method}: a parameter named twice")

    def __getitem__(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def __iter__(self) -> Iterator[Parameter]:
        return iter(self.parameters)

    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def defaults(self) -> dict[str, object]:
        """``{name: default}`` of every parameter."""
        return {p.name: p.default for p in self.parameters}

    def select(self, names: Iterable[str] | None) -> tuple[Parameter, ...]:
        """The parameters called ``names`` (all of them for None), in that order."""
        return self.parameters if names is None else tuple(self[n] for n in names)


def load(method: str) -> tuple[Spec, ...]:
    """The specs of ``method``'s module of this package (its ``SPECS``, or its ``SPEC``)."""
    module = importlib.import_module(f"{__name__}.{method}")
    return getattr(module, "SPECS", (module.SPEC,))


def _cli_type(parameter: Parameter):
    if parameter.kind == "int":
        return int
    if parameter.kind == "float":
        return float
    return str


def add_options(parser: argparse.ArgumentParser, spec: Spec,
                names: Iterable[str] | None = None, **types) -> None:
    """Add the CLI option of each parameter called ``names`` (default: all).

    ``bool`` parameters become flags (``--no-refine`` for one that is on);
    ``types`` gives the argparse type of an option by name where text needs
    parsing (a colour). The values are checked by the method, through the spec.
    """
    for p in spec.select(names):
        if not p.option:
            raise ValueError(f"{p.name}: the spec keeps it off the CLI (cli='')")
        text = p.help_text().replace("%", "%%")  # argparse expands %(default)s and the like
        if p.kind == "bool":
            if p.default:
                text = "do not " + text
            parser.add_argument(p.option, dest=p.name,
                                action="store_false" if p.default else "store_true", help=text)
        elif p.kind == "choice":
            parser.add_argument(p.option, choices=p.values(), default=p.default,
                                help=text)
        else:
            parser.add_argument(p.option, type=types.get(p.name, _cli_type(p)),
                                default=p.default, metavar=p.metavar, help=text)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def markdown_table(spec: Spec) -> str:
    """The spec's parameters as a Markdown table (for ``docs/parameters.md``)."""
    rows = ["| Parameter | CLI | Thesis | Default | Range | Unit | Meaning |",
            "|---|---|---|---|---|---|---|"]
    for p in spec:
        kind = {"choice": " / ".join(p.values()), "bool": "on / off",
                "color": "RGB in [0, 1]"}.get(p.kind, p.range_text() + (", odd" if p.odd else ""))
        rows.append("| " + " | ".join(_cell(c) for c in (
            f"`{p.name}` ({p.label})", f"`{p.option}`" if p.option else "", p.symbol,
            p.default_text(), kind,
            p.unit, p.help)) + " |")
    return "\n".join(rows)


def document() -> str:
    """The text of ``docs/parameters.md``: every method's table."""
    parts = ["# Parameters of each method",
             "",
             "Made from the specs in `core/patina/specs/` by `python -m patina.specs` (a test "
             "checks that this file is current): the same names, defaults and ranges are the "
             "Python keywords, the CLI's options and the GIMP and Krita dialogs. An open end "
             "of a range is written `(` or `)`."]
    for method in SPECS:
        for spec in load(method):
            parts += ["", f"## {spec.title}", "", markdown_table(spec)]
    return "\n".join(parts) + "\n"
