"""The values a host and a job exchange: rasters, requests, results, errors.

A host hands a :class:`Request` (the job's name, its parameters and its
inputs: rasters aligned with the image layer and polylines in that layer's
pixel coordinates) and gets a :class:`Result` (layers to add above the
source, a selection to set). Rasters are raw row-major bytes with a shape and
a dtype, so a host reads and writes them without numpy; on disk they are .npy
files (:func:`write_npy`, :func:`read_npy`), which numpy reads as they are.

Standard-library only, like the rest of the host-neutral protocol.
"""

from __future__ import annotations

import ast
import hashlib
import json
import math
import struct
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["MAX_PREVIEW_SIDE", "JobCancelled", "JobError", "Raster", "Request", "Result",
           "load_request", "load_result",
           "parse_line", "progress_line", "read_npy", "save_request", "save_result", "write_npy"]

#: numpy dtype strings a raster may have, with their item sizes.
DTYPES = {"<f4": 4, "<f8": 8, "|u1": 1, "<u2": 2}
_MAGIC = b"\x93NUMPY"


try:  # in the core: the job errors are Patina's own
    from ..errors import Cancelled as _Cancelled
    from ..errors import PatinaError as _PatinaError
except ImportError:  # a plug-in's copy, outside the patina package
    _PatinaError = Exception
    _Cancelled = Exception


class JobError(_PatinaError):
    """A job cannot run on what the host gave it; the message is for the user.

    In the core a :class:`patina.PatinaError`: :func:`patina.hosts.run_job` turns
    every ``PatinaError`` but :class:`patina.Cancelled` into this one.
    """


class JobCancelled(_Cancelled):
    """The user cancelled the job; nothing was changed.

    In the core a :class:`patina.Cancelled`, so a host's progress callback raises
    it to stop the core, and :func:`patina.hosts.run_job` raises it for any
    ``Cancelled``.
    """

#: The largest preview a request may ask for (:attr:`Request.preview`).
MAX_PREVIEW_SIDE = 4096


@dataclass(frozen=True)
class Raster:
    """Pixels as raw bytes: ``height`` rows of ``width`` pixels of ``channels`` values.

    Attributes
    ----------
    data : bytes
        Row-major, channels last, little-endian values of ``dtype``.
    height, width, channels : int
        The shape; a mask has one channel.
    dtype : str
        A key of :data:`DTYPES`: ``<f4`` (float32, values in [0, 1]), ``<f8``,
        ``|u1`` (8 bits) or ``<u2`` (16 bits).
    """

    data: bytes
    height: int
    width: int
    channels: int
    dtype: str = "<f4"

    def __post_init__(self) -> None:
        if self.dtype not in DTYPES:
            raise JobError(f"raster: unsupported value type {self.dtype!r}")
        expected = self.height * self.width * self.channels * DTYPES[self.dtype]
        if len(self.data) != expected:
            raise JobError(f"raster: {len(self.data)} bytes for a {self.width} x {self.height} "
                           f"x {self.channels} {self.dtype} raster ({expected} expected)")

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.height, self.width, self.channels)

    def is_zero(self) -> bool:
        """Whether every value is 0 (an empty mask)."""
        return self.data.count(0) == len(self.data)

    def crop(self, x: int, y: int, width: int, height: int) -> Raster:
        """The ``width`` x ``height`` part whose top-left pixel is (x, y); it must fit."""
        if not (0 <= x and 0 <= y and x + width <= self.width and y + height <= self.height):
            raise JobError(f"raster: crop {width} x {height} at ({x}, {y}) outside "
                           f"{self.width} x {self.height}")
        pixel = self.channels * DTYPES[self.dtype]
        row = self.width * pixel
        data = b"".join(self.data[(y + r) * row + x * pixel:(y + r) * row + (x + width) * pixel]
                        for r in range(height))
        return Raster(data, height, width, self.channels, self.dtype)


