"""The local pool: warm spawned worker processes, a job at a time each, Ctrl-C handled."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import replace

from ..errors import Cancelled
from .jobs import Job, Outcome
from .memory import _cores
from .worker import run_job, warm

__all__ = ["run_local"]

# How long interrupted jobs get to stop (their temporary files removed) before their
# workers are killed.
_STOP_GRACE_S = 10.0


def _serve(conn, threads: int, methods: list[str]) -> None:
    """A worker process: warm up once, then run the jobs the parent sends until None."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent says when a job stops
    from tqdm import tqdm

    # The commands' progress bars lock their writes with a multiprocessing lock by default,
    # a semaphore this process's quick exit (below) would leave to the parent's resource
    # tracker; the worker is one process, a thread lock serves.
    tqdm.set_lock(threading.RLock())
    warm(threads, methods)
    conn.send(("ready", os.getpid()))
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            break
        if job is None:
            break
        conn.send(("done", run_job(job)))
    # Every output is written (atomically, synced) and reported: leave at once, without the
    # interpreter's teardown of numba's and OpenCV's modules (a few tenths of a second the
    # batch would wait for at its end).
    conn.close()
    os._exit(0)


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
    def __init__(self, context, threads: int, methods: list[str]):
        self.conn, child = context.Pipe()
        with _thread_environment(threads):
            self.process = context.Process(target=_serve, args=(child, threads, methods),
                                           daemon=True, name="patina-batch-worker")
            self.process.start()
        child.close()
        self.ready = False
        self.stopped = False
        self.job: Job | None = None
        self.sent = 0.0

    def send(self, job: Job) -> None:
        self.job, self.sent = job, time.perf_counter()
        self.conn.send(job)

    def interrupt(self) -> None:
        if self.job is not None and self.process.is_alive():
            with contextlib.suppress(OSError):
                os.kill(self.process.pid, signal.SIGINT)

    def stop(self) -> None:
        """Tell the worker to leave once its job is done (it reads None)."""
        if not self.stopped:
            self.stopped = True
            with contextlib.suppress(OSError, BrokenPipeError):
                self.conn.send(None)

    def close(self, timeout: float) -> None:
        self.stop()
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


def run_local(jobs: list[Job], workers: int, finish, methods: list[str]) -> None:
    """Run ``jobs`` on ``workers`` warm processes, calling ``finish(outcome)`` for each.

    Each worker loads the ``methods``' modules once, before its first job.
    """
    import multiprocessing
    from multiprocessing.connection import wait

    # spawn, not fork: the parent may hold threads (OpenBLAS, torch) a fork would break.
    context = multiprocessing.get_context("spawn")
    threads = max(1, _cores() // workers)
    pending = deque(jobs)
    pool = [_Worker(context, threads, methods) for _ in range(min(workers, len(jobs)))]
    try:
        while pending or any(w.job is not None for w in pool):
            for worker in pool:
                if worker.ready and worker.job is None and pending:
                    worker.send(pending.popleft())
            ready = wait([w.conn for w in pool] + [w.process.sentinel for w in pool])
            for worker in list(pool):
                message = None
                if worker.conn in ready:
                    with contextlib.suppress(EOFError, OSError):  # EOF: it died
                        message = worker.conn.recv()
                if message is not None:
                    kind, value = message
                    if kind == "ready":
                        worker.ready = True
                    else:
                        wall = time.perf_counter() - worker.sent
                        worker.job = None
                        finish(replace(value, wall=wall))
                elif worker.conn in ready or worker.process.sentinel in ready:
                    worker.process.join()
                    job, worker.job = worker.job, None
                    if job is None and not worker.ready:
                        raise RuntimeError(f"a batch worker failed to start ({_died(worker)})")
                    pool.remove(worker)
                    worker.close(0)
                    if pending:  # a replacement, so that the other jobs still run
                        pool.append(_Worker(context, threads, methods))
                    if job is not None:
                        finish(Outcome(job, "failed", _died(worker)))
    except BaseException:
        _stop(pool, finish)
        raise
    finally:
        for worker in pool:  # all told first: they leave side by side
            worker.stop()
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
                    # Recorded even when the stop came from a progress callback's Cancelled,
                    # which its report raises again.
                    with contextlib.suppress(Cancelled):
                        finish(value if value.status == "done" else Outcome(value.job,
                                                                            "not run"))
            worker.job = None
        busy = [w for w in busy if w.job is not None and w.process.is_alive()]
