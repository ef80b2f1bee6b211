"""GdkPixbuf: pixbufs made from bytes (the dialogs' preview), kept as they came."""

from __future__ import annotations

import enum


class Colorspace(enum.Enum):
    RGB = 0


class Pixbuf:
    def __init__(self, data: bytes, colorspace, has_alpha: bool, bits: int, width: int,
                 height: int, rowstride: int):
        if bits != 8 or rowstride < width * (4 if has_alpha else 3):
            raise ValueError("gdk_pixbuf_new_from_bytes: bad bits or rowstride")
        if len(data) < rowstride * (height - 1) + width * (4 if has_alpha else 3):
            raise ValueError("gdk_pixbuf_new_from_bytes: too few bytes")
        self.data, self.width, self.height, self.has_alpha = data, width, height, has_alpha

    @classmethod
    def new_from_bytes(cls, data, colorspace, has_alpha, bits, width, height, rowstride):
        return cls(data.get_data(), colorspace, has_alpha, bits, width, height, rowstride)
