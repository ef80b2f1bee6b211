"""GIMP with its user interface inside the root, on an Xvfb display, driven with xdotool.

Nothing here waits a fixed time or clicks at a fixed pixel: the driver polls on
state (the X server answering, the image window mapped, the screen settled, files
and processes in the root) and finds what it presses from the window it sees
(:meth:`Display.new_button`: a button that appeared in the window's status bar,
found by comparing two screenshots) or uses GIMP's keyboard shortcuts on the
focused image window. GIMP starts without its welcome dialog (``gimprc``), so
nothing covers the image window and it can take the keyboard focus.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from PIL import Image
from root import GIMP_CONFIG, PATINA, Root

DISPLAY = ":77"
GIMP_LOG = "/tmp/patina-gimp-ui.log"
SHOT = "/tmp/patina-ui-shot.png"
# The image window's title ends with "– GIMP" (single-window mode: the image's window).
IMAGE_WINDOW = "GIMP$"
# The status bar is the bottom of the image window; what a filter adds there while it runs
# (its progress and the Cancel button, right-aligned) lies within this many pixels of it.
STATUS_BAR = 48
# Colour change (0-255, any channel) that counts as a changed pixel.
CHANGED = 24
# A screen is settled when fewer pixels than this share change between two shots: a
# selection's marching ants never stop.
RESTLESS = 0.001
# A window with more colours than this shows a photograph: a dialog's widgets have 200 at
# most; Water Stains' dialog with its preview pane, 31,600.
PHOTO_COLOURS = 2000


def _spawn(root: Root, log: str, *command: str) -> subprocess.Popen:
    """Start ``command`` in the root on the display, its output to ``log`` (a root path)."""
    env = {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": "/root", "LANG": "C.UTF-8",
           "DISPLAY": DISPLAY, "OMP_NUM_THREADS": "2", "NO_AT_BRIDGE": "1"}
    with open(root.host_path(log), "w") as out:  # a file: GIMP's children keep pipes open
        return subprocess.Popen(["chroot", str(root.path), "/usr/bin/env", "-i",
                                 *(f"{k}={v}" for k, v in env.items()), *command],
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)


def proc_stat(pid: int | str) -> list[str] | None:
    """The fields of ``/proc/PID/stat`` after the command's name (state, ppid, pgrp, ...,
    utime and stime at 11 and 12), or None once the process has gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None


def _group_alive(group: int) -> bool:
    """Whether a process of process group ``group`` runs: zombies do not count (the group's
    leader, once it has exited, stays a zombie until it is waited for, and ``killpg(group,
    0)`` still succeeds on it)."""
    for entry in Path("/proc").glob("[0-9]*"):
        fields = proc_stat(entry.name)
        if fields is not None and fields[0] != "Z" and int(fields[2]) == group:
            return True
    return False


def _stop(proc: subprocess.Popen) -> None:
    """Stop ``proc`` and everything it started (its own process group).

    The group, not only ``proc``: dbus-run-session ends at once on SIGTERM, while the GIMP
    it started, with a plug-in's dialog open, outlived it and kept that plug-in running
    into later tests (whose checks for a running plug-in then failed).
    """
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    if not poll(lambda: not _group_alive(proc.pid), 15):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def poll(condition, timeout: float, every: float = 0.2):
    """``condition()``'s first true value within ``timeout`` seconds (None if none)."""
    end = time.monotonic() + timeout
    while True:
        value = condition()
        if value or time.monotonic() > end:
            return value or None
        time.sleep(every)


