"""The Debian 13 root the real-host tests run in: build it, copy Patina in, run commands.

``build_root.sh`` builds (once) and caches the root; :class:`Root` mounts what
programs in it need, installs this checkout's core and plug-ins there, and runs
commands in it. Two Pythons are set up, as on a user's machine:

- the system ``python3``, which GIMP starts its plug-ins with; it can import the
  core only while :meth:`Root.set_in_process` has put a ``.pth`` file in place;
- ``/opt/patina/venv/bin/python``, a venv that always has the core: the Python
  ``patina install-plugin gimp`` names in the plug-in's config for bridge mode.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BUILD = Path(__file__).with_name("build_root.sh")
PATINA = "/opt/patina"                 # the checkout's copy inside the root
VENV_PYTHON = f"{PATINA}/venv/bin/python"
SYSTEM_PTH = "/usr/local/lib/python3.13/dist-packages/patina-core.pth"
HOME = "/root"
GIMP_CONFIG = f"{HOME}/.config/GIMP/3.0"
GIMP_PLUGINS = f"{GIMP_CONFIG}/plug-ins"


def build() -> Path:
    """Build the root (cached: quick when it is up to date) and return its path."""
    out = subprocess.run([str(BUILD)], check=True, stdout=subprocess.PIPE, text=True)
    return Path(out.stdout.strip().splitlines()[-1])


class Root:
    """A built root with /proc, /dev and /dev/pts mounted while it is open."""

    def __init__(self, path: Path):
        self.path = path
        self._mounts: list[Path] = []

    def __enter__(self) -> Root:
        for source, target, args in (("proc", "proc", ["-t", "proc"]),
                                     ("/dev", "dev", ["--bind"]),
                                     ("/dev/pts", "dev/pts", ["--bind"])):
            where = self.path / target
            if subprocess.run(["mountpoint", "-q", str(where)]).returncode != 0:
                subprocess.run(["mount", *args, source, str(where)], check=True)
                self._mounts.append(where)
        return self

    def __exit__(self, *exc) -> None:
        for where in reversed(self._mounts):
            subprocess.run(["umount", "-l", str(where)], check=False)
        self._mounts.clear()

    def host_path(self, inside: str) -> Path:
        """This machine's path of a path inside the root."""
        return self.path / inside.lstrip("/")

    def run(self, *command: str, input: str | None = None, timeout: float = 600,
            env: dict[str, str] | None = None, check: bool = True) -> subprocess.CompletedProcess:
        """Run a command in the root with a clean environment; output is captured as text."""
        base = {"PATH": "/usr/local/bin:/usr/bin:/bin:/usr/sbin:/sbin", "HOME": HOME,
                "LANG": "C.UTF-8", "OMP_NUM_THREADS": "2", "NO_AT_BRIDGE": "1"}
        base.update(env or {})
        result = subprocess.run(["chroot", str(self.path), "/usr/bin/env", "-i",
                                 *(f"{k}={v}" for k, v in base.items()), *command],
                                input=input, capture_output=True, text=True, timeout=timeout)
        if check and result.returncode != 0:
            raise AssertionError(f"{' '.join(command)} exited with {result.returncode}:\n"
                                 f"{result.stdout[-4000:]}\n{result.stderr[-4000:]}")
        return result

    def install_patina(self, probe: bool = True) -> None:
        """Copy this checkout's core and plug-ins in, make the venv, install the GIMP plug-in.

        With ``probe`` the copy of the core also gets ``tests/hosts/probe_job.py`` as one
        more job (the tests'; the README's screenshots go without it).
        """
        target = self.host_path(PATINA)
        for part in ("core", "plugins", "tests/hosts"):
            shutil.rmtree(target / part, ignore_errors=True)
            shutil.copytree(REPO / part, target / part,
                            ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        if probe:
            # the probe job: the generic roles and outputs through the plug-ins (tests only),
            # one more module in the copy's explicit list of job modules
            methods = target / "core" / "patina" / "hosts" / "methods"
            shutil.copyfile(REPO / "tests" / "hosts" / "probe_job.py", methods / "probe.py")
            listing = (methods / "__init__.py").read_text(encoding="utf-8")
            modules = re.search(r"^MODULES = \((.*?)\)$", listing, re.M)
            if modules is None:
                raise RuntimeError("hosts/methods/__init__.py: no 'MODULES = (...)' line")
            (methods / "__init__.py").write_text(
                listing[:modules.end(1)] + ', "probe"' + listing[modules.end(1):],
                encoding="utf-8")
        # the synthetic lake of the reflection cases (tests/reflection_scenes.py)
        shutil.copyfile(REPO / "tests" / "reflection_scenes.py",
                        target / "tests" / "reflection_scenes.py")
        if not self.host_path(VENV_PYTHON).exists():
            self.run("python3", "-m", "venv", "--system-site-packages", "--without-pip",
                     f"{PATINA}/venv")
        site = next(self.host_path(f"{PATINA}/venv/lib").glob("python3*/site-packages"))
        (site / "patina-core.pth").write_text(f"{PATINA}/core\n")
        shutil.rmtree(self.host_path(f"{HOME}/.config/GIMP"), ignore_errors=True)
        self.run(VENV_PYTHON, "-m", "patina", "install-plugin", "gimp")

    def set_in_process(self, on: bool) -> None:
        """Let GIMP's Python (the system one) import the core, or not (bridge mode)."""
        pth = self.host_path(SYSTEM_PTH)
        if on:
            pth.parent.mkdir(parents=True, exist_ok=True)
            pth.write_text(f"{PATINA}/core\n")
        elif pth.exists():
            pth.unlink()

    def gimp_batch(self, code: str, timeout: float = 600) -> subprocess.CompletedProcess:
        """Run Python ``code`` in ``gimp-console-3.0`` batch mode (the code read from stdin)."""
        return self.run("gimp-console-3.0", "-i", "-d", "-f", "--batch-interpreter=python-fu-eval",
                        "-b", "-", "--quit", input=code, timeout=timeout, check=False)


def cache_dir() -> Path:
    """Where the root is cached (``PATINA_HOSTS_CACHE``)."""
    return Path(os.environ.get("PATINA_HOSTS_CACHE", "/var/cache/patina-hosts"))
