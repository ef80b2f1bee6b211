#!/usr/bin/env python3
"""Patina for GIMP 3: the methods of ``patina.hosts.JOBS`` as filters under Filters > Patina.

This file only moves pixels, paths and the selection between GIMP and
``patina.hosts``: every procedure, argument and dialog is generated from the
job descriptions there. The core runs in GIMP's own Python when that can
import it; otherwise the job goes through ``python -m patina.bridge`` to the
Python named in ``patina-config.json`` next to this file (written by
``patina install-plugin gimp``, which also copies the standard-library part of
``patina.hosts`` here as ``patina_hosts``).

Pixels are read as float at any precision the image has (babl converts from
8, 16 or 32-bit integer, half, float or double, linear or perceptual storage
to non-linear "R'G'B'A float", the core's sRGB-encoded float32) and the new
layers are written back the same way, so they take the image's precision.
"""

import os
import struct
import sys
import traceback

import gi

gi.require_version("Gimp", "3.0")
gi.require_version("GimpUi", "3.0")
gi.require_version("Gegl", "0.4")
gi.require_version("Babl", "0.1")
from gi.repository import Babl, Gegl, Gimp, GimpUi, GLib, GObject  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
MENU = "<Image>/Filters/Patina"
# Colours are sRGB-encoded (primed) float; one channel is a mask (the selection), which
# is coverage, not light: linear "Y".
FORMATS = {1: "Y float", 3: "R'G'B' float", 4: "R'G'B'A float"}
COLOR_FORMAT = "R'G'B' double"


def _load_hosts():
    """patina.hosts and its in-process runner, or the copy here and None (bridge mode)."""
    try:
        import patina.hosts as hosts
        from patina.hosts.run import run_job
        return hosts, run_job
    except Exception:
        for name in [m for m in sys.modules if m == "patina" or m.startswith("patina.")]:
            del sys.modules[name]
        sys.path.insert(0, HERE)
        import patina_hosts as hosts
        return hosts, None


hosts, run_job = _load_hosts()


def _job_of(procedure_name):
    return next(j for j in hosts.JOBS.values() if hosts.procedure_name(j) == procedure_name)


def _rect(x, y, w, h):
    return Gegl.Rectangle.new(x, y, w, h)


def _read(drawable, x, y, w, h, channels):
    """A w x h float32 raster of ``drawable`` from (x, y) in its own coordinates."""
    data = drawable.get_buffer().get(_rect(x, y, w, h), 1.0, FORMATS[channels],
                                     Gegl.AbyssPolicy.NONE)
    return hosts.Raster(bytes(data), h, w, channels)


def _write(drawable, x, y, raster):
    buffer = drawable.get_buffer()
    buffer.set(_rect(x, y, raster.width, raster.height), FORMATS[raster.channels], raster.data)
    buffer.flush()
    drawable.update(x, y, raster.width, raster.height)


class GimpHost:
    """The ``patina.hosts.Host`` of one GIMP image and the layer the filter runs on."""

    def __init__(self, gimp_image, gimp_layer):
        self.gimp_image = gimp_image
        self.gimp_layer = gimp_layer
        _, self.x, self.y = gimp_layer.get_offsets()
        self.width, self.height = gimp_layer.get_width(), gimp_layer.get_height()

    def image(self):
        return _read(self.gimp_layer, 0, 0, self.width, self.height,
                     4 if self.gimp_layer.has_alpha() else 3)

    def _all_layers(self, items):
        for item in items:
            yield item
            if item.is_group():
                yield from self._all_layers(item.get_children())

    def layer(self, name):
        found = [la for la in self._all_layers(self.gimp_image.get_layers())
                 if la.get_name().strip().lower() == name]
        if not found:
            return None
        if found[0] == self.gimp_layer:
            raise hosts.JobError(f"Run the filter on the photograph's layer, not on "
                                 f"'{self.gimp_layer.get_name()}'.")
        _, lx, ly = found[0].get_offsets()
        return _read(found[0], self.x - lx, self.y - ly, self.width, self.height, 4)

    def region(self):
        if Gimp.Selection.is_empty(self.gimp_image):
            return None
        return _read(self.gimp_image.get_selection(), self.x, self.y, self.width, self.height, 1)

    def paths(self):
        strokes = []
        for path in self.gimp_image.get_paths():
            for stroke in path.get_strokes():
                coords, closed = path.stroke_interpolate(stroke, 0.2)
                _, control, _ = path.stroke_get_points(stroke)
                points = [(coords[i] - self.x, coords[i + 1] - self.y)
                          for i in range(0, len(coords) - 1, 2)]
                anchors = [(control[i] - self.x, control[i + 1] - self.y)
                           for i in range(2, len(control) - 1, 6)]
                strokes.append((path.get_name(), points, anchors, closed))
        return strokes


