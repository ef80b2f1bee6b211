"""Input checks shared by every public function.

Each helper raises :class:`patina.InputError` naming the argument, what was
expected and what was given, and never modifies the caller's array: the
array helpers return a new float32 array.
"""

from __future__ import annotations

import dataclasses
import numbers
import os
from collections.abc import Iterable
from typing import TypeVar

import numpy as np

from .errors import InputError

#: What converting a caller's value to a number or an array may raise (``float("x")``,
#: ragged lists, ``float(10**400)``): catch these and raise :class:`InputError` instead.
CONVERSION_ERRORS = (TypeError, ValueError, OverflowError)
_Options = TypeVar("_Options")
_DEFAULT_MAX_PIXELS = 200_000_000


def _max_pixels_from_environment() -> int | None:
    """PATINA_MAX_PIXELS, or the default; None (refuse every image) if it is not a number."""
    text = os.environ.get("PATINA_MAX_PIXELS")
    if text is None or not text.strip():
        return _DEFAULT_MAX_PIXELS
    try:
        value = int(float(text))
    except (ValueError, OverflowError):
        return None
    return value if value > 0 else None


#: Largest image, in pixels, that :func:`patina.image.load` decodes and the methods accept
#: (checked from the file's header, before decoding). ``PATINA_MAX_PIXELS`` sets it at import.
MAX_PIXELS: int | None = _max_pixels_from_environment()

__all__ = [
    "CONVERSION_ERRORS",
    "MAX_PIXELS",
    "as_image",
    "as_mask",
    "available_memory",
    "check_choice",
    "check_fields",
    "check_flag",
    "check_number",
    "check_options",
    "check_parameters",
    "check_pixels",
    "check_seed",
    "check_working_set",
    "join_alpha",
    "parse_color",
    "split_alpha",
]


def check_pixels(height: int, width: int, name: str = "image", detail: str = "") -> None:
    """Refuse an image larger than :data:`MAX_PIXELS` pixels, before any work.

    The limit (default 200 megapixels) is set by the environment variable
    ``PATINA_MAX_PIXELS`` at import, or by assigning ``patina.validate.MAX_PIXELS``.
    """
    limit = MAX_PIXELS
    if limit is None:
        raise InputError("PATINA_MAX_PIXELS", "a positive whole number of pixels",
                         os.environ.get("PATINA_MAX_PIXELS"))
    pixels = int(height) * int(width)
    if pixels > limit:
        raise InputError(name, f"an image of at most {limit:,} pixels (PATINA_MAX_PIXELS)",
                         f"{width} x {height} = {pixels:,} pixels", detail)


def available_memory() -> int | None:
    """Bytes of memory this process can still use without swapping (None if unknown).

    Linux's ``MemAvailable``, capped by a cgroup memory limit when one is set.
    """
    values = []
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    values.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    for limit_file, usage_file in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                                   ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                    "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            with open(limit_file, encoding="ascii") as f:
                limit = f.read().strip()
            with open(usage_file, encoding="ascii") as f:
                usage = int(f.read().strip())
            if limit.isdigit() and int(limit) < 1 << 60:
                values.append(max(0, int(limit) - usage))
            break
        except (OSError, ValueError):
            continue
    return min(values) if values else None


def check_working_set(shape: tuple[int, ...], bytes_per_pixel: float, name: str = "image",
                      *, fixed: float = 0.0) -> None:
    """Refuse up front work whose memory would not fit, instead of a MemoryError later.

    Parameters
    ----------
    shape : tuple
        The image's shape; its first two entries are H and W.
    bytes_per_pixel : float
        The method's peak memory per pixel (measured; see each method).
    name : str
        The argument to name in the error.
    fixed : float
        Bytes needed whatever the size (models, tables).
    """
    height, width = int(shape[0]), int(shape[1])
    check_pixels(height, width, name)
    needed = height * width * float(bytes_per_pixel) + fixed
    available = available_memory()
    if available is not None and needed > available:
        raise InputError(name, "an image whose working set fits in memory",
                         f"{width} x {height} pixels",
                         f"needs about {needed / 2**30:.1f} GiB, {available / 2**30:.1f} GiB "
                         "available; downscale or crop it")


def _as_float_array(value: object, name: str, working_set: float | None = None) -> np.ndarray:
    """Convert ``value`` to a new float32 array, scaling integer images to [0, 1]."""
    if isinstance(value, np.ndarray):
        array = value
    else:
        try:
            array = np.asarray(value)
        except CONVERSION_ERRORS as err:
            raise InputError(name, "an array", value, str(err)) from None
    if array.ndim >= 2:
        check_pixels(array.shape[0], array.shape[1], name)
        if working_set is not None:
            check_working_set(array.shape, working_set, name)
    if array.dtype == bool:
        return array.astype(np.float32)
    if np.issubdtype(array.dtype, np.integer):
        info = np.iinfo(array.dtype)
        if array.size and (array.min() < 0):
            raise InputError(name, "non-negative integer pixel values", array)
        scale = 255.0 if info.max <= 255 else 65535.0 if info.max <= 65535 else None
        if scale is None or (array.size and array.max() > scale):
            raise InputError(name, "8- or 16-bit integer pixel values", array)
        return (array.astype(np.float32) / np.float32(scale)).astype(np.float32)
    if np.issubdtype(array.dtype, np.floating):
        with np.errstate(over="ignore", invalid="ignore"):  # 1e308 -> inf, refused below
            out = np.array(array, dtype=np.float32, copy=True)
        if not np.all(np.isfinite(out)):
            raise InputError(name, "finite values", array, "it contains NaN or infinity")
        return out
    raise InputError(name, "a numeric array", array)


