"""``python -m patina.specs PATH``: write the parameter tables (``docs/parameters.md``)."""

import sys
from pathlib import Path

from . import document

if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m patina.specs docs/parameters.md")
    Path(sys.argv[1]).write_text(document(), encoding="utf-8")
