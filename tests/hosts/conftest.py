"""The real-host tests run only with `make test-hosts` (PATINA_HOST_TESTS=1), not in `make test`.

Only ``test_*.py`` files are collected here: the others are helpers that run inside GIMP
(``gimp_cases.py``, ``gimp_ui.py``) or drive the root, and the suite's ``--doctest-modules``
must not import them in the host Python.
"""

import os
from pathlib import Path


def pytest_ignore_collect(collection_path: Path, config) -> bool | None:
    if collection_path.suffix != ".py":
        return None
    if os.environ.get("PATINA_HOST_TESTS") != "1" or not collection_path.name.startswith("test_"):
        return True
    return None
