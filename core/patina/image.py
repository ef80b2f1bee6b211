"""Reading, writing and converting images.

Inside Patina an image is a float32 H x W x C array in [0, 1] with C in
{1, 3, 4} (grey, RGB, RGBA), sRGB-encoded. :func:`load` and :func:`save`
move between that and PNG, JPEG, TIFF and BMP files at 8, 16 or 32 (float)
bits. Colour conversions come from scikit-image.
"""

from __future__ import annotations

import contextlib
import contextvars
import numbers
import os
import secrets
import stat
import struct
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from .errors import InputError
from .validate import CONVERSION_ERRORS, as_image, check_flag, join_alpha, split_alpha

__all__ = [
    "check_output_path",
    "check_writable_folder",
    "encode",
    "lab_to_rgb",
    "linear_to_srgb",
    "load",
    "load_as",
    "luminance",
    "recorded_writes",
    "rgb_to_lab",
    "save",
    "srgb_to_linear",
    "to_rgb",
    "write_atomic",
    "write_files",
]

# Formats by their content's first bytes (the extension is not trusted): name, magic.
_SIGNATURES = (
    ("PNG", (b"\x89PNG\r\n\x1a\n",)),
    ("JPEG", (b"\xff\xd8\xff",)),
    ("TIFF", (b"II*\x00", b"MM\x00*")),
    ("BMP", (b"BM",)),
)
# Formats load refuses, named so the message says what the file is.
_OTHER_SIGNATURES = (
    ("GIF", (b"GIF87a", b"GIF89a")),
    ("WebP", (b"RIFF",)),
    ("SVG or XML text", (b"<?xml", b"<svg")),
    ("PDF", (b"%PDF",)),
)
_WRITABLE = {".png": (8, 16), ".tif": (8, 16, 32), ".tiff": (8, 16, 32)}
# ITU-R BT.709 / sRGB luma weights.
_LUMA = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
# Decoding peaks at the decoded integers plus their float32 copy: at most 4 channels of
# 16 bits and 4 of float32.
_DECODE_BYTES_PER_PIXEL = 4 * 2 + 4 * 4
# cv2.utils.logging.LOG_LEVEL_SILENT (Debian's OpenCV has the level functions but not the names).
_OPENCV_SILENT = 0

PathLike = str | os.PathLike


def _existing_file(path: PathLike, name: str) -> Path:
    try:
        p = Path(path)
    except TypeError:
        raise InputError(name, "a file path", path) from None
    if p.is_dir():
        raise InputError(name, "an image file", str(path), "it is a directory")
    if not p.is_file():
        raise InputError(name, "an existing image file", str(path), "not found")
    return p


def _sniff(head: bytes) -> str | None:
    """The format of a file from its first bytes: one load reads, another one, or None."""
    for fmt, magics in _SIGNATURES + _OTHER_SIGNATURES:
        if head.startswith(magics):
            return fmt
    return None


def _from_cv2(array: np.ndarray) -> np.ndarray:
    """OpenCV's BGR(A) integer or float array -> RGB(A) float32 in [0, 1]."""
    if array.ndim == 2:
        array = array[:, :, None]
    if array.shape[2] == 3:
        array = array[:, :, ::-1]
    elif array.shape[2] == 4:
        array = array[:, :, [2, 1, 0, 3]]
    out = array.astype(np.float32)  # one float copy, scaled in place (no second temporary)
    if array.dtype == np.uint8:
        out /= np.float32(255.0)
    elif array.dtype == np.uint16:
        out /= np.float32(65535.0)
    else:
        np.nan_to_num(out, copy=False)
        np.clip(out, 0.0, 1.0, out=out)
    return out


