"""``python -m patina`` runs the ``patina`` command."""

from patina.cli import main

raise SystemExit(main())
