"""Many ``patina`` commands at once: a job file on a local process pool or a Dask cluster.

A job is one ``patina`` subcommand's arguments, as typed after ``patina``
(shell quoting), for a subcommand that writes files; relative paths are
relative to the folder the batch runs from. Each job runs in a warm worker
process through the command line's own entry, :func:`patina.cli.main`, so its
outputs are the bytes that running the line alone writes, written atomically
as the command writes them. A job that fails fails alone::

    import patina.batch

    outcomes = patina.batch.run([
        "stains wall.png --source '10,40 300,40' --out wall_stained.png --seed 3",
        "weather gear.png --roi roi.png --least 38,57 --most 73,48 --out gear_rust.png",
    ], workers=2)
    [o.status for o in outcomes]        # 'done', 'failed', ...

Resuming: given a ``journal`` (``patina batch`` keeps one next to the job
file, :func:`journal_path`), each finished job is recorded with its command
line, the files it wrote and a fingerprint of the files its arguments name
(size, modification time and SHA-256 of the contents). A rerun skips a job
whose command line is the same, whose outputs all exist and whose inputs have
the same contents (a changed size or time is checked against the hash, so a
file touched but not changed still counts as unchanged).

Jobs run in any order and at the same time: a job must not read another
job's output (run chained steps as two job files, one after the other).

- :mod:`.jobs`: :class:`Job` and :class:`Outcome`, job-file lines read and checked
  against ``patina``'s parser.
- :mod:`.worker`: one job in a worker process (:func:`warm`, :func:`run_job`).
- :mod:`.pool`: the local pool of warm spawned workers; :mod:`.cluster`: a Dask cluster.
- :mod:`.journal`: what finished jobs wrote and read, for resuming.
- :mod:`.memory`: how many local workers fit (:func:`default_workers`).
- :mod:`.sweep`: job files varying seeds and parameters over a folder (:func:`sweep`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections import deque
from collections.abc import Iterable, Iterator

from ..errors import InputError
from ..progress import Progress, check_progress, report
from .cluster import run_dask
from .jobs import Job, Outcome, _check, batch_commands, journal_path, parse_jobs
from .journal import Journal
from .memory import (
    WORKER_BYTES,
    _bytes_per_pixel,
    _image_pixels,
    default_workers,
    method_modules,
)
from .pool import run_local
from .sweep import sweep
from .worker import run_job, warm

__all__ = [
    "WORKER_BYTES",
    "Interrupted",
    "Job",
    "Outcome",
    "batch_commands",
    "default_workers",
    "journal_path",
    "parse_jobs",
    "run",
    "run_job",
    "sweep",
    "warm",
]


class Interrupted(KeyboardInterrupt):
    """Ctrl-C stopped a batch; ``outcomes`` holds every job's outcome so far.

    Finished jobs kept their outputs; jobs that were running wrote nothing.
    """

    def __init__(self, outcomes: list[Outcome]):
        super().__init__("batch interrupted")
        self.outcomes = outcomes


def run(jobs: Iterable[str | Job], *, workers: int | None = None, scheduler: str | None = None,
        journal: str | os.PathLike | None = None, force: bool = False,
        cwd: str | os.PathLike | None = None, progress: Progress = None) -> list[Outcome]:
    """Run ``patina`` jobs on a pool of warm local workers, or on a Dask cluster.

    Parameters
    ----------
    jobs : iterable of str or Job
        Job-file lines (one subcommand's arguments each, shell-quoted; blank lines and
        ``#`` comments skipped) or :class:`Job` objects.
    workers : int, optional
        Local worker processes (default :func:`default_workers`: the cores, fewer when
        the jobs' working sets would not fit in free memory).
    scheduler : str, optional
        The address of a Dask distributed scheduler (``tcp://host:8786``) to run the
        jobs on instead; its workers must see the paths as this process does.
    journal : path-like, optional
        The journal that makes a rerun skip jobs done and unchanged (none: run all).
    force : bool
        Rerun every job, even those the journal has done.
    cwd : path-like, optional
        The folder relative paths in ``jobs`` are relative to (default: the current one).
    progress : callable, optional
        ``progress(fraction, message)`` after each job; may raise
        :class:`patina.Cancelled` to stop the batch (running jobs are interrupted).

    Returns
    -------
    list of Outcome
        One per job, in the order given.

    Raises
    ------
    Interrupted
        On Ctrl-C, after the running jobs stopped (they write nothing); it holds the
        outcomes so far (the jobs not reached ``"not run"``).
    """
    check_progress(progress)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise InputError("workers", "a whole number of workers >= 1", workers)
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise InputError("scheduler", "a Dask scheduler address such as tcp://host:8786",
                         scheduler)
    from ..cli import build_parser

    parser = build_parser()
    commands = batch_commands(parser)
    entries = parse_jobs(jobs, cwd)
    outcomes: dict[int, Outcome] = {}
    book = Journal(journal) if journal is not None else None
    todo: list[Job] = []
    sizes: list[float] = []
    commands_run: set[str] = set()
    for index, entry in enumerate(entries):
        if isinstance(entry, Outcome):
            outcomes[index] = entry
            continue
        args, error = _check(entry, parser, commands)
        if args is None:
            outcomes[index] = Outcome(entry, "failed", error)
        elif book is not None and not force and book.unchanged(entry):
            outcomes[index] = Outcome(entry, "skipped")
        else:
            todo.append(entry)
            commands_run.add(args.func.__module__)
            if scheduler is None and workers is None:
                sizes.append(_image_pixels(args, entry.cwd) * _bytes_per_pixel(args))
    # Where each job's outcome goes (equal jobs are interchangeable): outcomes come back
    # from other processes as copies.
    slots: dict[Job, deque[int]] = {}
    for index, entry in enumerate(entries):
        if index not in outcomes:
            slots.setdefault(entry, deque()).append(index)
    # The bar runs over the jobs sent to workers, so that its rate (and the time left) is
    # theirs; jobs skipped or refused before any work are counted in its message.
    before = {"skipped": sum(o.status == "skipped" for o in outcomes.values()),
              "failed": sum(o.status == "failed" for o in outcomes.values())}

    def tell() -> None:
        finished = len(outcomes) - before["skipped"] - before["failed"]
        failed = sum(o.status == "failed" for o in outcomes.values())
        words = [f"{finished}/{len(todo)} jobs"]
        words += [f"{before['skipped']} skipped"] if before["skipped"] else []
        words += [f"{failed} failed"] if failed else []
        report(progress, finished / len(todo) if todo else 1.0, ", ".join(words))

    def finish(outcome: Outcome) -> None:
        with _interrupt_held():  # an outcome and its journal line: both or neither
            outcomes[slots[outcome.job].popleft()] = outcome
            if book is not None and outcome.status == "done":
                book.record(outcome)
        tell()

    try:
        if book is not None:
            book.compact()
        tell()
        if todo:
            if scheduler is not None:
                run_dask(todo, scheduler, finish, method_modules(commands_run))
            else:
                run_local(todo, workers or default_workers(sizes), finish,
                          method_modules(commands_run))
    except KeyboardInterrupt:
        raise Interrupted(_in_order(entries, outcomes)) from None
    finally:
        if book is not None:
            book.close()
    return _in_order(entries, outcomes)


@contextlib.contextmanager
def _interrupt_held() -> Iterator[None]:
    """Ctrl-C held back until the block is done (then raised), in the main thread: a done
    job recorded but not yet journaled, when Ctrl-C came between the two, was redone by
    the next run although its outputs were whole."""
    if threading.current_thread() is not threading.main_thread() or \
            not hasattr(signal, "pthread_sigmask"):
        yield
        return
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


def _in_order(entries: list[Job | Outcome], outcomes: dict[int, Outcome]) -> list[Outcome]:
    return [outcomes.get(i) or Outcome(e, "not run") for i, e in enumerate(entries)]
