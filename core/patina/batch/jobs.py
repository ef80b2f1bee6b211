"""Jobs and their outcomes: job-file lines read, checked against ``patina``'s parser."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shlex
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..errors import InputError

__all__ = ["Job", "Outcome", "batch_commands", "journal_path", "parse_jobs"]


@dataclass(frozen=True)
class Job:
    """One ``patina`` command line of a batch.

    Parameters
    ----------
    argv : tuple of str
        The subcommand and its arguments, as typed after ``patina``.
    line : int
        Its line in the job file (1-based), or its place in the list given to :func:`run`.
    cwd : str
        The folder its relative paths are relative to (absolute).
    """

    argv: tuple[str, ...]
    line: int = 0
    cwd: str = ""

    @property
    def key(self) -> str:
        """What the journal knows the job by: Patina's version, the folder, the arguments."""
        return json.dumps([__version__, self.cwd, list(self.argv)])


@dataclass(frozen=True)
class Outcome:
    """What became of a job.

    ``status`` is ``"done"``, ``"skipped"`` (done by an earlier run, unchanged since),
    ``"failed"`` (``error`` says why, in one line) or ``"not run"`` (the batch was
    interrupted first). ``seconds`` is the job's own work in its worker (the command,
    reading to writing), ``wall`` the time from sending it to a worker to its outcome.
    """

    job: Job
    status: str
    error: str = ""
    seconds: float = 0.0
    wall: float = 0.0
    outputs: tuple[str, ...] = ()
    inputs: dict[str, list] = field(default_factory=dict)
    detail: str = ""

    @property
    def ok(self) -> bool:
        """Whether the job's outputs are there: done now or skipped."""
        return self.status in ("done", "skipped")

    def report_line(self) -> str:
        """``line N: the error`` (the job's line in the job file)."""
        return f"line {self.job.line}: {self.error}"


def journal_path(jobs_file: str | os.PathLike) -> Path:
    """The journal ``patina batch`` keeps next to a job file: ``JOBS.txt.journal``."""
    path = Path(jobs_file)
    return path.with_name(path.name + ".journal")


def parse_jobs(lines: Iterable[str | Job], cwd: str | os.PathLike | None = None
               ) -> list[Job | Outcome]:
    """Jobs from job-file lines (blank lines and ``#`` comments skipped) or :class:`Job`s.

    A line's number is its place in ``lines`` (1-based). A line whose quoting
    cannot be read becomes a failed :class:`Outcome`, so that it fails alone.
    """
    base = os.path.abspath(os.fspath(cwd) if cwd is not None else os.getcwd())
    jobs: list[Job | Outcome] = []
    for number, item in enumerate(lines, start=1):
        if isinstance(item, Job):
            if not item.argv or not all(isinstance(a, str) for a in item.argv):
                raise InputError("jobs", "Job objects whose argv is a non-empty tuple of str",
                                 item.argv)
            jobs.append(Job(tuple(item.argv), item.line or number,
                            os.path.abspath(item.cwd) if item.cwd else base))
            continue
        if not isinstance(item, str):
            raise InputError("jobs", "job-file lines (str) or Job objects", item)
        text = item.strip()
        if not text or text.startswith("#"):
            continue
        try:
            argv = tuple(shlex.split(text))
        except ValueError as err:
            jobs.append(Outcome(Job((text,), number, base), "failed",
                                f"cannot read the line's quoting: {err}"))
            continue
        jobs.append(Job(argv, number, base))
    return jobs


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _writes_files(parser: argparse.ArgumentParser) -> bool:
    """A subcommand writes files when it has an output option (``--out``, ``--out-dir``)."""
    return any(option.startswith("--out") for action in parser._actions
               for option in action.option_strings)


def batch_commands(parser: argparse.ArgumentParser | None = None) -> list[str]:
    """The subcommands a job may run: those of ``patina``'s parser that write files."""
    if parser is None:
        from ..cli import build_parser

        parser = build_parser()
    return sorted(name for name, sub in _subparsers(parser).items() if _writes_files(sub))


def _check(job: Job, parser: argparse.ArgumentParser, commands: Sequence[str]
           ) -> tuple[argparse.Namespace | None, str]:
    """The job's arguments parsed as ``patina`` would, or the one-line error it would print."""
    if job.argv[0] not in commands:
        return None, (f"expected a patina subcommand that writes files ({', '.join(commands)}), "
                      f"got {job.argv[0]!r}")
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            return parser.parse_args(list(job.argv)), ""
    except SystemExit:
        lines = [line for line in stderr.getvalue().splitlines() if line.strip()]
        return None, lines[-1] if lines else "the arguments cannot be read"
