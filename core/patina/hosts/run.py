"""Running a job in this Python: rasters to arrays, the method, arrays to rasters.

:func:`run_job` does what is common to every job: it checks the parameters,
turns each input into what the runner takes (through its role's ``convert``),
finds the job's session, calls the runner registered with
:func:`patina.hosts.jobs.register`, maps the core's errors onto the job errors
and turns the runner's outputs into a :class:`Result`.

A runner is ``runner(inputs, params, session, progress) -> {output key: value}``:

- ``inputs``: input key -> value (an H x W x C float32 array for ``image``,
  ``scribbles`` and ``mask_layer`` is H x W; ``region`` an H x W mask; ``paths``
  a dict role -> list of (N, 2) arrays; ``point_pair`` a (2, 2) array;
  ``layers_by_prefix`` a list of :class:`~patina.hosts.roles.PlacedLayer`;
  ``file`` a dict of arrays); None for a missing optional input.
- ``params``: checked values by name.
- ``session``: a dict kept between runs of this job on the same document (the
  host's ``document`` key) in this process, for state worth keeping (a fitted
  model); a fresh dict when the host gives no document. Check that what it
  holds still fits the inputs (:func:`fingerprint`).
- ``progress``: ``progress(fraction, message)``, may raise :class:`patina.Cancelled`.
- the return value: a layer output is an H x W x C array aligned with the image,
  the selection an H x W mask (or None), a file a dict of arrays (or None: the
  file is not written).
"""

from __future__ import annotations

import hashlib
import sys
import threading
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from ..errors import Cancelled, PatinaError
from ..progress import Progress
from ..validate import join_alpha, split_alpha
from .files import pack_file, unpack_file
from .jobs import RUNNERS, Job, get_job
from .protocol import JobCancelled, JobError, Raster, Request, Result
from .roles import ROLES, check_params

__all__ = ["MAX_SESSIONS", "clear_sessions", "composite", "fingerprint", "from_array", "pack_file",
           "run_job", "session", "svg_strokes", "to_array", "unpack_file", "warm",
           "warm_in_background", "within_region"]

_DTYPES = {"<f4": np.float32, "<f8": np.float64, "|u1": np.uint8, "<u2": np.uint16}
#: Sessions kept at once (least recently used dropped first): each may hold a model.
MAX_SESSIONS = 4
_SESSIONS: OrderedDict[tuple[str, str], dict] = OrderedDict()


def warm() -> None:
    """Load what a first job would otherwise wait for: the methods' packages (torch with
    edit propagation, 2-3 s on two cores) and the learned encoder's weights when installed.

    A session process (:mod:`patina.hosts.server`) calls it in a thread as soon as it
    listens, and the plug-ins start their session process as their dialog opens, so that
    the user's first run finds the methods loaded.
    """
    import importlib

    from ..specs import SPECS

    for method in SPECS:  # each method's spec module is named after its package
        importlib.import_module(f"patina.{method}")
    from ..propagation import mobile_sam

    if mobile_sam.available():
        mobile_sam.load("cpu")


def warm_in_background() -> threading.Thread:
    """:func:`warm` in a daemon thread, started; returns it. A failure prints one line on
    stderr (the first job's import then fails again, with the job's message)."""
    def load() -> None:
        try:
            warm()
        except Exception as err:
            print(f"patina: loading the methods failed: {type(err).__name__}: {err}",
                  file=sys.stderr, flush=True)

    thread = threading.Thread(target=load, name="patina-warm-up", daemon=True)
    thread.start()
    return thread


def to_array(raster: Raster) -> np.ndarray:
    """A raster as a new float32 H x W x C array in [0, 1] (integers scaled, floats clipped)."""
    values = np.frombuffer(raster.data, dtype=_DTYPES[raster.dtype]).reshape(raster.shape)
    if values.dtype.kind == "u":
        return values.astype(np.float32) / np.float32(np.iinfo(values.dtype).max)
    # Hosts store floats beyond [0, 1] (GIMP's float precisions); the core takes [0, 1].
    return np.clip(values, 0.0, 1.0).astype(np.float32)