def as_image(
    image: object,
    name: str = "image",
    *,
    channels: Iterable[int] = (1, 3, 4),
    min_size: int = 1,
    working_set: float | None = None,
) -> np.ndarray:
    """Return ``image`` as a new float32 H x W x C array in [0, 1].

    Parameters
    ----------
    image : array_like, shape (H, W) or (H, W, C)
        Integer images are scaled from 8 or 16 bits; float images must be
        finite and in [0, 1] (values within 1e-4 outside are clipped).
    name : str
        The argument's name, for error messages.
    channels : iterable of int
        Accepted channel counts.
    min_size : int
        Smallest accepted height and width.
    working_set : float, optional
        The caller's peak memory in bytes per pixel, checked with
        :func:`check_working_set` before anything is converted.

    Returns
    -------
    (H, W, C) ndarray of float32
        A copy; a 2-D input gets a channel axis of length 1.

    Raises
    ------
    InputError
        Wrong dimensionality or channel count, too small, NaN or infinity,
        values outside [0, 1], more than :data:`MAX_PIXELS` pixels, or a
        working set that does not fit in memory.
    """
    try:
        allowed = tuple(int(check_number(c, "channels", 1, integer=True)) for c in channels)
    except TypeError:
        raise InputError("channels", "channel counts such as (1, 3, 4)", channels) from None
    min_size = int(check_number(min_size, "min_size", 1, integer=True))
    array = _as_float_array(image, name, working_set)
    if array.ndim == 2:
        array = array[:, :, None]
    if array.ndim != 3 or array.shape[2] not in allowed:
        expected = "an H x W or H x W x C image with C in " + "/".join(map(str, allowed))
        raise InputError(name, expected, image)
    if array.shape[0] < min_size or array.shape[1] < min_size:
        raise InputError(name, f"an image of at least {min_size} x {min_size} pixels", image)
    if array.size and (array.min() < -1e-4 or array.max() > 1 + 1e-4):
        raise InputError(name, "values in [0, 1]", image,
                         f"range is [{array.min():.4g}, {array.max():.4g}]")
    np.clip(array, 0.0, 1.0, out=array)
    return array


def as_mask(
    mask: object, name: str = "mask", *, shape: tuple[int, int] | None = None
) -> np.ndarray:
    """Return ``mask`` as a new float32 H x W array in [0, 1].

    A 3-D mask with one channel is squeezed. ``shape`` (H, W) must match when given.
    """
    if shape is not None:
        try:
            shape = tuple(int(check_number(n, "shape", 0, integer=True)) for n in shape[:2])
        except (TypeError, IndexError, KeyError):
            raise InputError("shape", "(H, W)", shape) from None
        if len(shape) != 2:
            raise InputError("shape", "(H, W)", shape)
    array = _as_float_array(mask, name)
    if array.ndim == 3 and array.shape[2] == 1:
        array = array[:, :, 0]
    if array.ndim != 2:
        raise InputError(name, "an H x W mask", mask)
    if shape is not None and array.shape != tuple(shape[:2]):
        raise InputError(name, f"a mask of the image's size {shape[0]} x {shape[1]}", mask,
                         f"it is {array.shape[0]} x {array.shape[1]}")
    if array.size and (array.min() < -1e-4 or array.max() > 1 + 1e-4):
        raise InputError(name, "values in [0, 1]", mask)
    np.clip(array, 0.0, 1.0, out=array)
    return array


