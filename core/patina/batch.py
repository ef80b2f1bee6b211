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
"""

from __future__ import annotations

import argparse
import contextlib
import glob
import hashlib
import io
import itertools
import json
import math
import os
import random
import shlex
import signal
import threading
import time
import traceback
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from . import __version__
from .errors import InputError
from .progress import Progress, check_progress, report

__all__ = [
    "WORKER_BYTES",
    "Interrupted",
    "Job",
    "Outcome",
    "default_workers",
    "journal_path",
    "parse_jobs",
    "run",
    "run_job",
    "sweep",
    "warm",
]

#: Memory reserved for a warm worker besides its job: its resident memory with torch, numba,
#: OpenCV and every method imported measured 340 MB (Linux x86-64, torch 2.13 CPU).
WORKER_BYTES = 400 * 2**20

# The subcommand's module -> where its method keeps its measured peak memory per pixel.
_WORKING_SETS = {
    "patina.commands.stains": "patina.stains",
    "patina.commands.weathering": "patina.weathering.session",
    "patina.commands.reflection": "patina.reflection",
    "patina.commands.propagate": "patina.propagation.propagator",
}

# How long interrupted jobs get to stop (their temporary files removed) before their
# workers are killed.
_STOP_GRACE_S = 10.0
_HASH_CHUNK = 1 << 20


class Interrupted(KeyboardInterrupt):
    """Ctrl-C stopped a batch; ``outcomes`` holds every job's outcome so far.

    Finished jobs kept their outputs; jobs that were running wrote nothing.
    """

    def __init__(self, outcomes: list[Outcome]):
        super().__init__("batch interrupted")
        self.outcomes = outcomes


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


# ---------------------------------------------------------------- the subcommands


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
        from .cli import build_parser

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


def _image_pixels(args: argparse.Namespace, cwd: str) -> int:
    """Pixels of the job's image (from its header), 0 if it has none or it cannot be read."""
    path = getattr(args, "image", None)
    if not isinstance(path, str):
        return 0
    from PIL import Image

    try:
        with Image.open(os.path.join(cwd, path)) as im:
            return im.width * im.height
    except (OSError, ValueError, Image.DecompressionBombError):
        return 0