def _from_pillow(im) -> np.ndarray:
    """A Pillow image -> float32 H x W x C, keeping grey, colour and alpha apart."""
    from PIL import ImageOps

    im = ImageOps.exif_transpose(im)
    if im.mode == "P":
        im = im.convert("RGBA" if "transparency" in im.info else "RGB")
    elif im.mode == "PA":
        im = im.convert("RGBA")
    elif im.mode in ("1", "L"):
        im = im.convert("L")
    elif im.mode == "LA":
        im = im.convert("RGBA")
    elif im.mode in ("I;16", "I;16B", "I;16L", "I"):
        data = np.asarray(im, dtype=np.float32)
        return (np.clip(data, 0, 65535) / 65535.0).astype(np.float32)[:, :, None]
    elif im.mode == "F":
        return np.clip(np.asarray(im, dtype=np.float32), 0, 1)[:, :, None]
    elif im.mode not in ("RGB", "RGBA"):
        im = im.convert("RGB")
    data = np.asarray(im, dtype=np.uint8)
    if data.ndim == 2:
        data = data[:, :, None]
    return (data.astype(np.float32) / 255.0).astype(np.float32)


def load(path: PathLike) -> np.ndarray:
    """Read an image file into a float32 H x W x C array in [0, 1].

    Parameters
    ----------
    path : str or path-like
        A PNG (8/16-bit, grey, grey+alpha, RGB, RGBA, palette), JPEG (its EXIF
        orientation applied), TIFF (8/16-bit or float) or BMP file. The format
        is read from the file's content, whatever its name ends in.

    Returns
    -------
    (H, W, C) ndarray of float32
        C is 1 (grey), 3 (RGB) or 4 (RGBA; grey+alpha and palettes with
        transparency become RGBA).

    Raises
    ------
    InputError
        The file is missing, a folder, of another format (GIF, WebP, ...), larger
        than :data:`patina.validate.MAX_PIXELS` (checked from its header, before decoding), or
        cannot be decoded.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from patina import image
    >>> d = tempfile.mkdtemp()
    >>> image.save(os.path.join(d, "a.png"), np.full((2, 3, 3), 0.5, np.float32), bits=16)
    >>> image.load(os.path.join(d, "a.png")).shape
    (2, 3, 3)
    """
    return load_as(path, "path")


def _tiff_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from a TIFF's first image directory (tags 256 and 257), or None."""
    order = "<" if data[:2] == b"II" else ">"
    try:
        (offset,) = struct.unpack_from(order + "I", data, 4)
        (count,) = struct.unpack_from(order + "H", data, offset)
        size = {}
        for k in range(count):
            tag, kind, _, value = struct.unpack_from(order + "HHI4s", data, offset + 2 + 12 * k)
            if tag in (256, 257):
                size[tag] = struct.unpack_from(order + ("H" if kind == 3 else "I"), value)[0]
    except struct.error:
        return None
    return (size[256], size[257]) if len(size) == 2 else None


def _pillow_open(p: Path, fmt: str, name: str):
    """The file opened by Pillow: header read, no pixel decoded yet."""
    from PIL import Image, UnidentifiedImageError

    # Our own limit (checked before) replaces Pillow's, which warns at 89 and fails at
    # 179 megapixels; the guard is restored at once, so other users of Pillow keep theirs.
    previous = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = None
    try:
        return Image.open(p, formats=[fmt])
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as err:
        raise InputError(name, f"a readable {fmt} file", str(p), str(err)) from None
    finally:
        Image.MAX_IMAGE_PIXELS = previous


