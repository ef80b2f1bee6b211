"""Jobs on a Dask distributed cluster whose workers share the file system."""

from __future__ import annotations

from ..errors import InputError
from .jobs import Job, Outcome
from .worker import run_job, warm

__all__ = ["run_dask"]


def run_dask(jobs: list[Job], scheduler: str, finish, methods: list[str]) -> None:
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
        client.run(warm, 1, methods)  # once per worker process, before any job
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
