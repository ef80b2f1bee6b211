"""How many local workers fit: the cores, and the jobs' working sets in free memory."""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterable, Sequence

__all__ = ["WORKER_BYTES", "default_workers", "method_modules"]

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


def method_modules(commands: Iterable[str] | None = None) -> list[str]:
    """The methods' modules that jobs of these command modules run (default, or one not
    known: every method's)."""
    known = list(_WORKING_SETS.values())
    if commands is None:
        return known
    chosen = {_WORKING_SETS.get(c) for c in commands}
    return known if None in chosen else sorted(chosen)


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

    from ..image import _DECODE_BYTES_PER_PIXEL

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
    from ..validate import available_memory

    cores = _cores() if cores is None else int(cores)
    available = available_memory() if available is None else available
    workers = max(1, min(cores, len(job_bytes) or 1))
    if available is not None:
        per_worker = WORKER_BYTES + max(job_bytes, default=0.0)
        workers = max(1, min(workers, int(available // per_worker)))
    return workers
