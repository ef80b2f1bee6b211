"""One job in a worker process: warm once, run through ``patina.cli.main``, fingerprint."""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import random
import signal
import threading
import time
import traceback
from collections.abc import Iterable, Iterator

from .jobs import Job, Outcome

__all__ = ["run_job", "warm"]

_HASH_CHUNK = 1 << 20

_FRESH: dict = {}


def warm(threads: int | None = None, methods: Iterable[str] | None = None) -> None:
    """Load once per worker process what the jobs need, before the first job.

    The jobs' methods with their libraries (numba and OpenCV; torch for edit
    propagation), and the parser (built from the specs, it imports no method).

    Parameters
    ----------
    threads : int, optional
        Cap on each library's threads (the pool gives each worker its share of the cores).
    methods : iterable of str, optional
        The methods' modules to import (default: every method's).

    The random states are saved here and restored before each job.
    """
    import importlib
    import sys

    import cv2
    import numpy as np

    from .. import cli
    from .memory import method_modules

    for name in method_modules() if methods is None else methods:
        importlib.import_module(name)
    cli.build_parser()
    if threads:
        cv2.setNumThreads(threads)
    # NumPy's legacy global generator on purpose: the state a job could leave behind.
    _FRESH.update(numpy=np.random.get_state(), python=random.getstate(),  # noqa: NPY002
                  errors=np.geterr())
    if "torch" in sys.modules:
        torch = sys.modules["torch"]
        if threads:
            torch.set_num_threads(threads)
        _FRESH.update(torch=torch.random.get_rng_state(), threads=torch.get_num_threads())


def _fresh_state() -> None:
    """The process-wide state a job could change, back as a new process has it.

    Patina's methods draw from their own seeded generators; this keeps a job that
    used a global one from passing its state to the next job in the worker.
    """
    if not _FRESH:
        warm()
    import numpy as np

    if "torch" in _FRESH:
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
    from .. import cli
    from ..image import recorded_writes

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