def split_alpha(image: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Split an H x W x C image into its colour channels and alpha (None if C is 1 or 3)."""
    if image.shape[2] in (2, 4):
        return image[:, :, :-1], image[:, :, -1:]
    return image, None


def join_alpha(color: np.ndarray, alpha: np.ndarray | None) -> np.ndarray:
    """Put back the alpha that :func:`split_alpha` took off, untouched."""
    if alpha is None:
        return color
    return np.concatenate([color, alpha.astype(color.dtype, copy=False)], axis=2)


def check_number(
    value: object,
    name: str,
    low: float | None = None,
    high: float | None = None,
    *,
    integer: bool = False,
    low_open: bool = False,
    high_open: bool = False,
) -> float | int:
    """Check that ``value`` is a finite number in [low, high] (either end open if asked).

    Returns it as ``int`` when ``integer`` is set, else as ``float``.
    """
    kind = "an integer" if integer else "a number"
    ok_type = isinstance(value, numbers.Integral if integer else numbers.Real)
    if isinstance(value, bool) or not ok_type or (not integer and not np.isfinite(float(value))):
        raise InputError(name, kind, value)
    number = int(value) if integer else float(value)
    below = low is not None and (number <= low if low_open else number < low)
    above = high is not None and (number >= high if high_open else number > high)
    if below or above:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        raise InputError(name, f"{kind} in {'(' if low_open else '['}{lo}, {hi}"
                         f"{')' if high_open else ']'}", value)
    return number


def check_parameters(spec, values: dict[str, object]) -> dict[str, object]:
    """Check each of ``values`` against its parameter of ``spec`` (a :class:`patina.specs.Spec`).

    The one check of every method's parameters: numbers in their range (ends
    open where the spec says), odd integers, flags, choices, colours (as
    :func:`parse_color`); None stays None where the spec's default is None (the
    method chooses). Returns the checked values (numbers as ``float`` or ``int``).
    An unknown name is refused, naming the parameters there are.
    """
    checked = {}
    for name, value in values.items():
        try:
            p = spec[name]
        except KeyError:
            raise InputError(name, "one of the parameters " + ", ".join(spec.names()), value,
                             "unknown keyword") from None
        if value is None and p.auto:
            checked[name] = None
        elif p.kind in ("float", "int"):
            number = check_number(value, name, p.low, p.high, integer=p.kind == "int",
                                  low_open=p.low_open, high_open=p.high_open)
            if p.odd and number % 2 == 0:
                raise InputError(name, f"an odd integer in {p.range_text()}", value)
            checked[name] = number
        elif p.kind == "bool":
            checked[name] = check_flag(value, name)
        elif p.kind == "choice":
            checked[name] = check_choice(value, name, p.values())
        else:
            checked[name] = parse_color(value, name)
    return checked


def check_fields(options: object, spec, names: Iterable[str] | None = None) -> None:
    """Check the fields ``names`` (default: all) of a frozen option dataclass against ``spec``.

    The ``__post_init__`` of every option dataclass: :func:`check_parameters`
    on its fields, the checked values (numbers as ``float`` or ``int``) written
    back.
    """
    names = [f.name for f in dataclasses.fields(options)] if names is None else list(names)
    for name, value in check_parameters(spec, {n: getattr(options, n) for n in names}).items():
        object.__setattr__(options, name, value)


def check_options(cls: type[_Options], options: object, name: str = "params",
                  fields: dict[str, object] | None = None) -> _Options:
    """The one way a method takes an option dataclass: ``options`` (an instance of
    ``cls``, or None for its defaults, the spec's) with ``fields`` replaced.

    ``fields`` maps field names to the method's keywords, None keeping the
    field of ``options``; the dataclass checks the result (its ``__post_init__``,
    :func:`check_fields`), so a bad value raises the :class:`InputError` that
    names the field either way.
    """
    if options is None:
        options = cls()
    elif not isinstance(options, cls):
        raise InputError(name, f"a {cls.__name__} or None", options)
    given = {k: v for k, v in (fields or {}).items() if v is not None}
    return dataclasses.replace(options, **given) if given else options


def check_flag(value: object, name: str) -> bool:
    """Check a yes/no option: a ``bool`` (or NumPy bool), never a string or a number."""
    if not isinstance(value, bool | np.bool_):
        raise InputError(name, "True or False", value)
    return bool(value)


def check_choice(value: object, name: str, choices: Iterable[str]) -> str:
    """Check that ``value`` is one of ``choices``."""
    options = tuple(choices)
    if not isinstance(value, str) or value not in options:
        raise InputError(name, "one of " + ", ".join(repr(c) for c in options), value)
    return str(value)


def parse_color(color: object, name: str = "color") -> np.ndarray:
    """A hex string ``#rrggbb`` / ``#rgb`` or an RGB triple in [0, 1] -> (3,) float32."""
    if isinstance(color, str):
        text = color.strip().lstrip("#")
        try:
            raw = bytes.fromhex("".join(c * 2 for c in text) if len(text) == 3 else text)
        except ValueError:
            raw = b""
        if len(raw) != 3:
            raise InputError(name, "a hex colour like '#4b3f30'", color)
        return np.frombuffer(raw, np.uint8).astype(np.float32) / 255.0
    try:
        rgb = np.asarray(color, dtype=np.float64)
    except CONVERSION_ERRORS:
        rgb = None
    if rgb is None or rgb.shape != (3,) or not np.all(np.isfinite(rgb)) \
            or rgb.min() < 0 or rgb.max() > 1:
        raise InputError(name, "a hex string or an RGB triple in [0, 1]", color)
    return rgb.astype(np.float32)


def check_seed(seed: object, name: str = "seed") -> int:
    """Check a ``seed`` argument and return the integer seed to use.

    A non-negative integer is returned as it is. ``None`` draws fresh entropy
    from the operating system, as ``numpy.random.default_rng(None)`` does, and
    returns the drawn integer, so that the caller can record it and the run can
    be repeated (docs/api.md, "Seeds").
    """
    if seed is None:
        # 63 bits, the range an explicit seed may take.
        return int(np.random.SeedSequence().generate_state(1, np.uint64)[0] >> np.uint64(1))
    return int(check_number(seed, name, 0, 2**63 - 1, integer=True))
