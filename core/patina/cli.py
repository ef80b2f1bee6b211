"""The ``patina`` command.

Each subcommand lives in a module of :mod:`patina.commands` (the list
:data:`patina.commands.MODULES`, in ``--help``'s order) that defines
``register(subparsers)``; the module's parser sets ``func(args) -> int``.
Building the parser imports no method: ``patina --version`` and
``patina COMMAND --help`` start in a fraction of a second. The
CLI is the only place that prints: a wrong argument on the command line, or
an :class:`patina.InputError` (renamed to the CLI option when it names a
Python argument), becomes one line on stderr and exit status 2, with nothing
written and no warning printed before it; any other exception is a bug and
keeps its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import warnings
from collections.abc import Sequence

from . import __version__, commands
from .errors import Cancelled, InputError

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """argparse with errors on one line, pointing to ``--help`` (subparsers inherit it)."""

    def error(self, message: str):
        message = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :mod:`patina.commands`."""
    parser = _Parser(
        prog="patina",
        description="Real-world appearance for photographs (Endo 2017): water-flow stains, "
        "weathering with geometric details (weather, deweather, weather-transfer), "
        "reflection matting and compositing on water, and edit propagation from colour strokes "
        "(segment, colorize, recolor, tone). The same "
        "methods run in GIMP 3 as filters and in Krita 5 from its Patina docker (patina "
        "install-plugin gimp|krita).",
    )
    parser.add_argument("--version", action="version", version=f"patina {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in commands.MODULES:
        importlib.import_module(f"{commands.__name__}.{name}").register(sub)
    for subparser in sub.choices.values():
        subparser.set_defaults(_options=_option_names(subparser))
    return parser


def _option_names(parser: argparse.ArgumentParser) -> dict[str, str]:
    """Python argument -> the CLI option that sets it (``water_amount`` -> ``--water-amount``)."""
    names = {}
    for action in parser._actions:
        if action.dest in (argparse.SUPPRESS, "help"):
            continue
        long = [o for o in action.option_strings if o.startswith("--")]
        names[action.dest] = long[0] if long else action.dest
    return names


def cli_error(err: InputError, options: dict[str, str]) -> InputError:
    """``err`` naming the CLI option for the Python argument it names, if there is one.

    ``sources[2]`` finds ``--source``; names already options are kept.
    """
    base = re.sub(r"\[.*$", "", err.name)
    for candidate in (base, base[:-1] if base.endswith("s") else None):
        if candidate and candidate in options:
            return err.renamed(options[candidate])
    return err


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    # Warnings (NumPy's among them) are held back: dropped when the run ends in a one-line
    # error, shown after a run that succeeds.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            status = int(args.func(args) or 0)
        except InputError as err:
            print(f"patina {args.command}: error: {cli_error(err, args._options)}",
                  file=sys.stderr)
            return 2
        except MemoryError:
            print(f"patina {args.command}: error: out of memory: the image is too large for "
                  "this machine's free memory; downscale or crop it", file=sys.stderr)
            return 2
        except Cancelled:
            print(f"patina {args.command}: cancelled", file=sys.stderr)
            return 130
        except KeyboardInterrupt:
            print(f"patina {args.command}: interrupted, nothing written", file=sys.stderr)
            return 130
    for w in caught:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
    return status
