"""The mocked namespaces: ``from gi.repository import Gimp, Gegl, ...``."""

from . import Babl, GdkPixbuf, Gegl, Gimp, GimpUi, Gio, GLib, GObject, Gtk

__all__ = ["Babl", "GLib", "GObject", "GdkPixbuf", "Gegl", "Gimp", "GimpUi", "Gio", "Gtk"]