def _color_from_rgb(rgb):
    color = Gegl.Color.new("black")
    color.set_bytes(Babl.format(COLOR_FORMAT), GLib.Bytes.new(struct.pack("=3d", *rgb)))
    return color


def _rgb_from_color(color):
    return list(struct.unpack("=3d", bytes(color.get_bytes(Babl.format(COLOR_FORMAT)).get_data())))


def _add_argument(procedure, param):
    name, flags = hosts.property_name(param), GObject.ParamFlags.READWRITE
    if param.kind == "float":
        procedure.add_double_argument(name, param.label, param.help, param.low, param.high,
                                      param.default, flags)
    elif param.kind == "int":
        procedure.add_int_argument(name, param.label, param.help, int(param.low),
                                   int(param.high), param.default, flags)
    elif param.kind == "bool":
        procedure.add_boolean_argument(name, param.label, param.help, param.default, flags)
    elif param.kind == "choice":
        choice = Gimp.Choice.new()
        for i, (value, label) in enumerate(param.choices):
            choice.add(value, i, label, "")
        procedure.add_choice_argument(name, param.label, param.help, choice, param.default,
                                      flags)
    elif param.kind == "color":
        procedure.add_color_argument(name, param.label, param.help, False,
                                     _color_from_rgb(param.default), flags)
    else:  # floats: a comma-separated list
        procedure.add_string_argument(name, param.label, param.help, param.default, flags)


def _params(job, config):
    values = {}
    for param in job.params:
        value = config.get_property(hosts.property_name(param))
        values[param.name] = _rgb_from_color(value) if param.kind == "color" else value
    return values


def _progress(job):
    Gimp.progress_init(job.label)
    shown = [""]

    def progress(fraction, message):
        if message and message != shown[0]:
            Gimp.progress_set_text(f"{job.label}: {message}")
            shown[0] = message
        Gimp.progress_update(fraction)

    return progress


def _apply(image, layer, host, result):
    """Add the result's layers above ``layer`` and set the selection, as one undo step."""
    added = []
    image.undo_group_start()
    try:
        for name, raster in result.layers:
            new = Gimp.Layer.new(image, name, host.width, host.height,
                                 Gimp.ImageType.RGBA_IMAGE, 100.0, Gimp.LayerMode.NORMAL)
            image.insert_layer(new, layer.get_parent(), image.get_item_position(layer))
            added.append(new)
            new.set_offsets(host.x, host.y)
            _write(new, 0, 0, raster)
        if result.selection is not None:
            _select(image, host, result.selection)
    except Exception:
        for new in added:
            image.remove_layer(new)
        raise
    finally:
        image.undo_group_end()


