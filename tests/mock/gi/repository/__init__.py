"""The mocked namespaces: ``from gi.repository import Gimp, Gegl, ...``."""

from . import Babl, Gegl, Gimp, GimpUi, Gio, GLib, GObject, Gtk

__all__ = ["Babl", "GLib", "GObject", "Gegl", "Gimp", "GimpUi", "Gio", "Gtk"]
