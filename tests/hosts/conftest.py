"""The real-host tests run only with `make test-hosts` (PATINA_HOST_TESTS=1), not in `make test`."""

import os
from pathlib import Path


def pytest_ignore_collect(collection_path: Path, config) -> bool | None:
    if os.environ.get("PATINA_HOST_TESTS") != "1" and collection_path.suffix == ".py":
        return True
    return None