def load_as(path: PathLike, name: str) -> np.ndarray:
    """:func:`load`, with errors naming the argument ``name`` (for callers' own arguments)."""
    from . import validate

    p = _existing_file(path, name)
    try:
        data = np.fromfile(p, dtype=np.uint8)
    except OSError as err:
        raise InputError(name, "a readable image file", str(path), err.strerror) from None
    raw = data.tobytes()
    fmt = _sniff(raw[:16])
    if fmt is None:
        raise InputError(name, "a readable image file (PNG, JPEG, TIFF or BMP)", str(path),
                         "its content is none of these")
    if fmt not in {f for f, _ in _SIGNATURES}:
        raise InputError(name, "a PNG, JPEG, TIFF or BMP image", str(path),
                         f"its content is {fmt}, whatever its name says")
    if fmt in ("PNG", "TIFF"):
        # The size from the header, before OpenCV decodes anything (its own limit is 1 Gpx).
        if fmt == "PNG":
            ok = len(raw) >= 26 and raw[12:16] == b"IHDR"
            size = struct.unpack(">II", raw[16:24]) if ok else None
        else:
            size = _tiff_size(raw)
        if size is None:
            raise InputError(name, f"a readable {fmt} file", str(path), "no image size in it")
        validate.check_pixels(size[1], size[0], name, "refused before decoding")
        validate.check_working_set((size[1], size[0]), _DECODE_BYTES_PER_PIXEL, name)
        # OpenCV keeps 16-bit colour and float TIFF, which Pillow cannot; palette PNGs
        # (IHDR colour type 3) go through Pillow, which keeps their transparency exactly.
        if not (fmt == "PNG" and raw[25] == 3):
            import cv2

            # OpenCV logs its own warning line for a damaged file (a truncated PNG) before
            # returning None; Pillow below then gives the one message of Patina's. PyPI's
            # builds keep the log level in cv2.utils.logging, Debian's at the top level.
            logging = getattr(getattr(cv2, "utils", None), "logging", cv2)
            level = logging.getLogLevel()
            logging.setLogLevel(_OPENCV_SILENT)
            try:
                decoded = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
            finally:
                logging.setLogLevel(level)
            if decoded is not None:
                return _from_cv2(decoded)
    from PIL import UnidentifiedImageError

    with _pillow_open(p, fmt, name) as im:
        validate.check_pixels(im.height, im.width, name, "refused before decoding")
        validate.check_working_set((im.height, im.width), _DECODE_BYTES_PER_PIXEL, name)
        try:
            im.load()
            return _from_pillow(im)
        except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as err:
            raise InputError(name, f"a readable {fmt} file", str(path), str(err)) from None


def _check_output(path: PathLike, inputs: Iterable[PathLike], overwrite_input: bool,
                  name: str = "path") -> Path:
    try:
        p = Path(path)
    except TypeError:
        raise InputError(name, "a file path", path) from None
    try:
        sources = [os.path.realpath(source) for source in inputs]
    except TypeError:
        raise InputError("inputs", "file paths", inputs) from None
    if not check_flag(overwrite_input, "overwrite_input"):
        target = os.path.realpath(p)
        for source in sources:
            if source == target:
                raise InputError(name, "an output file that is not one of the inputs", str(path),
                                 "refusing to overwrite an input")
    if p.is_dir():
        raise InputError(name, "a file to write, not a folder", str(path))
    folder = p.parent
    if not folder.is_dir():
        raise InputError(name, "a file in an existing folder", str(path),
                         f"{folder} is not a folder" if folder.exists() else f"no folder {folder}")
    check_writable_folder(folder, name, str(path))
    return p


def check_writable_folder(folder: PathLike, name: str, shown: str | None = None) -> None:
    """Check that a file can be created in ``folder`` by creating (and removing) one.

    This catches read-only file systems and missing permissions alike, as root too.
    """
    staged: list[tuple[str, Path, str]] = []
    try:
        os.close(_staged_file(Path(folder) / "patina-probe", name, staged))
    except OSError as err:
        raise InputError(name, "a file in a writable folder", shown or str(folder),
                         f"cannot create files in {folder}: {err.strerror}") from None
    finally:  # the probe is gone, also after an interrupt
        for probe, _, _ in staged:
            with contextlib.suppress(OSError):
                os.unlink(probe)


def check_output_path(
    path: PathLike, *, inputs: Iterable[PathLike] = (), overwrite_input: bool = False,
    suffixes: Iterable[str] = (".png", ".tif", ".tiff"), name: str = "path",
) -> Path:
    """Check before any work that ``path`` can be written and is none of ``inputs``.

    The folder must exist and accept a new file, ``path`` must not be a folder
    or one of ``inputs`` (unless ``overwrite_input``), and must end in one of
    ``suffixes``. Errors name ``name`` (a CLI caller passes its option).
    """
    p = _check_output(path, inputs, overwrite_input, name)
    allowed = tuple(suffixes)
    if p.suffix.lower() not in allowed:
        raise InputError(name, "a file ending in " + ", ".join(allowed), str(path))
    return p


def _file_mode(path: Path) -> int:
    """The mode a new file gets from ``open()`` under the umask; an existing file keeps its own."""
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except OSError:
        pass
    umask = None
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    umask = int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    if umask is None:  # not Linux: read it by setting it (and putting it back at once)
        umask = os.umask(0o022)
        os.umask(umask)
    return 0o666 & ~umask