def from_array(array: np.ndarray, dtype: str = "<f4", alpha: bool = False) -> Raster:
    """A float H x W [x C] array in [0, 1] as a raster of ``dtype`` (integers: rounded to the
    nearest level), with an opaque alpha channel added to RGB when ``alpha``."""
    values = np.asarray(array)
    if values.ndim == 2:
        values = values[:, :, None]
    if alpha and values.shape[2] == 3:
        values = np.concatenate([values, np.ones_like(values[:, :, :1])], axis=2)
    if np.dtype(dtype).kind == "u":
        values = np.rint(np.clip(values, 0.0, 1.0) * np.iinfo(np.dtype(dtype)).max)
    values = np.ascontiguousarray(values, dtype=dtype)
    return Raster(values.tobytes(), *values.shape, dtype=dtype)


def fingerprint(*arrays: np.ndarray) -> str:
    """A digest of arrays' shapes, types and values: whether a session's inputs changed."""
    digest = hashlib.blake2b(digest_size=16)
    for array in arrays:
        array = np.ascontiguousarray(array)
        digest.update(f"{array.shape}{array.dtype}".encode())
        digest.update(array.data)
    return digest.hexdigest()


def session(document: str, job: str) -> dict:
    """The state kept for ``job`` on ``document`` in this process (made when new)."""
    key = (document, job)
    state = _SESSIONS.pop(key, None)
    _SESSIONS[key] = {} if state is None else state
    while len(_SESSIONS) > MAX_SESSIONS:
        _SESSIONS.popitem(last=False)
    return _SESSIONS[key]


def clear_sessions(document: str | None = None) -> None:
    """Forget the sessions of ``document`` (all of them when None)."""
    for key in [k for k in _SESSIONS if document is None or k[0] == document]:
        del _SESSIONS[key]


def within_region(layer: np.ndarray, image: np.ndarray, region: np.ndarray | None) -> np.ndarray:
    """``layer`` inside the selection ``region`` (H x W), the source ``image`` outside it.

    The alpha is the layer's; None: the layer as it is.
    """
    if region is None:
        return layer
    color, alpha = split_alpha(layer)
    source = split_alpha(image)[0]
    if source.shape[2] != color.shape[2]:
        source = np.repeat(source[:, :, :1], color.shape[2], axis=2)
    weight = region[:, :, None]
    mixed = (1 - weight) * source + weight * color  # exact at 0 and 1
    return join_alpha(mixed.astype(np.float32), alpha)


def _result(job: Job, outputs: Mapping[str, object], shape: tuple[int, int],
            request: Request) -> Result:
    result = Result()
    for output in job.outputs:
        value = outputs.get(output.key)
        if output.kind == "file":
            if value is not None:
                result.files[output.name] = pack_file(value)
            continue
        if value is None:
            if output.kind == "layer":
                raise RuntimeError(f"job {job.name}: the runner gave no layer {output.name!r}")
            continue
        if np.shape(value)[:2] != shape:
            raise RuntimeError(f"job {job.name}: output {output.key!r} of shape "
                               f"{np.shape(value)} is not aligned with the {shape} image")
        if output.kind == "layer":
            result.layers.append((output.name, from_array(value, request.layer_dtype,
                                                          request.layer_alpha)))
        else:
            result.selection = from_array(value)
    return result


def run_job(request: Request, progress: Progress = None) -> Result:
    """Run a collected job with the core in this Python.

    Parameters
    ----------
    request : Request
        From :func:`patina.hosts.collect` (or read by the bridge).
    progress : callable, optional
        ``progress(fraction, message)``; may raise :class:`patina.Cancelled` (or
        :class:`JobCancelled`, which is one).

    Returns
    -------
    Result
        The job's layers (float32, aligned with the image), selection and files.

    Raises
    ------
    JobError
        The inputs or parameters are wrong (any :class:`patina.PatinaError` of the
        core but ``Cancelled``, reworded with the job's label).
    JobCancelled
        ``progress`` raised :class:`patina.Cancelled`.
    """
    try:
        job = get_job(request.job)
    except KeyError as err:
        raise JobError(str(err.args[0])) from None
    if request.preview:
        return _preview(job, request, progress)
    params = check_params(job, request.params)
    arrays = {key: to_array(r) for key, r in request.rasters.items()}
    if "image" not in arrays:
        raise JobError(f"{job.label}: no image layer was given")
    inputs = {item.key: ROLES[item.role].convert(item, request, arrays) for item in job.inputs}
    state = session(request.document, job.name) if request.document else {}
    try:
        outputs = RUNNERS[job.name](inputs, params, state, progress)
    except BaseException as err:
        state.clear()  # a run stopped half-way may leave a half-updated model behind
        if isinstance(err, (JobError, JobCancelled)):
            raise
        if isinstance(err, Cancelled):
            raise JobCancelled(f"{job.label} was cancelled") from None
        if isinstance(err, PatinaError):
            raise JobError(f"{job.label}: {err}") from None
        raise
    return _result(job, outputs, arrays["image"].shape[:2], request)


