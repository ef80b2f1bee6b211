"""Run every benchmark module (``benchmarks/bench_*.py``), or those named on the command line.

Each module defines ``main(argv: list[str]) -> None`` and prints its tables.
``make bench BENCH_ARGS="stains --data ../shared/data"`` runs one with options.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    sys.path.insert(0, str(HERE))
    names = sorted(p.stem for p in HERE.glob("bench_*.py"))
    chosen = [a for a in argv if not a.startswith("-") and f"bench_{a}" in names]
    rest = [a for a in argv if a not in chosen]
    for name in [f"bench_{c}" for c in chosen] or names:
        importlib.import_module(name).main(rest)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