# The list write_files adds each written path to, in a recorded_writes() context.
_WRITTEN: contextvars.ContextVar[list[Path] | None] = contextvars.ContextVar(
    "patina_written", default=None)


@contextlib.contextmanager
def recorded_writes() -> Iterator[list[Path]]:
    """Collect the paths that :func:`write_files` writes inside the ``with`` block.

    ``patina batch`` uses it to learn the files each job wrote (every output of
    every command goes through :func:`write_files`).
    """
    written: list[Path] = []
    token = _WRITTEN.set(written)
    try:
        yield written
    finally:
        _WRITTEN.reset(token)


def _staged_file(path: Path, label: str, staged: list[tuple[str, Path, str]]) -> int:
    """Create a new temporary file beside ``path``; its descriptor.

    Its name joins ``staged`` before the file exists: an interrupt (Ctrl-C in a batch
    worker) at any moment after leaves nothing behind, where ``tempfile.mkstemp`` could be
    interrupted between creating the file and returning its name.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    while True:
        tmp = str(path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp")
        staged.append((tmp, path, label))
        try:
            return os.open(tmp, flags, 0o600)
        except FileExistsError:  # another writer's: not ours to remove
            staged.pop()


def write_files(items: Iterable[tuple[PathLike, bytes]], names: Iterable[str] | None = None
                ) -> None:
    """Write several files all or nothing: each to a temporary file in its folder, then rename.

    Missing folders are created, and removed again when a write fails. A failure
    (full disk, read-only folder, interrupt) leaves no temporary file and no
    output behind and raises :class:`InputError` naming the output (``names``,
    else ``"path"``) and its path, never the temporary file.
    """
    items = [(Path(path), data) for path, data in items]
    labels = list(names) if names is not None else ["path"] * len(items)
    staged: list[tuple[str, Path, str]] = []
    created: list[Path] = []
    done = False

    def failed(label: str, path: Path, err: OSError) -> InputError:
        return InputError(label, "a file that can be written", str(path),
                          f"writing failed: {err.strerror or err}")

    try:
        for (path, data), label in zip(items, labels, strict=True):
            missing = [d for d in path.parents if not d.exists()]
            try:
                for d in reversed(missing):
                    d.mkdir()
                    created.append(d)
                fd = _staged_file(path, label, staged)
                with os.fdopen(fd, "wb") as f:
                    os.fchmod(f.fileno(), _file_mode(path))
                    f.write(data)
                    f.flush()
                    os.fsync(f.fileno())
            except OSError as err:
                raise failed(label, path, err) from None
        for tmp, path, label in staged:
            try:
                os.replace(tmp, path)
            except OSError as err:
                raise failed(label, path, err) from None
        done = True
        record = _WRITTEN.get()
        if record is not None:
            record.extend(path for _, path, _ in staged)
    finally:
        if not done:
            for tmp, _, _ in staged:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
            for d in reversed(created):
                with contextlib.suppress(OSError):
                    d.rmdir()


def write_atomic(path: PathLike, data: bytes, name: str = "path") -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, then rename."""
    write_files([(path, data)], [name])


def encode(image: np.ndarray, suffix: str, *, bits: int = 8, name: str = "path") -> bytes:
    """An image in [0, 1] as the bytes of a ``.png`` or ``.tif`` file of ``bits`` per channel."""
    suffix = suffix.lower()
    if suffix not in _WRITABLE:
        raise InputError(name, "a .png, .tif or .tiff file", suffix)
    if not isinstance(bits, numbers.Integral) or isinstance(bits, bool) \
            or bits not in _WRITABLE[suffix]:
        raise InputError("bits", "one of " + ", ".join(map(str, _WRITABLE[suffix]))
                         + f" for {suffix} files", bits)
    data = as_image(image, "image")
    import cv2

    if bits == 32:
        encoded_array = data
    else:
        scale = 255.0 if bits == 8 else 65535.0
        dtype = np.uint8 if bits == 8 else np.uint16
        encoded_array = np.round(data * scale).astype(dtype)
    if encoded_array.shape[2] == 3:
        encoded_array = encoded_array[:, :, ::-1]
    elif encoded_array.shape[2] == 4:
        encoded_array = encoded_array[:, :, [2, 1, 0, 3]]
    ok, buffer = cv2.imencode(suffix, np.ascontiguousarray(encoded_array))
    if not ok:
        raise InputError("image", f"an image that can be encoded as {suffix}", image)
    return buffer.tobytes()