def _reduced(request: Request, scale: float) -> Request:
    """``request`` with its image and paths scaled by ``scale`` (a reduced preview's)."""
    import cv2

    image = to_array(request.rasters["image"])
    size = (max(1, round(image.shape[1] * scale)), max(1, round(image.shape[0] * scale)))
    small = cv2.resize(image, size, interpolation=cv2.INTER_AREA).reshape(
        size[1], size[0], image.shape[2])
    # Pixel centres: x + 0.5 scales to x' + 0.5.
    paths = {role: [[[(x + 0.5) * scale - 0.5, (y + 0.5) * scale - 0.5] for x, y in line]
                    for line in lines] for role, lines in request.paths.items()}
    return replace(request, rasters={**request.rasters, "image": from_array(small)},
                   paths=paths, document=request.document and f"{request.document}:preview",
                   preview=0, layer_dtype="<f4", layer_alpha=False)


def composite(job: Job, image: np.ndarray, layers: list[tuple[str, np.ndarray]]) -> np.ndarray:
    """The job's ``layers`` (bottom first) over ``image`` with their outputs' blend modes and
    opacities, on the sRGB-encoded values (every job's layers composite there): RGB float32,
    what a host's flattened image shows."""
    base = split_alpha(image)[0]
    out = (np.repeat(base, 3, axis=2) if base.shape[2] == 1 else base[:, :, :3]).copy()
    for name, layer in layers:
        output = job.output(name)
        color, alpha = split_alpha(layer)
        color = np.repeat(color, 3, axis=2) if color.shape[2] == 1 else color[:, :, :3]
        a = output.opacity * (np.ones(color.shape[:2], np.float32) if alpha is None
                              else alpha[:, :, 0])[:, :, None]
        top = out * color if output.blend == "multiply" else color
        out = (1 - a) * out + a * top
    return out.astype(np.float32)


def _preview(job: Job, request: Request, progress: Progress) -> Result:
    """The preview of ``request`` (:attr:`Request.preview`): one 8-bit RGB layer."""
    import cv2

    if not job.preview:
        raise JobError(f"{job.label} has no preview (it takes seconds whatever changed)")
    shape = request.rasters["image"].shape if "image" in request.rasters else None
    if shape is None:
        raise JobError(f"{job.label}: no image layer was given")
    scale = min(1.0, request.preview / max(shape[:2]))
    run = _reduced(request, scale) if job.preview == "reduced" and scale < 1 else replace(
        request, preview=0, layer_dtype="<f4", layer_alpha=False)
    result = run_job(run, progress)
    image = to_array(run.rasters["image"])
    shown = composite(job, image, [(n, to_array(r)) for n, r in result.layers])
    size = (max(1, round(shape[1] * scale)), max(1, round(shape[0] * scale)))
    if shown.shape[:2] != size[::-1]:
        shown = cv2.resize(shown, size, interpolation=cv2.INTER_AREA)
    return Result(layers=[("preview", from_array(shown, "|u1"))])


def svg_strokes(svgs: list[str]) -> list[list[tuple[list, list, bool]]]:
    """The strokes of each SVG text as (polyline, anchors, closed), in its user units.

    Polylines follow the curves within 0.25 units (:func:`patina.inputs.read_paths`);
    anchors are the ends of the segments, the points the user placed. A closed
    stroke's polyline ends with its first point, its anchors do not repeat it.

    Raises
    ------
    JobError
        An SVG text the reader refuses (its message).
    """
    from ..errors import InputError
    from ..inputs import read_paths

    result = []
    for svg in svgs:
        try:
            lines = [line for group in read_paths(svg).values() for line in group]
            corners = [line for group in read_paths(svg, tolerance=1e12).values()
                       for line in group]
        except InputError as err:
            raise JobError(f"a vector shape Patina cannot read: {err}") from None
        strokes = []
        for line, anchors in zip(lines, corners, strict=True):
            closed = len(line) > 2 and bool((line[0] == line[-1]).all())
            strokes.append((line.tolist(), (anchors[:-1] if closed else anchors).tolist(),
                            closed))
        result.append(strokes)
    return result