@dataclass
class Request:
    """A job to run, with everything a host collected for it.

    Attributes
    ----------
    job : str
        The job's name (a key of :data:`patina.hosts.JOBS`).
    params : dict
        Parameter values by name (validated with :func:`patina.hosts.check_params`).
    rasters : dict of str to Raster
        ``image`` and, when present, ``scribbles`` (aligned with the image) and
        ``region`` (the selection over the image, one channel); other roles' rasters
        under their input's key (``brush``, ``object/0``, ...).
    paths : dict of str to list
        Path role -> polylines, each a list of ``[x, y]`` in the image layer's pixels.
    values : dict
        JSON values of other roles by input key (a point pair, a layer list).
    files : dict of str to bytes
        Files stored with the image by earlier jobs, by input key.
    document : str
        The host's name for this image and layer across runs (sessions); empty for none.
    layer_dtype : str
        The value type (a key of :data:`DTYPES`) the result's layers come back in: a host
        that stores 8 or 16 bits writes them as they are, with no conversion of its own.
    layer_alpha : bool
        Give every result layer an alpha channel (opaque where the job gives none), as the
        host's new layers have one.
    preview : int
        0: run the job. Else the longest side, in pixels, of a preview of it: the result
        is then one 8-bit RGB layer ``preview`` of at most that size, the job's layers
        composited over the image as the host would show them (the job's
        :attr:`~patina.hosts.jobs.Job.preview` says how it is made).
    """

    job: str
    params: dict = field(default_factory=dict)
    rasters: dict[str, Raster] = field(default_factory=dict)
    paths: dict[str, list[list[list[float]]]] = field(default_factory=dict)
    values: dict = field(default_factory=dict)
    files: dict[str, bytes] = field(default_factory=dict)
    document: str = ""
    layer_dtype: str = "<f4"
    layer_alpha: bool = False
    preview: int = 0

    def inputs_digest(self) -> str:
        """A digest of what the host read for the job besides its parameters: the rasters,
        paths and values. A host's preview looks at it to see the document change under it
        (a brush layer painted on, an object moved, a source line edited)."""
        digest = hashlib.blake2b(digest_size=16)
        for key in sorted(self.rasters):
            raster = self.rasters[key]
            digest.update(f"{key}:{raster.shape}:{raster.dtype}".encode())
            digest.update(raster.data)
        digest.update(repr((sorted(self.paths.items()),
                            sorted(self.values.items(), key=lambda kv: kv[0]))).encode())
        return digest.hexdigest()


@dataclass
class Result:
    """What a job gives back.

    Attributes
    ----------
    layers : list of (str, Raster)
        New layers, bottom first, each the size of the image layer and aligned with it.
    selection : Raster or None
        A one-channel mask over the image layer to make the selection.
    files : dict of str to bytes
        Files to keep with the image (a GIMP parasite, a Krita annotation), by name,
        replacing any of that name; a later job reads them with a ``file`` input.

    The blend mode, opacity and composite space of each layer are its job's
    :class:`~patina.hosts.jobs.Output` of that name.
    """

    layers: list[tuple[str, Raster]] = field(default_factory=list)
    selection: Raster | None = None
    files: dict[str, bytes] = field(default_factory=dict)


def write_npy(path: str | Path, raster: Raster) -> None:
    """Write ``raster`` as a version 1.0 .npy file of shape (H, W, C)."""
    header = repr({"descr": raster.dtype, "fortran_order": False, "shape": raster.shape})
    # The header ends in a newline and pads magic + header to a multiple of 64 bytes.
    pad = 64 - (len(_MAGIC) + 4 + len(header) + 1) % 64
    text = (header + " " * pad + "\n").encode("latin1")
    with open(path, "wb") as f:
        f.write(_MAGIC + b"\x01\x00" + struct.pack("<H", len(text)) + text)
        f.write(raster.data)


def read_npy(path: str | Path) -> Raster:
    """Read a C-ordered .npy file of shape (H, W), or (H, W, C), as a :class:`Raster`.

    Raises
    ------
    JobError
        Not a .npy file, Fortran order, another shape or an unsupported dtype.
    """
    data = Path(path).read_bytes()
    if data[:6] != _MAGIC or len(data) < 12 or data[6] not in (1, 2, 3):
        raise JobError(f"{path}: not a .npy file")
    if data[6] == 1:
        size, start = struct.unpack("<H", data[8:10])[0], 10
    else:
        size, start = struct.unpack("<I", data[8:12])[0], 12
    try:
        header = ast.literal_eval(data[start:start + size].decode("latin1"))
        descr, fortran, shape = header["descr"], header["fortran_order"], tuple(header["shape"])
    except (ValueError, SyntaxError, KeyError, TypeError, MemoryError, RecursionError):
        raise JobError(f"{path}: unreadable .npy header") from None
    if fortran or len(shape) not in (2, 3) or not all(
            isinstance(n, int) and n > 0 for n in shape):
        raise JobError(f"{path}: expected a C-ordered H x W [x C] array, got shape {shape}")
    descr = {"<u1": "|u1", "=f4": "<f4"}.get(descr, descr)
    return Raster(data[start + size:], shape[0], shape[1], shape[2] if len(shape) == 3 else 1,
                  descr)


# --------------------------------------------------------------------------
# The bridge's files: a folder with job.json and one .npy per raster.

REQUEST_FILE = "job.json"
RESULT_FILE = "result.json"


def _write_rasters(folder: Path, prefix: str, rasters: dict[str, Raster]) -> dict[str, str]:
    files = {}
    for i, (key, raster) in enumerate(rasters.items()):
        files[key] = f"{prefix}-{i}.npy"
        write_npy(folder / files[key], raster)
    return files


def _write_files(folder: Path, prefix: str, blobs: dict[str, bytes]) -> dict[str, str]:
    names = {}
    for i, (key, data) in enumerate(blobs.items()):
        names[key] = f"{prefix}-file-{i}.bin"
        (folder / names[key]).write_bytes(data)
    return names


