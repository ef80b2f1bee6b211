"""GIMP with its user interface inside the root, on an Xvfb display, driven with xdotool."""

from __future__ import annotations

import subprocess
import time
from contextlib import contextmanager

from root import PATINA, Root

DISPLAY = ":77"


def _spawn(root: Root, *command: str, **env: str) -> subprocess.Popen:
    base = {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": "/root", "LANG": "C.UTF-8",
            "DISPLAY": DISPLAY, "OMP_NUM_THREADS": "2", "NO_AT_BRIDGE": "1", **env}
    return subprocess.Popen(["chroot", str(root.path), "/usr/bin/env", "-i",
                             *(f"{k}={v}" for k, v in base.items()), *command],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.stdout.read() if proc.stdout else ""


@contextmanager
def gimp_ui(root: Root, code: str, ready: str, timeout: float = 180):
    """Start Xvfb and ``gimp`` running batch ``code``; yield once ``ready`` exists in the root.

    Yields a function that runs a command in the root on the display. GIMP and Xvfb are
    stopped on exit (they are this process's children).
    """
    flag = root.host_path(ready)
    flag.unlink(missing_ok=True)
    xvfb = _spawn(root, "Xvfb", DISPLAY, "-screen", "0", "1280x800x24", "-nolisten", "tcp")
    gimp = None
    try:
        time.sleep(1.0)
        batch = f"import sys; sys.path.insert(0, '{PATINA}/tests/hosts'); {code}"
        gimp = _spawn(root, "dbus-run-session", "--", "gimp", "--no-splash", "-n",
                      "--batch-interpreter=python-fu-eval", "-b", batch)
        end = time.time() + timeout
        while not flag.exists():
            if gimp.poll() is not None or time.time() > end:
                raise AssertionError(f"GIMP did not get ready:\n{_stop(gimp)[-4000:]}")
            time.sleep(0.5)
        time.sleep(2.0)  # let the windows map and draw

        def on_display(*command: str) -> str:
            return root.run(*command, env={"DISPLAY": DISPLAY}).stdout

        yield on_display
    finally:
        if gimp is not None:
            _stop(gimp)
        _stop(xvfb)
