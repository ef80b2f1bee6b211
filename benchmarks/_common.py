"""Shared benchmark helpers: machine information, timing, side-by-side tables with ratios."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Sequence

import numpy as np


def machine_info() -> str:
    """One line describing the machine and the library versions."""
    import cv2
    import scipy
    import skimage
    import torch

    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "no GPU"
    cpu = platform.processor() or platform.machine()
    return (f"{cpu}, {os.cpu_count()} CPU threads, {gpu}; Python {platform.python_version()}, "
            f"numpy {np.__version__}, scipy {scipy.__version__}, "
            f"scikit-image {skimage.__version__}, OpenCV {cv2.__version__}, "
            f"torch {torch.__version__}")


def timeit(fn: Callable[[], object], *, repeat: int = 3, warmup: int = 1) -> tuple[float, object]:
    """Best wall time in seconds over ``repeat`` runs after ``warmup`` runs, and the last result."""
    result = None
    for _ in range(warmup):
        result = fn()
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def print_table(title: str, columns: Sequence[str], rows: Sequence[Sequence[object]],
                *, ratio_of: int | None = None, baseline_row: int = 0, note: str = "") -> None:
    """Print a table; with ``ratio_of`` (a column index) add each row's ratio to the baseline row.

    Ratios are ``value / baseline`` so, for times, below 1 means faster than the baseline.
    """
    cols = list(columns)
    body = [[_fmt(v) for v in row] for row in rows]
    if ratio_of is not None and rows:
        base = float(rows[baseline_row][ratio_of])
        cols.append(f"{columns[ratio_of]} / {rows[baseline_row][0]}")
        for row, cells in zip(rows, body, strict=True):
            cells.append(f"{float(row[ratio_of]) / base:.2f}x" if base else "n/a")
    widths = [max(len(str(c)), *(len(r[i]) for r in body)) for i, c in enumerate(cols)]
    print(f"\n## {title}")
    print(f"machine: {machine_info()}")
    if note:
        print(note)
    print("  ".join(str(c).ljust(w) for c, w in zip(cols, widths, strict=True)))
    print("  ".join("-" * w for w in widths))
    for cells in body:
        print("  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)))


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