def _select(image, host, mask):
    """Replace the selection with ``mask`` (over the layer; outside it nothing is selected).

    Written through the selection's shadow buffer in linear "Y float": the selection
    keeps coverage, and ``merge_shadow(True)`` records it in the open undo group.
    """
    iw, ih = image.get_width(), image.get_height()
    x0, y0 = max(0, host.x), max(0, host.y)
    x1, y1 = min(iw, host.x + host.width), min(ih, host.y + host.height)
    selection = image.get_selection()
    rows = [bytes(4 * iw)] * ih
    if x1 > x0 and y1 > y0:
        part = mask.crop(x0 - host.x, y0 - host.y, x1 - x0, y1 - y0)
        row = 4 * (x1 - x0)
        for r in range(y1 - y0):
            rows[y0 + r] = (bytes(4 * x0) + part.data[r * row:(r + 1) * row]
                            + bytes(4 * (iw - x1)))
    shadow = selection.get_shadow_buffer()
    shadow.set(_rect(0, 0, iw, ih), FORMATS[1], b"".join(rows))
    shadow.flush()
    selection.merge_shadow(True)
    selection.update(0, 0, iw, ih)


def _failure(procedure, status, message):
    return procedure.new_return_values(status, GLib.Error(message))


class Patina(Gimp.PlugIn):
    def do_query_procedures(self):
        return [hosts.procedure_name(job) for job in hosts.JOBS.values()]

    def do_set_i18n(self, name):
        return False

    def do_create_procedure(self, name):
        Gegl.init(None)  # colour defaults need babl, as in GIMP's own foggify
        job = _job_of(name)
        procedure = Gimp.ImageProcedure.new(self, name, Gimp.PDBProcType.PLUGIN, self.run, None)
        procedure.set_image_types("RGB*")
        procedure.set_sensitivity_mask(Gimp.ProcedureSensitivityMask.DRAWABLE)
        procedure.set_menu_label(job.label)
        procedure.add_menu_path(MENU)
        needs = "; ".join(f"{i.role}: {i.help}" for i in job.inputs)
        procedure.set_documentation(job.label, f"{job.help} Inputs: {needs}.", name)
        procedure.set_attribution("Patina contributors", "GPL-3.0-or-later", "2026")
        for param in job.params:
            _add_argument(procedure, param)
        return procedure

    def run(self, procedure, run_mode, image, drawables, config, data):
        job = _job_of(procedure.get_name())
        if run_mode == Gimp.RunMode.INTERACTIVE:
            GimpUi.init(procedure.get_name())
            dialog = GimpUi.ProcedureDialog.new(procedure, config, f"Patina: {job.label}")
            dialog.fill(None)
            accepted = dialog.run()
            dialog.destroy()
            if not accepted:
                return procedure.new_return_values(Gimp.PDBStatusType.CANCEL, GLib.Error())
        if len(drawables) != 1 or not isinstance(drawables[0], Gimp.Layer):
            return _failure(procedure, Gimp.PDBStatusType.CALLING_ERROR,
                            f"{job.label} works on one layer: select the photograph's layer.")
        layer = drawables[0]
        host = GimpHost(image, layer)
        try:
            request = hosts.collect(job, host, _params(job, config))
            progress = _progress(job)
            if run_job is not None:
                result = run_job(request, progress)
            else:
                config_file = hosts.read_config(HERE)
                result = hosts.run_remote(request, config_file["python"],
                                          config_file.get("version", ""), progress)
            _apply(image, layer, host, result)
        except hosts.JobCancelled:
            return procedure.new_return_values(Gimp.PDBStatusType.CANCEL, GLib.Error())
        except hosts.JobError as err:
            return _failure(procedure, Gimp.PDBStatusType.CALLING_ERROR, str(err))
        except Exception as err:
            traceback.print_exc()
            return _failure(procedure, Gimp.PDBStatusType.EXECUTION_ERROR,
                            f"{job.label} failed: {type(err).__name__}: {err}")
        finally:
            Gimp.progress_end()
        Gimp.displays_flush()
        return procedure.new_return_values(Gimp.PDBStatusType.SUCCESS, GLib.Error())


Gimp.main(Patina.__gtype__, sys.argv)
