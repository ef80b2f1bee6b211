"""Work that does not need the network's result, run on a thread of its own meanwhile.

The learned encoder's pass (seconds on a CPU) and its prompted masks depend on the image
and the strokes only, not on what the network learns from them; the network's learning
and estimate run one torch thread (:func:`.network.one_thread`). So on a machine of two
cores or more the two run side by side: a fresh ``segment`` of the speed benchmark's
620 x 413 scene spends 1.3 s learning and 3 s in the encoder, one after the other before.
"""

from __future__ import annotations

import atexit
import threading
import weakref
from collections import deque
from collections.abc import Callable
from typing import Any

from ..errors import Cancelled
from ..progress import Progress, report

__all__ = ["Background"]

# How often the waiting caller forwards the work's progress reports (and may cancel it).
_POLL_S = 0.1
# How long an exiting interpreter waits for a cancelled work to stop (an encoder block
# takes up to 0.5 s on one core).
_EXIT_WAIT_S = 5.0

_live: weakref.WeakSet[Background] = weakref.WeakSet()


@atexit.register
def _stop_all() -> None:
    """Cancel and wait for the works still running when the interpreter exits: a daemon
    thread killed inside torch's C++ code aborts the process ("terminate called without
    an active exception"), as a CLI run interrupted during the encoder's pass would."""
    works = list(_live)
    for work in works:
        work.cancel()
    for work in works:
        work._thread.join(_EXIT_WAIT_S)


class Background:
    """``function(*args, progress=...)`` on a daemon thread, its result taken by :meth:`result`.

    Parameters
    ----------
    function : callable
        Takes ``progress`` (the progress protocol's callback) as a keyword; raises
        :class:`patina.Cancelled` from it once :meth:`cancel` is called.
    *args
        Its positional arguments.

    Notes
    -----
    Daemon, so that an interpreter that exits (a cancelled CLI run) does not wait for it to
    end: it is cancelled, and stops at its next progress report.
    """

    def __init__(self, function: Callable[..., Any], *args: Any):
        self._stop = threading.Event()
        self._reports: deque[tuple[float, str]] = deque()  # made, not yet forwarded
        self._value: Any = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(function, args), daemon=True,
                                        name="patina-background")
        _live.add(self)
        self._thread.start()

    def _watch(self, fraction: float, message: str = "") -> None:
        self._reports.append((fraction, message))
        if self._stop.is_set():
            raise Cancelled("the background work was cancelled")

    def _run(self, function: Callable[..., Any], args: tuple) -> None:
        try:
            self._value = function(*args, progress=self._watch)
        except BaseException as error:  # re-raised in the caller's thread by result()
            self._error = error

    def cancel(self) -> None:
        """Stop the work at its next progress report (its result is then never taken)."""
        self._stop.set()

    def result(self, progress: Progress = None) -> Any:
        """Wait for the work, forwarding its progress reports to ``progress`` (those made
        before the wait too, in order); its return value.

        Raises
        ------
        Exception
            What the work raised; or what ``progress`` raised (:class:`patina.Cancelled`),
            after cancelling the work.
        """
        while True:
            alive = self._thread.is_alive()
            try:
                while self._reports:
                    report(progress, *self._reports.popleft())
            except BaseException:
                self.cancel()
                raise
            if not alive:
                break
            self._thread.join(_POLL_S)
        if self._error is not None:
            raise self._error
        return self._value