def save(
    path: PathLike,
    image: np.ndarray,
    *,
    bits: int = 8,
    inputs: Iterable[PathLike] = (),
    overwrite_input: bool = False,
) -> None:
    """Write a float image in [0, 1] to a PNG or TIFF file, atomically.

    Parameters
    ----------
    path : str or path-like
        Output file, ``.png`` or ``.tif``/``.tiff``. Written to a temporary
        file in the same folder and renamed, so a reader never sees half a file.
        A new file gets the permissions ``open()`` gives under the umask; an
        overwritten one keeps its mode.
    image : (H, W[, C]) array_like
        Grey, RGB or RGBA; float values in [0, 1] (or 8/16-bit integers).
    bits : {8, 16, 32}
        Bits per channel; 32 writes float32 and needs TIFF.
    inputs : iterable of path-like
        Files the calling command read; writing over one of them is refused.
    overwrite_input : bool
        Allow writing over a file listed in ``inputs``.

    Raises
    ------
    InputError
        Unknown suffix or bit depth, the output is an input, a bad image, or
        the file cannot be written (nothing is left behind).
    """
    p = _check_output(path, inputs, overwrite_input)
    write_atomic(p, encode(image, p.suffix, bits=bits))


def to_rgb(image: np.ndarray) -> np.ndarray:
    """The colour channels of an image as H x W x 3 (grey repeated, alpha dropped)."""
    img = as_image(image)
    color, _ = split_alpha(img)
    if color.shape[2] == 1:
        color = np.repeat(color, 3, axis=2)
    return color


def luminance(image: np.ndarray) -> np.ndarray:
    """Relative luminance-like luma (Rec. 709 weights on the sRGB values), H x W float32.

    Grey images are returned as they are; alpha is ignored.
    """
    img = as_image(image)
    color, _ = split_alpha(img)
    if color.shape[2] == 1:
        return color[:, :, 0].copy()
    return (color @ _LUMA).astype(np.float32)


def srgb_to_linear(image: np.ndarray) -> np.ndarray:
    """sRGB-encoded values to linear light (IEC 61966-2-1); alpha passes through."""
    img = as_image(image)
    color, alpha = split_alpha(img)
    linear = np.where(color <= 0.04045, color / 12.92, ((color + 0.055) / 1.055) ** 2.4)
    return join_alpha(linear.astype(np.float32), alpha)


def linear_to_srgb(image: np.ndarray) -> np.ndarray:
    """Linear light to sRGB encoding (IEC 61966-2-1); alpha passes through."""
    img = as_image(image)
    color, alpha = split_alpha(img)
    srgb = np.where(color <= 0.0031308, color * 12.92, 1.055 * np.power(color, 1 / 2.4) - 0.055)
    return join_alpha(np.clip(srgb, 0, 1).astype(np.float32), alpha)


def rgb_to_lab(image: np.ndarray) -> np.ndarray:
    """sRGB image (H x W x 3, or grey) to CIE L*a*b* (D65), float32, via scikit-image.

    L is in [0, 100], a and b roughly in [-128, 127]. Alpha is dropped.
    """
    from skimage.color import rgb2lab

    return rgb2lab(to_rgb(image)).astype(np.float32)


def lab_to_rgb(lab: np.ndarray) -> np.ndarray:
    """CIE L*a*b* (D65) to sRGB in [0, 1], float32, via scikit-image (out-of-gamut clipped)."""
    from skimage.color import lab2rgb

    try:
        array = np.asarray(lab, dtype=np.float64)
    except CONVERSION_ERRORS:
        raise InputError("lab", "a finite H x W x 3 L*a*b* array", lab) from None
    if array.ndim != 3 or array.shape[2] != 3 or not np.all(np.isfinite(array)):
        raise InputError("lab", "a finite H x W x 3 L*a*b* array", lab)
    return np.clip(lab2rgb(array), 0, 1).astype(np.float32)