def save_request(folder: str | Path, request: Request, version: str) -> None:
    """Write ``request`` into ``folder`` for ``python -m patina.hosts.server run FOLDER``."""
    folder = Path(folder)
    doc = {"version": version, "job": request.job, "params": request.params,
           "paths": request.paths, "values": request.values, "document": request.document,
           "layer_dtype": request.layer_dtype, "layer_alpha": request.layer_alpha,
           "preview": request.preview,
           "rasters": _write_rasters(folder, "in", request.rasters),
           "files": _write_files(folder, "in", request.files)}
    (folder / REQUEST_FILE).write_text(json.dumps(doc), encoding="utf-8")


def load_request(folder: str | Path) -> tuple[Request, str]:
    """Read what :func:`save_request` wrote: the request and the writer's Patina version."""
    folder = Path(folder)
    try:
        doc = json.loads((folder / REQUEST_FILE).read_text(encoding="utf-8"))
        rasters = {key: read_npy(folder / name) for key, name in doc["rasters"].items()}
        files = {key: (folder / name).read_bytes() for key, name in doc["files"].items()}
        request = Request(doc["job"], doc["params"], rasters, doc["paths"], doc["values"], files,
                          doc["document"], doc.get("layer_dtype", "<f4"),
                          doc.get("layer_alpha", False), doc.get("preview", 0))
        _check_request(request)
        return request, doc["version"]
    except (OSError, ValueError, KeyError, TypeError, AttributeError, struct.error) as err:
        raise JobError(f"bridge: unreadable job in {folder} ({err})") from None


def _check_request(request: Request) -> None:
    """The types a job file must hold (it comes from outside): TypeError/ValueError if not."""
    if not isinstance(request.job, str) or not isinstance(request.params, dict):
        raise TypeError("job must be a name and params a mapping")
    if not isinstance(request.paths, dict) or not isinstance(request.values, dict):
        raise TypeError("paths and values must be mappings")
    if not isinstance(request.document, str):
        raise TypeError("document must be a file name")
    if request.layer_dtype not in DTYPES or not isinstance(request.layer_alpha, bool):
        raise ValueError(f"layer_dtype must be one of {sorted(DTYPES)} and layer_alpha a bool")
    if not isinstance(request.preview, int) or isinstance(request.preview, bool) or \
            not 0 <= request.preview <= MAX_PREVIEW_SIDE:
        raise ValueError(f"preview must be a side of 0 to {MAX_PREVIEW_SIDE} pixels")
    for role, lines in request.paths.items():
        for line in lines:
            if len(line) < 1 or any(len(p) != 2 or not all(
                    isinstance(v, int | float) and math.isfinite(v) for v in p) for p in line):
                raise ValueError(f"path {role!r}: expected polylines of finite [x, y] points")


def save_result(folder: str | Path, result: Result) -> None:
    """Write ``result`` into ``folder``: .npy per layer and the selection, files, result.json."""
    folder = Path(folder)
    names = _write_rasters(folder, "out", dict(result.layers))
    layers = [{"name": name, "file": names[name]} for name, _ in result.layers]
    selection = None
    if result.selection is not None:
        selection = "out-selection.npy"
        write_npy(folder / selection, result.selection)
    doc = {"layers": layers, "selection": selection,
           "files": _write_files(folder, "out", result.files)}
    (folder / RESULT_FILE).write_text(json.dumps(doc), encoding="utf-8")


def load_result(folder: str | Path) -> Result:
    """Read what :func:`save_result` wrote."""
    folder = Path(folder)
    try:
        doc = json.loads((folder / RESULT_FILE).read_text(encoding="utf-8"))
        layers = [(item["name"], read_npy(folder / item["file"])) for item in doc["layers"]]
        selection = doc["selection"] and read_npy(folder / doc["selection"])
        files = {key: (folder / name).read_bytes() for key, name in doc["files"].items()}
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise JobError(f"bridge: no readable result in {folder} ({err})") from None
    return Result(layers, selection or None, files)


# Lines the bridge prints on stdout, one event each:
#   progress FRACTION MESSAGE  |  done  |  error MESSAGE  |  cancelled


def progress_line(fraction: float, message: str) -> str:
    """The stdout line for a progress report (message on one line)."""
    return f"progress {fraction:.4f} {' '.join(message.split())}"


def parse_line(line: str) -> tuple[str, float | None, str]:
    """(event, fraction or None, message) of one bridge stdout line."""
    event, _, rest = line.rstrip("\n").partition(" ")
    if event == "progress":
        number, _, message = rest.partition(" ")
        try:
            return event, float(number), message
        except ValueError:
            return "other", None, line.rstrip("\n")
    if event in ("done", "error", "cancelled"):
        return event, None, rest
    return "other", None, line.rstrip("\n")
