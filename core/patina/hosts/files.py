"""The bytes of a ``file`` output (a compressed ``.npz``) that a host keeps with the image.

Core side (numpy); :mod:`.roles` reads such a file for a later job through
:func:`unpack_file`, :mod:`.run` writes one with :func:`pack_file`.
"""

from __future__ import annotations

import io
from collections.abc import Mapping

import numpy as np

from .protocol import JobError

__all__ = ["pack_file", "unpack_file"]


def pack_file(arrays: Mapping[str, object]) -> bytes:
    """A ``file`` output's arrays as the bytes a host keeps (a compressed .npz)."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.asarray(v) for k, v in arrays.items()})
    return buffer.getvalue()


def unpack_file(data: bytes, name: str = "file") -> dict[str, np.ndarray]:
    """The arrays of :func:`pack_file`'s bytes.

    Raises
    ------
    JobError
        The bytes are not such a file (damaged, or written by something else).
    """
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            return {k: archive[k] for k in archive.files}
    except (OSError, ValueError, EOFError) as err:
        raise JobError(f"the file {name!r} kept with the image is unreadable ({err}); run "
                       "the job that makes it again") from None
