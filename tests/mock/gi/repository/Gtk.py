"""Gtk 3: the few widgets the plug-in's dialog adds itself (its path combo boxes, its
preview), without a screen. Each keeps what it shows, for tests; ``changed`` handlers run as
the user's choice."""

from __future__ import annotations


class Widget:
    def __init__(self):
        self.tooltip, self.shown = "", False

    def set_tooltip_text(self, text: str) -> None:
        self.tooltip = text

    def show_all(self) -> None:
        self.shown = True

    def show(self) -> None:
        self.shown = True


class Label(Widget):
    def __init__(self, label: str = ""):
        super().__init__()
        self.text, self.xalign = label, 0.5

    def set_xalign(self, xalign: float) -> None:
        self.xalign = xalign

    def set_line_wrap(self, wrap: bool) -> None:
        pass

    def set_text(self, text: str) -> None:
        self.text = text


class Image(Widget):
    """What it shows: the last pixbuf set (a GdkPixbuf.Pixbuf of the mock)."""

    def __init__(self):
        super().__init__()
        self.pixbuf = None

    def set_from_pixbuf(self, pixbuf) -> None:
        self.pixbuf = pixbuf


class ComboBoxText(Widget):
    def __init__(self):
        super().__init__()
        self.items: list[tuple[str, str]] = []  # (id, text)
        self._active: str | None = None
        self._handlers: list = []

    def append(self, id_: str, text: str) -> None:
        self.items.append((id_, text))

    def set_active_id(self, id_: str) -> bool:
        if id_ not in [i for i, _ in self.items]:
            return False
        changed, self._active = self._active != id_, id_
        if changed:
            for handler in self._handlers:
                handler(self)
        return True

    def get_active_id(self) -> str | None:
        return self._active

    def connect(self, signal: str, handler) -> None:
        if signal != "changed":
            raise TypeError(f"unknown signal name: {signal}")
        self._handlers.append(handler)


class Grid(Widget):
    def __init__(self):
        super().__init__()
        self.cells: dict[tuple[int, int], Widget] = {}  # (column, row) -> widget

    def set_row_spacing(self, spacing: int) -> None:
        pass

    def set_column_spacing(self, spacing: int) -> None:
        pass

    def attach(self, child: Widget, left: int, top: int, width: int, height: int) -> None:
        self.cells[(left, top)] = child

    def rows(self) -> list[tuple[Widget, ...]]:
        """The widgets of each row, left to right."""
        count = 1 + max((top for _, top in self.cells), default=-1)
        return [tuple(w for (_, top), w in sorted(self.cells.items()) if top == row)
                for row in range(count)]


class Box(Widget):
    def __init__(self):
        super().__init__()
        self.children: list[Widget] = []

    def pack_start(self, child: Widget, expand: bool, fill: bool, padding: int) -> None:
        self.children.append(child)

    def reorder_child(self, child: Widget, position: int) -> None:
        self.children.remove(child)
        self.children.insert(position, child)