class Display:
    """The Xvfb display in the root: commands on it, its windows, screenshots."""

    def __init__(self, root: Root):
        self.root = root

    def run(self, *command: str, check: bool = True) -> str:
        return self.root.run(*command, env={"DISPLAY": DISPLAY}, check=check).stdout

    def answers(self) -> bool:
        """Whether the X server takes connections."""
        return self.root.run("xdotool", "getdisplaygeometry", env={"DISPLAY": DISPLAY},
                             check=False).returncode == 0

    def window(self, pattern: str = IMAGE_WINDOW, timeout: float = 60) -> str:
        """The id of the first visible window whose title matches ``pattern`` (waits for it)."""
        found = poll(lambda: self.run("xdotool", "search", "--onlyvisible", "--name", pattern,
                                      check=False).split(), timeout)
        if not found:
            raise AssertionError(f"no visible window named {pattern!r} within {timeout} s")
        return found[0]

    def geometry(self, window: str) -> tuple[int, int, int, int]:
        """x, y, width, height of ``window`` on the screen."""
        values = dict(line.split("=", 1) for line in
                      self.run("xdotool", "getwindowgeometry", "--shell", window).split())
        return tuple(int(values[k]) for k in ("X", "Y", "WIDTH", "HEIGHT"))

    def screenshot(self) -> np.ndarray:
        """The screen as an H x W x 3 uint8 array."""
        self.root.host_path(SHOT).unlink(missing_ok=True)
        self.run("scrot", "-o", SHOT)
        with Image.open(self.root.host_path(SHOT)) as shot:
            return np.asarray(shot.convert("RGB")).copy()

    def shows_photograph(self, window: str) -> bool:
        """Whether dialog ``window`` shows a photograph below its fields (a preview pane
        filled): it has more than :data:`PHOTO_COLOURS` colours, and its top third (the
        fields) fewer, as drawn widgets have (a window not yet drawn shows what lies under
        it, GIMP's canvas)."""
        x, y, w, h = self.geometry(window)
        shot = self.screenshot()[y:y + h, x:x + w]

        def colours(pixels):
            return len(np.unique(pixels.reshape(-1, 3), axis=0))

        return colours(shot[:h // 3]) < PHOTO_COLOURS < colours(shot)

    def settled(self, timeout: float = 60) -> np.ndarray:
        """A screenshot once two in a row are the same but for a few pixels (windows mapped
        and drawn; :data:`RESTLESS`)."""
        shots = [self.screenshot()]

        def same():
            shots.append(self.screenshot())
            return np.mean(_changed(shots[-2], shots[-1])) < RESTLESS

        if not poll(same, timeout, every=0.3):
            raise AssertionError(f"the screen kept changing for {timeout} s")
        return shots[-1]

    def focus(self, window: str) -> None:
        """Give ``window`` the keyboard focus (no window manager: set it directly)."""
        self.run("xdotool", "windowfocus", "--sync", window)

    def key(self, window: str, *keys: str) -> None:
        """Press ``keys`` (xdotool names, e.g. ``ctrl+z``) in ``window``, focused first."""
        self.focus(window)
        self.run("xdotool", "key", "--clearmodifiers", *keys)

    def click(self, x: int, y: int) -> None:
        self.run("xdotool", "mousemove", "--sync", str(x), str(y), "click", "1")

    def new_button(self, before: np.ndarray, window: str) -> tuple[int, int] | None:
        """Where to click the right-most thing that appeared in ``window``'s status bar since
        the screenshot ``before`` (GIMP's Cancel while a filter runs), or None.

        The changed columns of the status-bar band are grouped into runs (gaps under 8 px,
        e.g. between an icon and its label); the right-most run at least 12 px wide (not a
        redrawn border) is the button, clicked 10 px inside its right end, at the height of
        its changed rows.
        """
        x, y, w, h = self.geometry(window)
        now = self.screenshot()
        top, bottom = max(y, y + h - STATUS_BAR), min(y + h, now.shape[0])
        left, right = max(x, 0), min(x + w, now.shape[1])
        band = _changed(before[top:bottom, left:right], now[top:bottom, left:right])
        columns = np.flatnonzero(band.any(axis=0))
        if len(columns) == 0:
            return None
        breaks = np.flatnonzero(np.diff(columns) >= 8) + 1
        runs = [(run[0], run[-1]) for run in np.split(columns, breaks)]
        wide = [(start, end) for start, end in runs if end - start >= 12]  # not a border
        if not wide:
            return None
        start, end = wide[-1]
        rows = np.flatnonzero(band[:, start:end + 1].any(axis=1))
        return int(left + end - 10), int(top + (rows[0] + rows[-1]) // 2)


def _changed(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """Which pixels of two screenshots differ (:data:`CHANGED`), H x W bool."""
    return (np.abs(after.astype(int) - before.astype(int)) > CHANGED).any(axis=2)


@contextmanager
def gimp_ui(root: Root, code: str, ready: str, timeout: float = 180, gimprc: str = ""):
    """Start Xvfb and ``gimp`` running batch ``code``; yield once ``ready`` exists in the root
    and the image window is shown and drawn.

    Yields the :class:`Display`. GIMP and Xvfb (and whatever they started: each runs in its
    own process group) are stopped on exit. ``gimprc`` adds lines to GIMP's preferences.
    """
    flag = root.host_path(ready)
    flag.unlink(missing_ok=True)
    rc = root.host_path(f"{GIMP_CONFIG}/gimprc")
    rc.parent.mkdir(parents=True, exist_ok=True)
    rc.write_text("(show-welcome-dialog no)\n" + gimprc)
    display = Display(root)
    xvfb = _spawn(root, "/tmp/patina-xvfb.log", "Xvfb", DISPLAY, "-screen", "0", "1280x800x24",
                  "-nolisten", "tcp")
    gimp = None
    try:
        if not poll(lambda: xvfb.poll() is not None or display.answers(), 30) or \
                xvfb.poll() is not None:
            raise AssertionError("Xvfb did not start: "
                                 + root.host_path("/tmp/patina-xvfb.log").read_text())
        batch = f"import sys; sys.path.insert(0, '{PATINA}/tests/hosts'); {code}"
        gimp = _spawn(root, GIMP_LOG, "dbus-run-session", "--", "gimp", "--no-splash", "-n",
                      "--batch-interpreter=python-fu-eval", "-b", batch)
        if not poll(lambda: flag.exists() or gimp.poll() is not None, timeout) or \
                not flag.exists():
            _stop(gimp)
            log = root.host_path(GIMP_LOG).read_text(errors="replace")
            raise AssertionError(f"GIMP did not get ready:\n{log[-4000:]}")
        display.window()
        display.settled()
        yield display
    finally:
        if gimp is not None:
            _stop(gimp)
        _stop(xvfb)
