"""GIMP with its user interface inside the root, on an Xvfb display, driven with xdotool."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from contextlib import contextmanager

from root import PATINA, Root

DISPLAY = ":77"
GIMP_LOG = "/tmp/patina-gimp-ui.log"


def _spawn(root: Root, log: str, *command: str) -> subprocess.Popen:
    """Start ``command`` in the root on the display, its output to ``log`` (a root path)."""
    env = {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": "/root", "LANG": "C.UTF-8",
           "DISPLAY": DISPLAY, "OMP_NUM_THREADS": "2", "NO_AT_BRIDGE": "1"}
    with open(root.host_path(log), "w") as out:  # a file: GIMP's children keep pipes open
        return subprocess.Popen(["chroot", str(root.path), "/usr/bin/env", "-i",
                                 *(f"{k}={v}" for k, v in env.items()), *command],
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    """Stop ``proc`` and everything it started (its own process group)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@contextmanager
def gimp_ui(root: Root, code: str, ready: str, timeout: float = 180):
    """Start Xvfb and ``gimp`` running batch ``code``; yield once ``ready`` exists in the root.

    Yields a function that runs a command in the root on the display. GIMP and Xvfb (and
    whatever they started: each runs in its own process group) are stopped on exit.
    """
    flag = root.host_path(ready)
    flag.unlink(missing_ok=True)
    xvfb = _spawn(root, "/tmp/patina-xvfb.log", "Xvfb", DISPLAY, "-screen", "0", "1280x800x24",
                  "-nolisten", "tcp")
    gimp = None
    try:
        time.sleep(1.0)
        batch = f"import sys; sys.path.insert(0, '{PATINA}/tests/hosts'); {code}"
        gimp = _spawn(root, GIMP_LOG, "dbus-run-session", "--", "gimp", "--no-splash", "-n",
                      "--batch-interpreter=python-fu-eval", "-b", batch)
        end = time.time() + timeout
        while not flag.exists():
            if gimp.poll() is not None or time.time() > end:
                _stop(gimp)
                log = root.host_path(GIMP_LOG).read_text(errors="replace")
                raise AssertionError(f"GIMP did not get ready:\n{log[-4000:]}")
            time.sleep(0.5)
        time.sleep(2.0)  # let the windows map and draw

        def on_display(*command: str) -> str:
            return root.run(*command, env={"DISPLAY": DISPLAY}).stdout

        yield on_display
    finally:
        if gimp is not None:
            _stop(gimp)
        _stop(xvfb)