def _bytes_per_pixel(args: argparse.Namespace) -> float:
    """The job's peak memory per pixel: decoding plus its method's measured working set."""
    import importlib

    from .image import _DECODE_BYTES_PER_PIXEL

    module = getattr(getattr(args, "func", None), "__module__", None)
    # A command without a known estimate is given the largest one.
    names = [_WORKING_SETS[module]] if module in _WORKING_SETS else list(_WORKING_SETS.values())
    method = max(importlib.import_module(n).WORKING_SET_BYTES_PER_PIXEL for n in names)
    return _DECODE_BYTES_PER_PIXEL + method


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def default_workers(job_bytes: Sequence[float], *, cores: int | None = None,
                    available: int | None = None) -> int:
    """How many local workers: the cores, fewer when the jobs' working sets would not fit.

    Parameters
    ----------
    job_bytes : sequence of float
        Each job's peak memory (its image's pixels times its method's measured bytes per
        pixel); the largest is reserved for every worker, with :data:`WORKER_BYTES`.
    cores : int, optional
        The cores to use (default: those this process may run on).
    available : int, optional
        Free memory in bytes (default: :func:`patina.validate.available_memory`).
    """
    from .validate import available_memory

    cores = _cores() if cores is None else int(cores)
    available = available_memory() if available is None else available
    workers = max(1, min(cores, len(job_bytes) or 1))
    if available is not None:
        per_worker = WORKER_BYTES + max(job_bytes, default=0.0)
        workers = max(1, min(workers, int(available // per_worker)))
    return workers


# ---------------------------------------------------------------- one job, in a worker

_FRESH: dict = {}


def warm(threads: int | None = None) -> None:
    """Load what jobs need once per worker process: torch, numba, OpenCV, every method.

    ``threads`` caps each library's threads (the pool gives each worker its share of
    the cores). The random states are saved here and restored before each job.
    """
    import cv2
    import numpy as np
    import torch

    from . import cli, propagation, reflection, stains, weathering  # noqa: F401

    if threads:
        torch.set_num_threads(threads)
        cv2.setNumThreads(threads)
    cli.build_parser()
    # NumPy's legacy global generator on purpose: the state a job could leave behind.
    _FRESH.update(torch=torch.random.get_rng_state(), numpy=np.random.get_state(),  # noqa: NPY002
                  python=random.getstate(), errors=np.geterr(),
                  threads=torch.get_num_threads())


def _fresh_state() -> None:
    """The process-wide state a job could change, back as a new process has it.

    Patina's methods draw from their own seeded generators; this keeps a job that
    used a global one from passing its state to the next job in the worker.
    """
    if not _FRESH:
        warm()
    import numpy as np
    import torch

    torch.random.set_rng_state(_FRESH["torch"])
    torch.set_num_threads(_FRESH["threads"])
    np.random.set_state(_FRESH["numpy"])  # noqa: NPY002
    np.seterr(**_FRESH["errors"])
    random.setstate(_FRESH["python"])


def _sha256(path: str) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_HASH_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def _named_inputs(job: Job, outputs: Iterable[str]) -> list[str]:
    """The files the job's arguments name (a folder: the files in it), its outputs excepted."""
    written = set(outputs)
    found: set[str] = set()
    for token in job.argv[1:]:
        value = token.split("=", 1)[1] if token.startswith("--") and "=" in token else token
        path = os.path.abspath(os.path.join(job.cwd, value))
        if os.path.isfile(path):
            found.add(path)
        elif os.path.isdir(path) and not any(o.startswith(path + os.sep) for o in written):
            # An input folder (reflection-composite's --matte): the files in it. A folder
            # the job wrote into is an output folder.
            found.update(os.path.join(root, name) for root, _, names in os.walk(path)
                         for name in names)
    return sorted(found - written)


def _fingerprint(path: str, known: list | None = None) -> list:
    """``[size, mtime_ns, sha256]``; the hash reused from ``known`` when size and time match."""
    st = os.stat(path)
    if known is not None and known[:2] == [st.st_size, st.st_mtime_ns]:
        return known
    return [st.st_size, st.st_mtime_ns, _sha256(path)]


@contextlib.contextmanager
def _interruptible() -> Iterator[None]:
    """Ctrl-C (SIGINT) interrupts the job inside, in a worker that otherwise ignores it."""
    if threading.current_thread() is not threading.main_thread():
        yield  # a Dask worker's task thread: signals are not ours to set
        return
    def interrupt(signum, frame):
        # The first Ctrl-C stops the job; a second (the parent passing it on) must not
        # break the clean-up of the first.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def run_job(job: Job) -> Outcome:
    """Run one job in this process through :func:`patina.cli.main`; its :class:`Outcome`.

    The command's own output is captured: its last line on stderr is the error of a
    failed job. What it wrote is recorded, and the files its arguments name are
    fingerprinted for the journal.
    """
    from . import cli
    from .image import recorded_writes

    _fresh_state()
    out, err = io.StringIO(), io.StringIO()
    detail = ""
    start = time.perf_counter()
    try:
        os.chdir(job.cwd)
        with _interruptible(), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err), recorded_writes() as written:
            try:
                status = cli.main(list(job.argv))
            except SystemExit as exit_:  # argparse's errors
                status = exit_.code if isinstance(exit_.code, int) else 2
    except KeyboardInterrupt:
        status = 130
    except Exception as exc:  # a bug in a command: reported with its traceback, not raised
        status, detail = 1, traceback.format_exc()
        err.write(f"internal error: {type(exc).__name__}: {exc}\n")
    seconds = time.perf_counter() - start
    if status != 0:
        if status == 130:
            message = "interrupted, nothing written"
        else:
            lines = [line for line in err.getvalue().splitlines() if line.strip()]
            message = lines[-1] if lines else f"exit status {status}"
        return Outcome(job, "failed", message, seconds, detail=detail)
    outputs = tuple(sorted(os.path.abspath(p) for p in written))
    inputs = {p: _fingerprint(p) for p in _named_inputs(job, outputs)}
    return Outcome(job, "done", "", seconds, outputs=outputs, inputs=inputs)


# ---------------------------------------------------------------- the journal


class _Journal:
    """Finished jobs, one JSON object a line, appended as they finish (a kill loses none)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.entries: dict[str, dict] = {}
        if self.path.is_file():
            with open(self.path, encoding="utf-8") as f:
                for line in f:
                    try:
                        entry = json.loads(line)
                        self.entries[entry["key"]] = entry
                    except (ValueError, KeyError, TypeError):
                        continue  # a line torn by a kill mid-write
        self._file = None

    def compact(self) -> None:
        """Rewrite the journal with the latest entry of each job only (atomically)."""
        from .image import write_atomic

        text = "".join(json.dumps(e) + "\n" for e in self.entries.values())
        write_atomic(self.path, text.encode("utf-8"), "journal")

    def unchanged(self, job: Job) -> bool:
        """Done before with the same command line, its outputs there, its inputs the same."""
        entry = self.entries.get(job.key)
        if entry is None or not entry["outputs"]:
            return False
        if not all(os.path.isfile(p) for p in entry["outputs"]):
            return False
        inputs = entry["inputs"]
        if _named_inputs(job, entry["outputs"]) != sorted(inputs):
            return False
        try:
            return all(_fingerprint(p, known)[2] == known[2] for p, known in inputs.items())
        except OSError:
            return False

    def record(self, outcome: Outcome) -> None:
        entry = {"key": outcome.job.key, "line": outcome.job.line,
                 "outputs": list(outcome.outputs), "inputs": outcome.inputs,
                 "seconds": round(outcome.seconds, 3)}
        self.entries[entry["key"]] = entry
        if self._file is None:
            self._file = open(self.path, "a", encoding="utf-8")
        self._file.write(json.dumps(entry) + "\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


# ---------------------------------------------------------------- the local pool


def _serve(conn, threads: int) -> None:
    """A worker process: warm up once, then run the jobs the parent sends until None."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent says when a job stops
    warm(threads)
    conn.send(("ready", os.getpid()))
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            break
        if job is None:
            break
        conn.send(("done", run_job(job)))


@contextlib.contextmanager
def _thread_environment(threads: int) -> Iterator[None]:
    """The thread caps a spawned worker reads when its libraries load."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
    saved = {n: os.environ.get(n) for n in names}
    os.environ.update({n: str(threads) for n in names})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class _Worker:
    def __init__(self, context, threads: int):
        self.conn, child = context.Pipe()
        with _thread_environment(threads):
            self.process = context.Process(target=_serve, args=(child, threads), daemon=True,
                                           name="patina-batch-worker")
            self.process.start()
        child.close()
        self.ready = False
        self.job: Job | None = None
        self.sent = 0.0

    def send(self, job: Job) -> None:
        self.job, self.sent = job, time.perf_counter()
        self.conn.send(job)

    def interrupt(self) -> None:
        if self.job is not None and self.process.is_alive():
            with contextlib.suppress(OSError):
                os.kill(self.process.pid, signal.SIGINT)

    def close(self, timeout: float) -> None:
        with contextlib.suppress(OSError, BrokenPipeError):
            self.conn.send(None)
        self.process.join(timeout)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


def _died(worker: _Worker) -> str:
    code = worker.process.exitcode
    how = f"signal {-code}" if code is not None and code < 0 else f"status {code}"
    hint = " (out of memory?)" if code == -signal.SIGKILL else ""
    return f"the worker process running it exited with {how}{hint}"


def _run_local(jobs: list[Job], workers: int, finish) -> None:
    """Run ``jobs`` on ``workers`` warm processes, calling ``finish(outcome)`` for each."""
    import multiprocessing
    from multiprocessing.connection import wait

    # spawn, not fork: the parent may hold threads (OpenBLAS, torch) a fork would break.
    context = multiprocessing.get_context("spawn")
    threads = max(1, _cores() // workers)
    pending = deque(jobs)
    pool = [_Worker(context, threads) for _ in range(min(workers, len(jobs)))]
    try:
        while pending or any(w.job is not None for w in pool):
            for worker in pool:
                if worker.ready and worker.job is None and pending:
                    worker.send(pending.popleft())
            ready = wait([w.conn for w in pool] + [w.process.sentinel for w in pool])
            for worker in list(pool):
                if worker.conn in ready:
                    try:
                        kind, value = worker.conn.recv()
                    except (EOFError, OSError):
                        continue  # it died: its sentinel says so
                    if kind == "ready":
                        worker.ready = True
                    else:
                        wall = time.perf_counter() - worker.sent
                        worker.job = None
                        finish(replace(value, wall=wall))
                elif worker.process.sentinel in ready and not worker.process.is_alive():
                    job, worker.job = worker.job, None
                    if job is not None:
                        finish(Outcome(job, "failed", _died(worker)))
                    elif not worker.ready:
                        raise RuntimeError(f"a batch worker failed to start ({_died(worker)})")
                    pool.remove(worker)
                    worker.close(0)
                    if pending:  # a replacement, so that the other jobs still run
                        pool.append(_Worker(context, threads))
    except BaseException:
        _stop(pool, finish)
        raise
    finally:
        for worker in pool:
            worker.close(_STOP_GRACE_S)


def _stop(pool: list[_Worker], finish) -> None:
    """Interrupt the running jobs and collect their outcomes (they write nothing)."""
    from multiprocessing.connection import wait

    for worker in pool:
        worker.interrupt()
    deadline = time.monotonic() + _STOP_GRACE_S
    busy = [w for w in pool if w.job is not None]
    while busy and time.monotonic() < deadline:
        for conn in wait([w.conn for w in busy], timeout=deadline - time.monotonic()):
            worker = next(w for w in busy if w.conn is conn)
            with contextlib.suppress(EOFError, OSError):
                kind, value = conn.recv()
                if kind == "done":  # interrupted (nothing written) or, just then, done
                    finish(value if value.status == "done" else Outcome(value.job, "not run"))
            worker.job = None
        busy = [w for w in busy if w.job is not None and w.process.is_alive()]


# ---------------------------------------------------------------- Dask


def _run_dask(jobs: list[Job], scheduler: str, finish) -> None:
    """Run ``jobs`` on the Dask cluster at ``scheduler``; its workers share our file system."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError("scheduler", "Dask's distributed installed (pip install "
                         "'patina-imaging[dask]')", scheduler) from None
    try:
        client = Client(scheduler, timeout=30)
    except (OSError, TimeoutError, ValueError) as err:
        raise InputError("scheduler", "the address of a running Dask scheduler", scheduler,
                         str(err)) from None
    with client:
        client.run(warm, 1)  # once per worker process, before any job
        futures = {client.submit(run_job, job, pure=False): job for job in jobs}
        try:
            for future in as_completed(futures):
                try:
                    outcome = future.result()
                except Exception as err:  # the worker died (KilledWorker) or the task was lost
                    outcome = Outcome(futures[future], "failed",
                                      f"on the cluster: {type(err).__name__}: {err}")
                finish(outcome)
        except BaseException:
            # Queued jobs are dropped; running ones finish on their workers (their outputs
            # whole, as every write is atomic) but are not recorded, so a rerun redoes them.
            client.cancel(list(futures))
            raise


# ---------------------------------------------------------------- the batch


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
    from .cli import build_parser

    parser = build_parser()
    commands = batch_commands(parser)
    entries = parse_jobs(jobs, cwd)
    outcomes: dict[int, Outcome] = {}
    book = _Journal(journal) if journal is not None else None
    todo: list[Job] = []
    sizes: list[float] = []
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
            if scheduler is None and workers is None:
                sizes.append(_image_pixels(args, entry.cwd) * _bytes_per_pixel(args))
    # Where each job's outcome goes (equal jobs are interchangeable): outcomes come back
    # from other processes as copies.
    slots: dict[Job, deque[int]] = {}
    for index, entry in enumerate(entries):
        if index not in outcomes:
            slots.setdefault(entry, deque()).append(index)
    total = len(entries)

    def finish(outcome: Outcome) -> None:
        outcomes[slots[outcome.job].popleft()] = outcome
        if book is not None and outcome.status == "done":
            book.record(outcome)
        failed = sum(o.status == "failed" for o in outcomes.values())
        report(progress, len(outcomes) / total if total else 1.0,
               f"{len(outcomes)}/{total} jobs" + (f", {failed} failed" if failed else ""))

    try:
        if book is not None:
            book.compact()
        report(progress, len(outcomes) / total if total else 1.0, f"{len(outcomes)}/{total} jobs")
        if todo:
            if scheduler is not None:
                _run_dask(todo, scheduler, finish)
            else:
                _run_local(todo, workers or default_workers(sizes), finish)
    except KeyboardInterrupt:
        raise Interrupted(_in_order(entries, outcomes)) from None
    finally:
        if book is not None:
            book.close()
    return _in_order(entries, outcomes)


def _in_order(entries: list[Job | Outcome], outcomes: dict[int, Outcome]) -> list[Outcome]:
    return [outcomes.get(i) or Outcome(e, "not run") for i, e in enumerate(entries)]


# ---------------------------------------------------------------- sweeps


def _format_value(value) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    return str(value) if isinstance(value, int) else format(value, "g")


def _field(option: str) -> str:
    return option.lstrip("-").replace("-", "_")


def sweep(spec: dict, cwd: str | os.PathLike | None = None) -> list[str]:
    """Job-file lines varying seeds and parameters over a folder of images, reproducibly.

    Parameters
    ----------
    spec : dict
        ``command`` (a subcommand that writes files); ``images`` (a glob such as
        ``"photos/*.jpg"``, relative to ``cwd``, or a list of paths; taken in sorted
        order); ``args`` (fixed arguments, list of str); ``grid`` (option -> list of
        values: every combination is a job); ``random`` (``{"count": K, "seed": S,
        "ranges": {option: [low, high]}}``: K draws per grid point, uniform in each
        range, from a generator seeded with S, rounded to 4 significant digits);
        ``outputs`` (option -> path template, e.g. ``{"--out":
        "out/{stem}_{index:03d}.png"}``). Templates (in ``args`` and ``outputs``) may
        use ``{stem}``, ``{name}``, ``{dir}`` and ``{image}`` of the image, ``{index}``
        (the job's number for that image, from 0), ``{job}`` (its number in the file)
        and every varied option by name (``{seed}``, ``{water_amount}``).
    cwd : path-like, optional
        The folder the glob is relative to (default: the current one).

    Returns
    -------
    list of str
        The job file's lines: the same spec over the same images gives the same lines.
    """
    import numpy as np

    if not isinstance(spec, dict):
        raise InputError("spec", "a dict (the sweep's JSON object)", spec)
    known = {"command", "images", "args", "grid", "random", "outputs"}
    unknown = sorted(set(spec) - known)
    if unknown:
        raise InputError("spec", f"only the keys {', '.join(sorted(known))}", unknown)
    command = spec.get("command")
    commands = batch_commands()
    if not isinstance(command, str) or command not in commands:
        raise InputError("spec.command", f"a subcommand that writes files ({', '.join(commands)})",
                         command)
    base = os.fspath(cwd) if cwd is not None else os.getcwd()
    images = spec.get("images")
    if isinstance(images, str):
        paths = sorted(p for p in glob.glob(images, root_dir=base, recursive=True)
                       if os.path.isfile(os.path.join(base, p)))
    elif isinstance(images, list) and all(isinstance(p, str) for p in images):
        paths = sorted(images)
    else:
        raise InputError("spec.images", "a glob (str) or a list of image paths", images)
    if not paths:
        raise InputError("spec.images", "a glob matching at least one file", images)
    fixed = spec.get("args", [])
    if not isinstance(fixed, list) or not all(isinstance(a, str) for a in fixed):
        raise InputError("spec.args", "a list of str", fixed)
    grid = spec.get("grid", {})
    if not isinstance(grid, dict) or not all(
            isinstance(k, str) and k.startswith("--") and isinstance(v, list) and v
            for k, v in grid.items()):
        raise InputError("spec.grid", "an object of --option: [values, ...] (non-empty)", grid)
    rand = spec.get("random", {"count": 1, "ranges": {}})
    count, seed, ranges = _random_spec(rand)
    outputs = spec.get("outputs")
    if not isinstance(outputs, dict) or not outputs or not all(
            isinstance(k, str) and k.startswith("--") and isinstance(v, str)
            for k, v in outputs.items()):
        raise InputError("spec.outputs", "an object of --option: path template", outputs)
    rng = np.random.default_rng(seed)
    options = sorted(grid)
    lines: list[str] = []
    for image in paths:
        p = Path(image)
        index = 0
        for values in itertools.product(*(grid[o] for o in options)):
            for _ in range(count):
                chosen = dict(zip(options, values, strict=True))
                for option in sorted(ranges):
                    low, high = ranges[option]
                    chosen[option] = float(f"{rng.uniform(low, high):.4g}")
                fields = {"stem": p.stem, "name": p.name, "dir": str(p.parent), "image": image,
                          "index": index, "job": len(lines),
                          **{_field(o): v for o, v in chosen.items()}}
                try:
                    argv = [command, image, *(a.format(**fields) for a in fixed)]
                    for option, value in chosen.items():
                        argv += [option, _format_value(value)]
                    for option, template in outputs.items():
                        argv += [option, template.format(**fields)]
                except (KeyError, IndexError, ValueError) as err:
                    raise InputError("spec", "templates using only {stem}, {name}, {dir}, "
                                     "{image}, {index}, {job} and the varied options",
                                     str(err)) from None
                lines.append(shlex.join(argv))
                index += 1
    return lines


def _random_spec(rand) -> tuple[int, int, dict[str, tuple[float, float]]]:
    if not isinstance(rand, dict) or set(rand) - {"count", "seed", "ranges"}:
        raise InputError("spec.random", "an object with count, seed and ranges", rand)
    count, seed, ranges = rand.get("count", 1), rand.get("seed", 0), rand.get("ranges", {})
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InputError("spec.random.count", "a whole number >= 1", count)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("spec.random.seed", "a whole number >= 0", seed)
    checked = {}
    for option, bounds in (ranges.items() if isinstance(ranges, dict) else [(None, None)]):
        ok = (isinstance(option, str) and option.startswith("--") and isinstance(bounds, list)
              and len(bounds) == 2 and all(isinstance(b, (int, float)) for b in bounds)
              and all(math.isfinite(b) for b in bounds) and bounds[0] <= bounds[1])
        if not ok:
            raise InputError("spec.random.ranges", "an object of --option: [low, high]", ranges)
        checked[option] = (float(bounds[0]), float(bounds[1]))
    return count, seed, checked
