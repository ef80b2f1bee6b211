"""Helpers shared by the subcommands: argument types, outputs, progress.

Every command that writes files uses :class:`Outputs`, so that a doomed run
fails before any work with one line naming the option, and a run that fails
(or is interrupted) part-way leaves nothing behind::

    outputs = Outputs(inputs=[args.image])
    outputs.file("--out", args.out)                 # checked now, before loading anything
    outputs.folder("--masks-dir", args.masks_dir)   # not created yet
    ...                                             # the work
    outputs.add("--out", result)                    # encoded now, nothing written yet
    outputs.add("--masks-dir", mask, name="mask_0.png")
    outputs.commit()                                # every file renamed into place, or none
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import InputError

if TYPE_CHECKING:
    import numpy as np

__all__ = ["Outputs", "check_outputs", "hex_color", "point", "progress_bar"]

_SUFFIXES = (".png", ".tif", ".tiff")


class Outputs:
    """A command's output files and folders: checked up front, written all or nothing.

    Parameters
    ----------
    inputs : iterable of path-like or None
        The files the command reads (None entries ignored): never overwritten.
    """

    def __init__(self, inputs: Iterable[str | os.PathLike | None] = ()):
        self.inputs = [os.fspath(p) for p in inputs if p is not None]
        self._files: dict[str, Path] = {}
        self._folders: dict[str, Path] = {}
        self._staged: list[tuple[Path, bytes]] = []
        self._labels: list[str] = []

    def _claim(self, option: str, path: Path) -> None:
        target = os.path.realpath(path)
        for other, known in (*self._files.items(), *self._folders.items()):
            if os.path.realpath(known) == target:
                raise InputError(option, f"a different path from {other}", str(path))

    def file(self, option: str, path: str | os.PathLike | None, *,
             suffixes: Iterable[str] = _SUFFIXES) -> Path | None:
        """Check the output file of ``option`` (None: not asked for) before any work.

        Its folder must exist and be writable; it must not be a folder, one of the
        inputs or another output, and must end in one of ``suffixes``.
        """
        from ..image import check_output_path

        if path is None:
            return None
        p = check_output_path(path, inputs=self.inputs, suffixes=suffixes, name=option)
        self._claim(option, p)
        self._files[option] = p
        return p

    def folder(self, option: str, path: str | os.PathLike | None) -> Path | None:
        """Check the output folder of ``option``: a folder or creatable, and writable.

        A missing folder is created only by :meth:`commit`, so a failed run
        leaves none behind.
        """
        if path is None:
            return None
        p = Path(path)
        if p.exists() and not p.is_dir():
            raise InputError(option, "a folder", str(path), "it is a file")
        existing = next((d for d in (p, *p.parents) if d.exists()), Path("."))
        if not existing.is_dir():
            raise InputError(option, "a folder", str(path), f"{existing} is a file")
        from ..image import check_writable_folder

        check_writable_folder(existing, option, str(path))
        self._claim(option, p)
        self._folders[option] = p
        return p

    def add(self, option: str, image: np.ndarray, *, name: str | None = None,
            bits: int = 8) -> Path:
        """Encode ``image`` for the file of ``option`` (or file ``name`` in its folder).

        Nothing is written until :meth:`commit`.
        """
        from ..image import encode

        if name is None:
            path = self._files[option]
        else:
            path = self._folders[option] / name
            if path.is_dir():
                raise InputError(option, "a folder without a sub-folder named " + name,
                                 str(self._folders[option]))
            if any(os.path.realpath(path) == os.path.realpath(p) for p in self.inputs):
                raise InputError(option, "a folder without the input files in it", str(path),
                                 "refusing to overwrite an input")
        self._staged.append((path, encode(image, path.suffix, bits=bits, name=option)))
        self._labels.append(option)
        return path

    def commit(self) -> list[Path]:
        """Write every added file (temporary files, then renames); on failure, none."""
        from ..image import write_files

        write_files(self._staged, self._labels)
        written = [path for path, _ in self._staged]
        self._staged, self._labels = [], []
        return written


def check_outputs(outputs: Iterable[str | os.PathLike | None],
                  inputs: Iterable[str | os.PathLike | None], **kwargs) -> None:
    """Before any work: each output (of ``--out``) can be written and is none of the inputs."""
    checked = Outputs(inputs)
    for k, path in enumerate(outputs):
        checked.file("--out" if k == 0 else f"--out ({k + 1})", path, **kwargs)


def hex_color(text: str) -> tuple[float, float, float]:
    """argparse type: ``#rrggbb``, ``rrggbb`` or ``#rgb`` -> RGB in [0, 1]."""
    from ..validate import parse_color  # only when a command runs, not for --help

    try:
        return tuple(float(c) for c in parse_color(text))
    except InputError as err:
        raise argparse.ArgumentTypeError(f"expected {err.expected}, got {text!r}") from None


def point(text: str) -> tuple[float, float]:
    """argparse type: ``X,Y`` -> (x, y) in pixels."""
    try:
        x, y = (float(v) for v in text.replace(",", " ").split())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y, got {text!r}") from None
    return x, y


def progress_bar(args: argparse.Namespace, description: str):
    """The CLI's progress callback: a tqdm bar on stderr (hidden with --quiet or no tty)."""
    from ..progress import tqdm_progress

    return tqdm_progress(description, disable=True if getattr(args, "quiet", False) else None)
