"""``patina install-plugin HOST``: install a host's plug-in for the current user.

The hosts are those of :mod:`._plugins` (``gimp``, ``krita``, ...); each
installs its plug-in with a config naming the Python the jobs run in when the
host's own cannot import the core (the bridge).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from ._plugins import HOSTS, hosts, python_ok

__all__ = ["install"]


def install(host: str, folder: Path | None = None, python: str | None = None) -> Path:
    """Install ``host``'s plug-in into ``folder`` (default: the user's), bridging to ``python``.

    Raises
    ------
    InputError
        An unknown host, or a Python that cannot run ``-m patina.bridge``.
    """
    known = hosts()
    if host not in known:
        raise InputError("host", f"one of {', '.join(known)}", host)
    python = python or sys.executable
    ok, line = python_ok(python, "-m", "patina.bridge", "check")
    if not ok:
        raise InputError("--python", "a Python that can run `-m patina.bridge`", python, line)
    return known[host].install(folder or known[host].folder(), python)


def run(args: argparse.Namespace) -> int:
    from ..hosts import CONFIG_NAME

    host = hosts()[args.host]
    folder = Path(args.dir) if args.dir else host.folder()
    target = install(args.host, folder, args.python)
    print(f"installed the {host.label} plug-in in {target}")
    print(f"config {target / CONFIG_NAME}: bridge Python {args.python or sys.executable}")
    for key, value in host.report(folder)[1:]:
        print(f"{key}: {value}")
    if host.after:
        print(host.after)
    return 0


def register(sub) -> None:
    names = list(HOSTS)
    parser = sub.add_parser(
        "install-plugin", help=f"install a host's plug-in for this user ({', '.join(names)})",
        description="Install a host's plug-in for the current user and write its config.")
    parser.add_argument("host", choices=names, help="which host's plug-in")
    parser.add_argument("--dir", help="the host's plug-ins folder (default: the user's, as "
                        "`patina doctor` shows)")
    parser.add_argument("--python", help="the Python the plug-in runs the core with when the "
                        "host's own cannot import it (default: this one)")
    parser.set_defaults(func=run)
