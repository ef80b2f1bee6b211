"""One progress protocol for all long work.

A progress callback is any callable ``progress(fraction, message)`` with
``fraction`` in [0, 1]. It may raise :class:`patina.Cancelled` to stop the
work; the method then raises it on to the caller and returns nothing. The CLI
shows the calls as a tqdm bar (:func:`tqdm_progress`), the GIMP and Krita
plug-ins as their progress bars.

Methods take ``progress=None`` and call :func:`report`, or hand a
:func:`subrange` of their own callback to a sub-step.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Protocol

from .errors import Cancelled, InputError

__all__ = ["Cancelled", "Progress", "ProgressCallback", "report", "subrange", "tqdm_progress"]


class ProgressCallback(Protocol):
    """Signature of a progress callback: ``(fraction, message) -> None``."""

    def __call__(self, fraction: float, message: str) -> None: ...


Progress = ProgressCallback | Callable[[float, str], None] | None


def check_progress(progress: Progress) -> Progress:
    """Validate a ``progress`` argument (None or a callable)."""
    if progress is not None and not callable(progress):
        raise InputError("progress", "None or a callable (fraction, message)", progress)
    return progress


def report(progress: Progress, fraction: float, message: str = "") -> None:
    """Send ``fraction`` (clipped to [0, 1]) and ``message`` to ``progress``.

    A ``None`` callback does nothing. :class:`Cancelled` raised by the
    callback propagates to stop the work.
    """
    if progress is not None:
        progress(min(1.0, max(0.0, float(fraction))), message)


def subrange(progress: Progress, start: float, stop: float) -> Progress:
    """A callback that maps a sub-step's [0, 1] onto [start, stop] of ``progress``."""
    if progress is None:
        return None

    def sub(fraction: float, message: str = "") -> None:
        report(progress, start + (stop - start) * min(1.0, max(0.0, fraction)), message)

    return sub


@contextmanager
def tqdm_progress(description: str = "", *, disable: bool | None = None,
                  eta: bool = False) -> Iterator[Progress]:
    """A progress callback drawing a tqdm bar on stderr, for the CLI.

    ``disable=None`` hides the bar when stderr is not a terminal; ``eta`` adds the
    time taken and tqdm's estimate of the time left (from the rate so far).
    """
    from tqdm import tqdm

    layout = "{desc} {percentage:3.0f}%|{bar}| " + ("{elapsed}<{remaining} " if eta else "")
    bar = tqdm(total=1000, desc=description, unit="‰", disable=disable, leave=False,
               bar_format=layout)

    def callback(fraction: float, message: str = "") -> None:
        bar.n = round(1000 * fraction)
        if message:
            # The message after the bar, as it is (tqdm's postfix would prefix ", ").
            bar.bar_format = layout + message.replace("{", "{{").replace("}", "}}")
        bar.refresh()

    try:
        yield callback
    finally:
        bar.close()
