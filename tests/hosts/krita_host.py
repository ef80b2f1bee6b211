"""Krita inside the root: install the plug-in and a startup extension, run Krita under Xvfb.

Krita loads Python plug-ins enabled in kritarc when it starts; a test adds one
more, ``patina_krita_cases``, whose ``__init__`` imports a module from
``tests/hosts`` and calls its ``start()``: that module does the work once the
first window exists and ends Krita itself. ``xvfb-run -a`` gives it a display.
"""

from __future__ import annotations

from root import HOME, PATINA, VENV_PYTHON, Root

PYKRITA = f"{HOME}/.local/share/krita/pykrita"
KRITARC = f"{HOME}/.config/kritarc"
CASES_PLUGIN = "patina_krita_cases"


def install(root: Root, module: str) -> None:
    """Install Patina's Krita plug-in (``patina install-plugin krita``) and the startup module.

    Krita's user settings start from a kritarc holding only what the installer writes.
    """
    root.host_path(KRITARC).unlink(missing_ok=True)
    for name in ("kritadisplayrc", "kritashortcutsrc"):
        root.host_path(f"{HOME}/.config/{name}").unlink(missing_ok=True)
    root.run(VENV_PYTHON, "-m", "patina", "install-plugin", "krita")
    folder = root.host_path(f"{PYKRITA}/{CASES_PLUGIN}")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "__init__.py").write_text(
        f"import sys\nsys.path.insert(0, '{PATINA}/tests/hosts')\n"
        f"import {module}\n{module}.start()\n")
    root.host_path(f"{PYKRITA}/{CASES_PLUGIN}.desktop").write_text(
        "[Desktop Entry]\nType=Service\nServiceTypes=Krita/PythonPlugin\n"
        f"X-KDE-Library={CASES_PLUGIN}\nX-Python-2-Compatible=false\nName=Patina test cases\n")
    root.run(VENV_PYTHON, "-c", "import sys; from pathlib import Path; "
             "from patina.commands._host_krita import enable_in_kritarc; "
             f"enable_in_kritarc(Path('{KRITARC}'), '{CASES_PLUGIN}')")


def run_krita(root: Root, env: dict[str, str], timeout: float = 600,
              files: tuple[str, ...] = ()):
    """Start Krita under ``xvfb-run -a`` with ``env`` (and ``files`` to open, paths in the root);
    it quits when the startup module ends it."""
    return root.run("timeout", str(int(timeout)), "xvfb-run", "-a", "-s",
                    "-screen 0 1280x800x24", "krita", "--nosplash", *files,
                    env=env, timeout=timeout + 30, check=False)
