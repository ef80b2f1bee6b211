"""``python -m patina.hosts.server``: run a host's jobs in this Python.

::

    python -m patina.hosts.server --serve                     # 'run FOLDER', 'paths FOLDER'
    python -m patina.hosts.server --serve --socket PATH [--parent PID] [--detach]  # a socket
    python -m patina.hosts.server run [--watch-stdin] FOLDER  # job.json -> result.json
    python -m patina.hosts.server check                       # this Python, Patina's version

``--serve`` is what the plug-ins start, once per host session: it runs one job
per ``run FOLDER`` line on stdin, each answered as ``run`` answers, loads the
methods in a thread from the start (:func:`patina.hosts.run.warm`), keeps the
jobs' sessions (:mod:`patina.hosts.run`) between them, stops the job in
progress on a ``cancel`` line and exits when stdin closes. A ``paths FOLDER``
line turns the SVG texts in ``FOLDER/paths.json`` into strokes in
``FOLDER/strokes.json`` (:func:`patina.hosts.run.svg_strokes`), answered ``done`` or ``error
MESSAGE``: a host whose vector shapes come as SVG (Krita) reads them with the
core's reader in the same process, even when its own Python cannot import the
core. With ``--socket``
it listens on a Unix socket instead and serves one connection after another
the same way (a connection closing cancels its job), until the process
``--parent`` (the host) has gone: for hosts such as GIMP whose plug-in
processes last one run each, so that no pipe outlives them; ``--detach`` serves
from a process of a session of its own and exits once it listens (what a plug-in
starts: :func:`detached`).

``run`` reads the job a plug-in wrote with :func:`patina.hosts.protocol.save_request`,
runs it with :func:`patina.hosts.run_job` and writes the layers, selection and
files with :func:`patina.hosts.protocol.save_result`. Its stdout carries one
event per line: ``progress FRACTION MESSAGE``, then ``done``, ``error MESSAGE``
or ``cancelled``. With ``--watch-stdin`` a line ``cancel`` on stdin, or stdin
closing (the host has gone), stops the work at the next progress report.
Exit status: 0 done, 2 error in the job's inputs, 3 cancelled, 1 anything else
(traceback on stderr).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import queue
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import TextIO

from .. import __version__
from ..errors import Cancelled
from . import JobCancelled, JobError, load_request, progress_line, run_job, save_result
from .remote import PATHS_FILE, STROKES_FILE
from .run import svg_strokes, warm_in_background

__all__ = ["detached", "main", "paths_folder", "run_folder", "serve", "serve_socket"]


class _Events:
    """Writes event lines to the host; a host that has gone makes ``lost`` true."""

    def __init__(self, stream: TextIO):
        self.stream = stream
        self.lost = False

    def say(self, line: str) -> None:
        if self.lost:
            return
        try:
            self.stream.write(line + "\n")
            self.stream.flush()
        except (OSError, ValueError):  # a closed pipe or socket: nobody listens any more
            self.lost = True


def _check_version(version: str) -> None:
    if version != __version__:
        raise JobError(f"the plug-in was installed from Patina {version} but the bridge runs "
                       f"Patina {__version__}: run `python -m patina install-plugin` again")


def run_folder(folder: str, stopped: Callable[[], bool], events: _Events | None = None) -> int:
    """Run the job in ``folder``, saying its events; the exit status of ``run``.

    ``stopped()`` is asked at every progress report; True cancels the job (so does
    a host that stopped listening).
    """
    events = events or _Events(sys.stdout)

    def progress(fraction: float, message: str) -> None:
        if stopped() or events.lost:
            raise Cancelled("the host cancelled the job")
        events.say(progress_line(fraction, message))

    def job() -> None:
        request, version = load_request(folder)
        _check_version(version)
        result = run_job(request, progress)
        if stopped() or events.lost:
            raise JobCancelled("the host cancelled the job")
        save_result(folder, result)

    return _answer(events, job)


def _answer(events: _Events, work: Callable[[], None]) -> int:
    """Run ``work`` and say how it ended: ``done``, ``cancelled`` or ``error MESSAGE``.

    Returns 0, 3 when cancelled, 2 for an error in the input, 1 for anything
    else (a bug: the host shows the message, stderr keeps the traceback). The
    bridge stays for the next command either way.
    """
    try:
        work()
    except JobCancelled as err:  # the log says so: a host that hung up hears nothing
        print(f"patina.hosts.server: {err}", file=sys.stderr, flush=True)
        events.say("cancelled")
        return 3
    except JobError as err:
        events.say(f"error {' '.join(str(err).split())}")
        return 2
    except Exception as err:
        traceback.print_exc()
        events.say(f"error internal error in Patina: {type(err).__name__}: "
                   f"{' '.join(str(err).split())}")
        return 1
    events.say("done")
    return 0


def paths_folder(folder: str, events: _Events) -> int:
    """Read the SVG texts in ``folder`` and write their strokes, saying ``done`` or ``error``.

    ``FOLDER/paths.json`` holds ``{"version": ..., "svgs": [SVG text, ...]}``;
    ``FOLDER/strokes.json`` gets :func:`patina.hosts.run.svg_strokes` of them. Returns 0, 2 for an
    error in the input, 1 for anything else (traceback on stderr).
    """
    def job() -> None:
        try:
            doc = json.loads((Path(folder) / PATHS_FILE).read_text(encoding="utf-8"))
            version, svgs = doc["version"], doc["svgs"]
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise JobError(f"bridge: unreadable paths in {folder} ({err})") from None
        if not isinstance(svgs, list) or not all(isinstance(s, str) for s in svgs):
            raise JobError("bridge: expected a list of SVG texts in paths.json")
        _check_version(version)
        (Path(folder) / STROKES_FILE).write_text(json.dumps(svg_strokes(svgs)), encoding="utf-8")

    return _answer(events, job)


def run(folder: str, watch_stdin: bool) -> int:
    stop = threading.Event()
    if watch_stdin:
        def watch() -> None:
            for line in sys.stdin:
                if line.strip() == "cancel":
                    break
            stop.set()

        threading.Thread(target=watch, daemon=True).start()
    return run_folder(folder, stop.is_set)


def serve(stdin: TextIO | None = None, stdout: TextIO | None = None) -> int:
    """Run the jobs named on ``stdin`` (``run FOLDER`` lines) until it closes.

    A ``cancel`` line stops the job in progress; ``stdin`` closing stops it too.
    The jobs' sessions stay in this process between runs. A ``paths FOLDER``
    line reads vector shapes (:func:`paths_folder`). Returns 0.
    """
    stdin = sys.stdin if stdin is None else stdin
    events = _Events(sys.stdout if stdout is None else stdout)
    commands: queue.Queue[str | None] = queue.Queue()
    cancel, closed = threading.Event(), threading.Event()

    def read() -> None:
        try:
            for line in stdin:
                if line.strip() == "cancel":
                    cancel.set()
                elif line.strip():
                    commands.put(line.strip())
        except (OSError, ValueError):
            pass
        closed.set()
        commands.put(None)

    threading.Thread(target=read, daemon=True).start()
    while (command := commands.get()) is not None:
        verb, _, folder = command.partition(" ")
        if verb not in ("run", "paths") or not folder:
            events.say(f"error bridge: unknown command {command!r}")
            continue
        cancel.clear()  # a late cancel of the job before (its line came before this one)
        if verb == "paths":
            paths_folder(folder, events)
        else:
            run_folder(folder, lambda: cancel.is_set() or closed.is_set(), events)
    return 0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    return True


def serve_socket(path: str | Path, parent: int | None = None, poll: float = 2.0) -> int:
    """:func:`serve` each connection to the Unix socket ``path`` in turn.

    Runs until the process ``parent`` has gone (checked every ``poll`` seconds
    between connections); the socket file is removed on the way out.
    """
    path = Path(path)
    path.unlink(missing_ok=True)  # the caller found nobody listening there
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    # Bound and listening under a temporary name first, then renamed into place: a client
    # that sees the path can connect (bound but not yet listening, it was refused).
    staged = path.with_name(f".{os.getpid()}.sock")  # no longer than most names: the limit
    try:
        staged.unlink(missing_ok=True)
        listener.bind(str(staged))
        staged.chmod(0o600)
        listener.listen(4)
        os.replace(staged, path)
        listener.settimeout(poll)
        while parent is None or _alive(parent):
            try:
                connection, _ = listener.accept()
            except TimeoutError:
                continue
            connection.settimeout(None)
            reader = connection.makefile("r", encoding="utf-8", errors="replace")
            writer = connection.makefile("w", encoding="utf-8")
            try:
                serve(reader, writer)
            finally:  # a host that hung up mid-job leaves a broken pipe to flush: no matter
                for stream in (reader, writer, connection):
                    with contextlib.suppress(OSError):
                        stream.close()
    finally:
        listener.close()
        staged.unlink(missing_ok=True)
        path.unlink(missing_ok=True)
    return 0


def detached(serve: Callable[[], int], path: Path, poll: float = 0.05) -> int:
    """Run ``serve`` (listening on the socket ``path``) in a child of a new session; return 0
    once ``path`` is there, or the child's exit status (1 for a signal) if it ends before.

    The child is nobody's to wait for once this process has gone (init reaps it): a host's
    short-lived process can start a bridge that outlives it without keeping a handle on a
    process that is still running when it exits.
    """
    path.unlink(missing_ok=True)  # the caller found nobody listening there
    pid = os.fork()
    if pid == 0:  # the bridge
        code = 1
        try:
            os.setsid()
            code = serve()
        except BaseException:
            traceback.print_exc()
        finally:
            os._exit(code)
    while True:
        ended, status = os.waitpid(pid, os.WNOHANG)
        if ended:
            return max(os.waitstatus_to_exitcode(status), 1)
        if path.exists():
            return 0
        time.sleep(poll)


def _warming(serving: Callable[[], int]) -> int:
    """``serving()`` while a thread loads the methods (:func:`patina.hosts.run.warm`): the
    host's first job, which comes seconds later, then finds them loaded (a job that comes
    sooner waits on the same imports)."""
    warm_in_background()
    return serving()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m patina.hosts.server", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--serve", action="store_true",
                        help="run the jobs named on stdin ('run FOLDER' lines) until it closes")
    parser.add_argument("--socket", metavar="PATH",
                        help="with --serve: listen on this Unix socket instead of stdin")
    parser.add_argument("--parent", type=int, metavar="PID",
                        help="with --socket: exit once this process has gone")
    parser.add_argument("--detach", action="store_true",
                        help="with --socket: serve from a process of a session of its own; "
                             "this one exits once it listens (0) or has failed")
    sub = parser.add_subparsers(dest="command")
    run_parser = sub.add_parser("run", help="run the job in FOLDER")
    run_parser.add_argument("folder")
    run_parser.add_argument("--watch-stdin", action="store_true",
                            help="stop on a 'cancel' line or when stdin closes")
    sub.add_parser("check", help="print this Python and Patina's version as JSON")
    args = parser.parse_args(argv)
    if args.serve and args.socket and args.detach:
        return detached(lambda: _warming(lambda: serve_socket(args.socket, args.parent)),
                        Path(args.socket))
    if args.serve:
        return _warming(lambda: serve_socket(args.socket, args.parent) if args.socket
                        else serve())
    if args.command is None:
        parser.error("a command (run, check) or --serve is required")
    if args.command == "check":
        print(json.dumps({"python": sys.executable, "version": __version__}), flush=True)
        return 0
    return run(args.folder, args.watch_stdin)


if __name__ == "__main__":
    sys.exit(main())
