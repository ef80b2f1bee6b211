"""``python -m patina.bridge``: run a host's job in this Python.

::

    python -m patina.bridge run [--watch-stdin] FOLDER   # FOLDER/job.json -> FOLDER/result.json
    python -m patina.bridge check                        # prints this Python and Patina's version

``run`` reads the job a plug-in wrote with :func:`patina.hosts.protocol.save_request`,
runs it with :func:`patina.hosts.run_job` and writes the layers and selection as
.npy files. Its stdout carries one event per line: ``progress FRACTION
MESSAGE``, then ``done``, ``error MESSAGE`` or ``cancelled``. With
``--watch-stdin`` a line ``cancel`` on stdin, or stdin closing (the host has
gone), stops the work at the next progress report. Exit status: 0 done,
2 error in the job's inputs, 3 cancelled, 1 anything else (traceback on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import traceback

from . import __version__
from .errors import Cancelled
from .hosts import JobCancelled, JobError, load_request, progress_line, run_job, save_result

__all__ = ["main"]


def _say(line: str) -> None:
    print(line, flush=True)


def _watch(stdin, stop: threading.Event) -> None:
    """Set ``stop`` on a ``cancel`` line or when stdin closes."""
    for line in stdin:
        if line.strip() == "cancel":
            break
    stop.set()


def run(folder: str, watch_stdin: bool) -> int:
    stop = threading.Event()
    if watch_stdin:
        threading.Thread(target=_watch, args=(sys.stdin, stop), daemon=True).start()

    def progress(fraction: float, message: str) -> None:
        if stop.is_set():
            raise Cancelled("the host cancelled the job")
        _say(progress_line(fraction, message))

    try:
        request, version = load_request(folder)
        if version != __version__:
            raise JobError(f"the plug-in was installed from Patina {version} but the bridge runs "
                           f"Patina {__version__}: run `python -m patina install-plugin` again")
        result = run_job(request, progress)
        if stop.is_set():
            raise JobCancelled("the host cancelled the job")
        save_result(folder, result)
    except JobCancelled:
        _say("cancelled")
        return 3
    except JobError as err:
        _say(f"error {' '.join(str(err).split())}")
        return 2
    except Exception as err:  # a bug: the host shows the message, stderr keeps the traceback
        traceback.print_exc()
        _say(f"error internal error in Patina: {type(err).__name__}: {' '.join(str(err).split())}")
        return 1
    _say("done")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m patina.bridge", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    run_parser = sub.add_parser("run", help="run the job in FOLDER")
    run_parser.add_argument("folder")
    run_parser.add_argument("--watch-stdin", action="store_true",
                            help="stop on a 'cancel' line or when stdin closes")
    sub.add_parser("check", help="print this Python and Patina's version as JSON")
    args = parser.parse_args(argv)
    if args.command == "check":
        _say(json.dumps({"python": sys.executable, "version": __version__}))
        return 0
    return run(args.folder, args.watch_stdin)


if __name__ == "__main__":
    sys.exit(main())
