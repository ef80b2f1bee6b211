"""GEGL: rectangles, colours and buffers over a mock drawable's stored pixels."""

import enum
import os
import struct
from dataclasses import dataclass

import numpy as np

from . import Babl, GLib

#: GEGL_PATH (the operation modules' folders) at each init, as GEGL reads it there.
MODULE_PATHS: list[str | None] = []


def init(argv) -> None:
    MODULE_PATHS.append(os.environ.get("GEGL_PATH"))


class AbyssPolicy(enum.Enum):
    NONE = 0


@dataclass(frozen=True)
class Rectangle:
    x: int
    y: int
    width: int
    height: int

    @classmethod
    def new(cls, x: int, y: int, width: int, height: int) -> "Rectangle":
        return cls(int(x), int(y), int(width), int(height))


class Color:
    """A colour kept as sRGB-encoded RGBA doubles."""

    def __init__(self, rgba=(0.0, 0.0, 0.0, 1.0)):
        self._rgba = tuple(float(c) for c in rgba)

    @classmethod
    def new(cls, name: str) -> "Color":
        if name != "black":
            raise ValueError(f"the mock knows only black, not {name!r}")
        return cls()

    def set_bytes(self, format: Babl.Format, data: GLib.Bytes) -> None:
        values = struct.unpack(f"={format.components}d", data.get_data())
        self._rgba = (*values[:3], values[3] if format.components == 4 else 1.0)

    def get_bytes(self, format: Babl.Format) -> GLib.Bytes:
        return GLib.Bytes.new(struct.pack(f"={format.components}d",
                                          *self._rgba[:format.components]))

    def duplicate(self) -> "Color":
        return Color(self._rgba)


# The sRGB transfer curve (IEC 61966-2-1), for linear precisions.
def to_linear(v: np.ndarray) -> np.ndarray:
    return np.where(v <= 0.04045, v / 12.92, ((np.maximum(v, 0) + 0.055) / 1.055) ** 2.4)


def to_nonlinear(v: np.ndarray) -> np.ndarray:
    return np.where(v <= 0.0031308, v * 12.92, 1.055 * np.maximum(v, 0) ** (1 / 2.4) - 0.055)


class Buffer:
    """A drawable's pixels through a format: reading converts from, writing to, its storage.

    ``owner`` has ``_data`` (H x W x C float64, the stored values: quantised to the
    precision, linear for linear precisions except in masks), ``_linear`` (whether colour
    is stored linear) and ``_store(array)`` (quantise like the precision).
    """

    def __init__(self, owner, data: np.ndarray | None = None):
        self.owner = owner
        self._shadow = data  # a shadow buffer's own pixels, else the owner's

    @property
    def _pixels(self) -> np.ndarray:
        return self.owner._data if self._shadow is None else self._shadow

    def get(self, rect: Rectangle, scale: float, format, abyss: AbyssPolicy):
        if scale != 1.0:
            raise ValueError("the mock reads at scale 1 only")
        pixels = self._pixels
        c = pixels.shape[2]
        if format is None:  # the stored bytes, in the drawable's own format
            out = np.zeros((rect.height, rect.width, c))
            _copy(pixels, out, rect.x, rect.y)
            return out.tobytes()
        fmt = Babl.format(format) if isinstance(format, str) else format
        values = pixels.copy()
        if fmt.nonlinear and self.owner._linear:
            values[..., :3] = to_nonlinear(values[..., :3])
        values = _channels(values, fmt.components)
        out = np.zeros((rect.height, rect.width, fmt.components))  # abyss: transparent black
        _copy(values, out, rect.x, rect.y)
        if fmt.size in (1, 2):  # integers, rounded as babl does
            top = 255 if fmt.size == 1 else 65535
            return np.round(np.clip(out, 0, 1) * top).astype(f"=u{fmt.size}").tobytes()
        return out.astype(np.float32 if fmt.size == 4 else np.float64).tobytes()

    def set(self, rect: Rectangle, format, data: bytes) -> None:
        fmt = Babl.format(format) if isinstance(format, str) else format
        dtype = {1: "=u1", 2: "=u2", 4: np.float32, 8: np.float64}[fmt.size]
        values = np.frombuffer(bytes(data), dtype).reshape(rect.height, rect.width,
                                                           fmt.components).astype(np.float64)
        if fmt.size in (1, 2):
            values /= 255 if fmt.size == 1 else 65535
        pixels = self._pixels
        values = _channels(values, pixels.shape[2])
        if fmt.nonlinear and self.owner._linear:
            values[..., :3] = to_linear(values[..., :3])
        x0, y0 = max(0, rect.x), max(0, rect.y)
        x1, y1 = min(pixels.shape[1], rect.x + rect.width), min(pixels.shape[0],
                                                                rect.y + rect.height)
        if x1 > x0 and y1 > y0:
            region = values[y0 - rect.y:y1 - rect.y, x0 - rect.x:x1 - rect.x]
            pixels[y0:y1, x0:x1] = self.owner._store(region)

    def flush(self) -> None:
        pass


def _channels(values: np.ndarray, components: int) -> np.ndarray:
    """RGB(A) or Y values with ``components`` channels (alpha 1 added, or dropped)."""
    c = values.shape[2]
    if c == components:
        return values.copy()
    if c == 3 and components == 4:
        return np.concatenate([values, np.ones_like(values[..., :1])], axis=2)
    if c == 4 and components == 3:
        return values[..., :3].copy()
    raise ValueError(f"the mock converts RGB and RGBA only, not {c} -> {components} components")


def _copy(source: np.ndarray, out: np.ndarray, x: int, y: int) -> None:
    """Copy the part of ``source`` under ``out`` placed at (x, y) of it."""
    h, w = source.shape[:2]
    x0, y0 = max(0, x), max(0, y)
    x1, y1 = min(w, x + out.shape[1]), min(h, y + out.shape[0])
    if x1 > x0 and y1 > y0:
        out[y0 - y:y1 - y, x0 - x:x1 - x] = source[y0:y1, x0:x1]
