"""Running a job in another Python, through ``python -m patina.hosts.server``.

For hosts whose own Python cannot import the core (no numpy or torch there):
one long-lived bridge process per host session (:class:`Bridge`) runs the jobs
in the Python named in the plug-in's config. Each request goes into a temporary
folder as ``job.json`` and .npy files, the bridge prints progress lines on
stdout, and the result comes back as .npy files, so no precision is lost on
the way. Cancelling (the host's progress callback raising :class:`JobCancelled`)
writes ``cancel`` to the bridge's stdin; the bridge ends when its stdin closes,
i.e. when the host process closes it or dies. The same process reads a host's
vector shapes given as SVG (:meth:`Bridge.paths`). Standard-library only.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from .protocol import JobCancelled, JobError, Request, Result, load_result, parse_line, save_request

__all__ = ["CONFIG_NAME", "PATHS_FILE", "STROKES_FILE", "Bridge", "bridge", "close_bridges",
           "read_config", "run_remote", "session_socket", "write_config"]

#: The config file next to an installed plug-in: {"python": ..., "version": ...}.
CONFIG_NAME = "patina-config.json"
#: A ``paths FOLDER`` command's files: SVG texts in, their strokes out.
PATHS_FILE, STROKES_FILE = "paths.json", "strokes.json"
#: How long a bridge started on a socket may take to listen.
STARTUP_SECONDS = 120


def write_config(folder: str | Path, python: str, version: str) -> Path:
    """Write the plug-in's config: the Python that has the core, and the core's version."""
    path = Path(folder) / CONFIG_NAME
    path.write_text(json.dumps({"python": python, "version": version}, indent=2) + "\n",
                    encoding="utf-8")
    return path


def read_config(folder: str | Path) -> dict:
    """The config in ``folder``.

    Raises
    ------
    JobError
        No readable config: the message says how to make one.
    """
    path = Path(folder) / CONFIG_NAME
    try:
        config = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(config.get("python"), str):
            raise ValueError("no 'python' entry")
    except (OSError, ValueError) as err:
        raise JobError(f"This Python cannot import Patina and {path} names no Python that can "
                       f"({err}). Run `python -m patina install-plugin` with a Python that has "
                       "Patina installed.") from None
    return config


class Bridge:
    """One long-lived ``python -m patina.hosts.server --serve`` process, for a host's session.

    Jobs go to it one at a time (``run FOLDER`` lines, event lines back), so the
    core is imported once and the jobs' sessions (a learned network, a
    decomposition) stay in that process between runs.

    Parameters
    ----------
    python : str
        The Python that runs the bridge (one that imports the core).
    version : str
        The Patina version the host side was installed from.
    socket : str or Path, optional
        Talk to the bridge over this Unix socket instead of its pipes, starting it
        there when nobody listens: for hosts whose plug-in processes last one run
        each (GIMP). Such a bridge outlives this process and ends once ``parent``
        (the host's process id) has gone.
    parent : int, optional
        With ``socket``: the host process the bridge lives as long as.

    Over pipes the bridge ends when :meth:`close` closes its stdin, or when this
    process dies.
    """

    def __init__(self, python: str, version: str, *, socket: str | Path | None = None,
                 parent: int | None = None):
        self.python = python
        self.version = version
        self.socket = None if socket is None else Path(socket)
        self.parent = parent
        self._proc: subprocess.Popen | None = None
        self._log = None
        self._reader = self._writer = self._connection = None

    @property
    def alive(self) -> bool:
        """Whether the bridge process this object started is running."""
        return self._proc is not None and self._proc.poll() is None

    def _spawn(self, command: list[str], **options) -> None:
        try:
            # UTF-8 both ways whatever the locale: messages name the user's files and layers
            self._proc = subprocess.Popen(
                command, stderr=self._log, text=True, encoding="utf-8", errors="replace",
                env={**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONIOENCODING": "utf-8"},
                **options)
        except OSError as err:
            self.close()
            raise JobError(f"cannot start the Patina bridge {self.python!r}: {err}. Run "
                           "`python -m patina install-plugin` again.") from None

    def _open(self) -> None:
        """Have a stream pair to the bridge, starting it when needed."""
        if self.socket is None:
            if not self.alive:
                self.close()
                self._log = tempfile.TemporaryFile("w+", encoding="utf-8", errors="replace")
                self._spawn([self.python, "-m", "patina.hosts.server", "--serve"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=1)
            self._reader, self._writer = self._proc.stdout, self._proc.stdin
            return
        if self._connect():
            return
        self.socket.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        self._log = open(self.socket.with_suffix(".log"), "w+", encoding="utf-8",
                         errors="replace")
        command = [self.python, "-m", "patina.hosts.server", "--serve", "--socket",
                   str(self.socket)]
        if self.parent is not None:
            command += ["--parent", str(self.parent)]
        # --detach: the bridge serves from a process of its own session, not a child of this
        # one (it outlives this process on purpose), and the one started here ends once it
        # listens: 0, or the bridge's failure.
        self._spawn([*command, "--detach"], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
        deadline = time.monotonic() + STARTUP_SECONDS
        while time.monotonic() < deadline and self._proc.poll() in (None, 0):
            if self._connect():
                self._proc.wait()
                return
            time.sleep(0.05)
        errors = self._stderr_since(0).splitlines()
        self.close()
        raise JobError(errors[-1] if errors else f"the Patina bridge {self.python!r} did not "
                       f"answer on {self.socket} within {STARTUP_SECONDS} s")

    def _connect(self) -> bool:
        import socket

        connection = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            connection.connect(str(self.socket))
        except OSError:
            connection.close()
            return False
        self._connection = connection
        self._reader = connection.makefile("r", encoding="utf-8", errors="replace")
        self._writer = connection.makefile("w", encoding="utf-8")
        return True

    def _release(self) -> None:
        """After a job: over a socket, hang up (the bridge waits for the next connection)."""
        if self._connection is not None:
            for stream in (self._reader, self._writer, self._connection):
                try:
                    stream.close()
                except OSError:
                    pass
            self._reader = self._writer = self._connection = None

    def _stderr_since(self, offset: int) -> str:
        if self._log is None:
            return ""
        self._log.flush()
        self._log.seek(offset)
        text = self._log.read().strip()
        self._log.seek(0, os.SEEK_END)
        return text

    def _outcome(self, progress: Callable[[float, str], None] | None) -> tuple[str, str]:
        """Read event lines up to the job's outcome; ('gone', '') if the bridge stopped."""
        for line in self._reader:
            event, fraction, message = parse_line(line)
            if event == "progress" and progress is not None:
                progress(fraction, message)
            elif event in ("done", "error", "cancelled"):
                return event, message
        return "gone", ""

    def start(self) -> None:
        """Start the bridge process now if it is not running, without a job: a plug-in calls
        it as its dialog opens, so that the process has loaded the methods (it does so as
        soon as it listens) by the time the user presses OK.

        Raises
        ------
        JobError
            The bridge could not start.
        """
        self._open()
        self._release()

    def run(self, request: Request,
            progress: Callable[[float, str], None] | None = None) -> Result:
        """Run ``request`` in the bridge (started, or started again, when needed).

        Raises
        ------
        JobError
            The job failed (the bridge's message), or the bridge could not start or died.
        JobCancelled
            ``progress`` raised it: the bridge is told to stop, and stays for the next job.
        """
        return self._ask("run", lambda folder: save_request(folder, request, self.version),
                         load_result, progress)

    def paths(self, svgs: list[str]) -> list[list[tuple[list, list, bool]]]:
        """The strokes of each SVG text, read by the bridge's core
        (:func:`patina.hosts.run.svg_strokes`: per text, a list of (polyline, anchors, closed)).

        Raises
        ------
        JobError
            A shape the core cannot read (its message), or the bridge could not start or died.
        """
        def write(folder: str) -> None:
            doc = {"version": self.version, "svgs": list(svgs)}
            (Path(folder) / PATHS_FILE).write_text(json.dumps(doc), encoding="utf-8")

        def read(folder: str) -> list:
            try:
                return json.loads((Path(folder) / STROKES_FILE).read_text(encoding="utf-8"))
            except (OSError, ValueError) as err:
                raise JobError(f"bridge: no readable strokes in {folder} ({err})") from None

        return self._ask("paths", write, read)

    def _ask(self, verb: str, write: Callable[[str], None], read: Callable[[str], object],
             progress: Callable[[float, str], None] | None = None):
        """Send ``verb FOLDER`` for what ``write(folder)`` put in a temporary folder and
        return ``read(folder)`` once the bridge is done; raise its error otherwise."""
        self._open()
        offset = self._log.seek(0, os.SEEK_END) if self._log is not None else 0
        try:
            with tempfile.TemporaryDirectory(prefix="patina-job-") as folder:
                write(folder)
                try:
                    self._writer.write(f"{verb} {folder}\n")
                    self._writer.flush()
                    event, message = self._outcome(progress)
                except JobCancelled:
                    self._cancel()
                    raise
                except OSError:
                    event, message = "gone", ""
                if event == "gone":
                    errors = self._stderr_since(offset).splitlines()
                    self.close()
                    raise JobError(errors[-1] if errors else "the Patina bridge stopped without "
                                   "a result")
                if event == "cancelled":
                    raise JobCancelled(message or "cancelled")
                if event == "error":
                    raise JobError(message)
                return read(folder)
        finally:
            self._release()

    def _cancel(self) -> None:
        """Tell the bridge to stop the job; wait for it to say so (or end it)."""
        try:
            self._writer.write("cancel\n")
            self._writer.flush()
            if self._outcome(None)[0] != "gone":
                return
        except OSError:
            pass
        self.close()

    def close(self) -> None:
        """Hang up; a bridge on pipes ends (killed if it does not stop within 10 s).

        A bridge on a socket stays for the host's next plug-in process.
        """
        self._release()
        proc, self._proc = self._proc, None
        if proc is not None and self.socket is not None:  # the starter of a detached bridge
            if proc.poll() is None:
                proc.kill()
            proc.wait()
        elif proc is not None:
            try:
                proc.stdin.close()
                proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                proc.kill()
                proc.wait()
            proc.stdout.close()
        if self._log is not None:
            self._log.close()
            self._log = None


def session_socket(host: str, parent: int, python: str, version: str) -> Path:
    """Where the bridge of ``host`` process ``parent`` with this Python and version listens.

    In a private folder of this user's temporary folder; one bridge per host
    process, Python and Patina version.
    """
    tag = hashlib.blake2b(f"{python}\0{version}".encode(), digest_size=4).hexdigest()
    folder = Path(os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir())
    user = getattr(os, "getuid", lambda: "user")()
    return folder / f"patina-{user}" / f"{host}-{parent}-{tag}.sock"


_BRIDGES: dict[tuple[str, str], Bridge] = {}


def bridge(python: str, version: str) -> Bridge:
    """The kept :class:`Bridge` of ``python`` in this process (made on first use)."""
    key = (python, version)
    if key not in _BRIDGES:
        _BRIDGES[key] = Bridge(python, version)
    return _BRIDGES[key]


@atexit.register
def close_bridges() -> None:
    """End every kept bridge (also done when this process exits)."""
    while _BRIDGES:
        _BRIDGES.popitem()[1].close()


def run_remote(request: Request, python: str, version: str,
               progress: Callable[[float, str], None] | None = None, *,
               keep: bool = True) -> Result:
    """Run ``request`` with ``python -m patina.hosts.server`` and return its result.

    Parameters
    ----------
    request : Request
        The collected job.
    python : str
        A Python executable that can import the core.
    version : str
        The Patina version the host side was installed from; the bridge refuses
        another one.
    progress : callable, optional
        ``progress(fraction, message)``; raising :class:`JobCancelled` stops the job.
    keep : bool
        Run it in this process's kept bridge (:func:`bridge`), which stays for the next
        job with the sessions it holds; False: in a bridge of its own, ended after it.

    Raises
    ------
    JobError
        The job failed (the bridge's message), or the bridge could not start.
    JobCancelled
        ``progress`` cancelled it.
    """
    if keep:
        return bridge(python, version).run(request, progress)
    once = Bridge(python, version)
    try:
        return once.run(request, progress)
    finally:
        once.close()
