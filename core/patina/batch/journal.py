"""The journal next to a job file: what each finished job wrote and read, for resuming."""

from __future__ import annotations

import json
import os
from pathlib import Path

from .jobs import Job, Outcome
from .worker import _fingerprint, _named_inputs

__all__ = ["Journal"]


class Journal:
    """Finished jobs, one JSON object a line, appended as they finish (a kill loses none)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.entries: dict[str, dict] = {}
        if self.path.is_file():
            with open(self.path, encoding="utf-8") as f:
                for line in f:
                    try:
                        entry = json.loads(line)
                        self.entries[entry["key"]] = entry
                    except (ValueError, KeyError, TypeError):
                        continue  # a line torn by a kill mid-write
        self._file = None

    def compact(self) -> None:
        """Rewrite the journal with the latest entry of each job only (atomically)."""
        from ..image import write_atomic

        text = "".join(json.dumps(e) + "\n" for e in self.entries.values())
        write_atomic(self.path, text.encode("utf-8"), "journal")

    def unchanged(self, job: Job) -> bool:
        """Done before with the same command line, its outputs there, its inputs the same."""
        entry = self.entries.get(job.key)
        if entry is None or not entry["outputs"]:
            return False
        if not all(os.path.isfile(p) for p in entry["outputs"]):
            return False
        inputs = entry["inputs"]
        if _named_inputs(job, entry["outputs"]) != sorted(inputs):
            return False
        try:
            return all(_fingerprint(p, known)[2] == known[2] for p, known in inputs.items())
        except OSError:
            return False

    def record(self, outcome: Outcome) -> None:
        entry = {"key": outcome.job.key, "line": outcome.job.line,
                 "outputs": list(outcome.outputs), "inputs": outcome.inputs,
                 "seconds": round(outcome.seconds, 3)}
        self.entries[entry["key"]] = entry
        if self._file is None:
            self._file = open(self.path, "a", encoding="utf-8")
        self._file.write(json.dumps(entry) + "\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
