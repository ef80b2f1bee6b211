#!/usr/bin/env python3
"""Patina for GIMP 3: the methods of ``patina.hosts.JOBS`` as filters under Filters > Patina.

This file only moves pixels, paths, the selection and files kept with the
image between GIMP and ``patina.hosts``: every procedure, argument and dialog
is generated from the job table next to it (``patina_hosts/jobs.json``,
written with the standard-library part of ``patina.hosts`` by ``patina
install-plugin gimp`` from the installed core). The layers and paths a job reads
are arguments of layer and path type (``hosts.choices``), empty for the one found
by name.

GIMP starts a plug-in process per run, so the jobs run in one session
process per GIMP (``python -m patina.hosts.server --serve --socket``), started by
the first run and ending with GIMP: it keeps each job's session (the segment
job's learned network) for the next run on the same image. It runs in GIMP's
own Python when that imports the Patina this plug-in was installed from
(in-process mode), else in the Python named in ``patina-config.json`` next to
this file (bridge mode).

Pixels are read as float at any precision the image has (babl converts from
8, 16 or 32-bit integer, half, float or double, linear or perceptual storage
to non-linear "R'G'B'A float", the core's sRGB-encoded float32) and the new
layers are written back the same way, so they take the image's precision.
"""

import array
import dataclasses
import os
import struct
import sys
import time
import traceback

import gi

gi.require_version("Gimp", "3.0")
gi.require_version("GimpUi", "3.0")
gi.require_version("Gegl", "0.4")
gi.require_version("Babl", "0.1")
from gi.repository import Babl, Gegl, Gimp, Gio, GLib, GObject  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
MENU = "<Image>/Filters/Patina"
# The dialogs' preview pane: its longest side, and how long after the last change of an
# argument it runs (a drag sends a change per step).
PREVIEW_SIDE = 256  # the dialog stays within a 1280 x 800 screen
PREVIEW_DELAY_MS = 60
WATCH_MS = 1000  # how often the preview looks at the layers and paths the job reads
GLANCE_MS, GLANCE_SIDE = 100, 32  # how often it glances at the image, and its previews' side
HELP_DOMAIN = "patina"  # the plug-in's help domain (GIMP's own manual is "gimp-help")
# babl colour models by channel count: colours are sRGB-encoded (primed); one channel is a
# mask (the selection), which is coverage, not light: linear "Y".
MODELS = {1: "Y", 3: "R'G'B'", 4: "R'G'B'A"}
COLOR_FORMAT = "R'G'B' double"
# Layers of 8- and 16-bit images in GIMP's built-in sRGB are read and written as they are
# stored (the core converts to and from float): a babl conversion costs a plug-in process up
# to half a second the first time it is used (babl looks for the conversion's path), and
# GIMP starts a process per run. Raster value type by precision, and babl's encoding of it.
NATIVE = {Gimp.Precision.U8_NON_LINEAR: "|u1"}
if sys.byteorder == "little":  # babl's 16 bits are this machine's order, rasters' little
    NATIVE[Gimp.Precision.U16_NON_LINEAR] = "<u2"
ENCODINGS = {"<f4": "float", "|u1": "u8", "<u2": "u16"}
# A job's file output is kept as an image parasite of this name + the file's name: saved in
# the XCF, so a later job finds it after the image is saved and opened again.
PARASITE_PREFIX = "patina-"
# Layer outputs' blend modes and composite spaces (patina.hosts.jobs.BLEND_MODES, ...).
LAYER_MODES = {"normal": Gimp.LayerMode.NORMAL, "multiply": Gimp.LayerMode.MULTIPLY}
SPACES = {"perceptual": Gimp.LayerColorSpace.RGB_PERCEPTUAL,
          "linear": Gimp.LayerColorSpace.RGB_LINEAR}


sys.path.insert(0, HERE)
import patina_hosts as hosts  # noqa: E402


def _imports_core(version):
    """Whether this Python imports the Patina of ``version`` (then the jobs run in it)."""
    try:
        import patina
    except Exception:
        return False
    return patina.__version__ == version


def _session_bridge():
    """The bridge to this GIMP's session process, in-process or bridge mode (see above).

    A session process already listening is used as it is (no import to check).
    """
    try:
        config, error = hosts.read_config(HERE), None
    except hosts.JobError as err:
        config, error = {}, err
    version = config.get("version", "")
    gimp = os.getppid()  # GIMP starts its plug-ins itself
    candidates = [sys.executable] + ([config["python"]] if "python" in config else [])
    for python in candidates:
        socket = hosts.session_socket("gimp", gimp, python, version)
        if socket.exists():
            return hosts.Bridge(python, version, parent=gimp, socket=socket)
    if _imports_core(version):
        python = sys.executable
    elif error is not None:
        raise error
    else:
        python = config["python"]
    return hosts.Bridge(python, version, parent=gimp,
                        socket=hosts.session_socket("gimp", gimp, python, version))


def _start_session():
    """Start this GIMP's session process now, if it is not running (the first run then
    finds the methods loaded); an install that cannot start one says so after OK."""
    try:
        bridge = _session_bridge()
        try:
            bridge.start()
        finally:
            bridge.close()  # hangs up; the session process stays
    except hosts.JobError:
        pass  # run() meets the same error and reports it as the job's


def _init_gegl():
    """Initialise GEGL, without its operation modules.

    Colour defaults need babl (as in GIMP's own foggify) and the layers are read and
    written through GEGL buffers, but this plug-in runs no GEGL operation: loading the
    ~50 module libraries is half or more of ``gegl_init``'s time (0.03-0.12 s), and GIMP
    starts a plug-in process per run. An empty ``GEGL_PATH`` (GEGL's module folders) skips
    them; the variable is put back as it was for the processes this one starts.
    """
    modules = os.environ.get("GEGL_PATH")
    os.environ["GEGL_PATH"] = ""
    try:
        Gegl.init(None)
    finally:
        if modules is None:
            del os.environ["GEGL_PATH"]
        else:
            os.environ["GEGL_PATH"] = modules


def _job_of(procedure_name):
    return next(j for j in hosts.JOBS.values() if hosts.procedure_name(j) == procedure_name)


def _menu_path(job):
    """The job's place in Filters > Patina: GIMP sorts a menu's plug-in entries by their
    menu path and label, so each job's path ends in a section named for its place in
    ``hosts.JOBS`` (GIMP does not show a section's name; the menu has no such sections,
    so the entry goes into Patina's menu itself), which keeps the task order Krita's
    Tools > Patina has."""
    place = list(hosts.JOBS).index(job.name)
    return f"{MENU}/[{place:02d}]"


def _rect(x, y, w, h):
    return Gegl.Rectangle.new(x, y, w, h)


def _format(channels, dtype):
    """The babl format of rasters of ``channels`` values of ``dtype``."""
    return f"{MODELS[channels]} {ENCODINGS[dtype]}"


def _read(drawable, x, y, w, h, channels, native=None):
    """A w x h raster of ``drawable`` from (x, y) in its own coordinates: float32, or with
    ``native`` (a value of :data:`NATIVE`) colour as stored."""
    dtype = native if native is not None and channels > 1 else "<f4"
    data = drawable.get_buffer().get(_rect(x, y, w, h), 1.0, _format(channels, dtype),
                                     Gegl.AbyssPolicy.NONE)
    return hosts.Raster(bytes(data), h, w, channels, dtype)


def _write(drawable, x, y, raster):
    buffer = drawable.get_buffer()
    buffer.set(_rect(x, y, raster.width, raster.height), _format(raster.channels, raster.dtype),
               raster.data)
    buffer.flush()
    drawable.update(x, y, raster.width, raster.height)


class GimpHost:
    """The ``patina.hosts.Host`` of one GIMP image and the layer the filter runs on."""

    def __init__(self, gimp_image, gimp_layer):
        self.gimp_image = gimp_image
        self.gimp_layer = gimp_layer
        _, self.x, self.y = gimp_layer.get_offsets()
        self.width, self.height = gimp_layer.get_width(), gimp_layer.get_height()
        self.native = (NATIVE.get(gimp_image.get_precision())
                       if gimp_image.get_color_profile() is None else None)

    def image(self):
        return _read(self.gimp_layer, 0, 0, self.width, self.height,
                     4 if self.gimp_layer.has_alpha() else 3, self.native)

    def _named(self, name):
        """The layers (groups' children included) called ``name``, top first."""
        return [la for la in _all_layers(self.gimp_image.get_layers())
                if la.get_name().strip().lower() == name.lower()]

    def layer(self, name, item=None):
        found = [item] if item is not None else self._named(name)
        if not found:
            return None
        if found[0] == self.gimp_layer:
            raise hosts.JobError(f"Run the filter on the photograph's layer, not on "
                                 f"'{self.gimp_layer.get_name()}'.")
        _, lx, ly = found[0].get_offsets()
        return _read(found[0], self.x - lx, self.y - ly, self.width, self.height, 4,
                     self._native_of(found[0]))

    def layers(self, prefix, item=None):
        found = [item] if item is not None else [
            la for la in _all_layers(self.gimp_image.get_layers())
            if not la.is_group() and la != self.gimp_layer
            and hosts.is_named(la.get_name(), prefix)]
        placed = []
        for la in reversed(found):  # GIMP lists the top first
            _, lx, ly = la.get_offsets()
            placed.append((la.get_name(), _read(la, 0, 0, la.get_width(), la.get_height(), 4,
                                                self._native_of(la)),
                           (lx - self.x, ly - self.y)))
        return placed

    def unusable(self, item):
        # The dialog's choosers offer the items of every open image.
        if item.get_image().get_id() != self.gimp_image.get_id():
            return f"'{item.get_name()}' of another image"
        if item.get_id() == self.gimp_layer.get_id():
            return "the layer the filter runs on"
        return ""

    def _native_of(self, layer):
        """:attr:`native` for a layer read as RGBA: only one with alpha is stored so."""
        return self.native if layer.has_alpha() else None

    def file(self, name):
        parasite = self.gimp_image.get_parasite(PARASITE_PREFIX + name)
        return None if parasite is None else _bytes(parasite.get_data())

    def region(self):
        if Gimp.Selection.is_empty(self.gimp_image):
            return None
        return _read(self.gimp_image.get_selection(), self.x, self.y, self.width, self.height, 1)

    def paths(self, item=None):
        strokes = []
        for path in [item] if item is not None else self.gimp_image.get_paths():
            for stroke in path.get_strokes():
                coords, closed = path.stroke_interpolate(stroke, 0.2)
                _, control, _ = path.stroke_get_points(stroke)
                points = [(coords[i] - self.x, coords[i + 1] - self.y)
                          for i in range(0, len(coords) - 1, 2)]
                anchors = [(control[i] - self.x, control[i + 1] - self.y)
                           for i in range(2, len(control) - 1, 6)]
                strokes.append((path.get_name(), points, anchors, closed))
        return strokes


def _bytes(values):
    """A parasite's data (a list of byte values, signed in the bindings) as bytes."""
    return bytes(v & 0xFF for v in values)


def _parasite(name, data):
    """A parasite kept in the XCF and undone with the run; the bindings take signed bytes."""
    return Gimp.Parasite.new(PARASITE_PREFIX + name,
                             Gimp.PARASITE_PERSISTENT | Gimp.PARASITE_UNDOABLE,
                             array.array("b", data).tolist())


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


def _new_layer(image, host, output):
    """An empty layer for ``output``, blended as the job says (mode, opacity, space)."""
    new = Gimp.Layer.new(image, output.name, host.width, host.height, Gimp.ImageType.RGBA_IMAGE,
                         100.0 * output.opacity, LAYER_MODES[output.blend])
    # GIMP composites in linear light by default; the core's composites are on sRGB values.
    new.set_composite_space(SPACES[output.space])
    if output.blend != "normal":  # Normal has no blend step (its blend space is fixed)
        new.set_blend_space(SPACES[output.space])
    return new


def _apply(image, layer, host, job, result):
    """Add the result's layers above ``layer``, set the selection and keep the files with the
    image, as one undo step."""
    added = []
    image.undo_group_start()
    try:
        for name, raster in result.layers:
            new = _new_layer(image, host, job.output(name))
            image.insert_layer(new, layer.get_parent(), image.get_item_position(layer))
            added.append(new)
            new.set_offsets(host.x, host.y)
            _write(new, 0, 0, raster)
        if result.selection is not None:
            _select(image, host, result.selection)
        for name, data in result.files.items():
            image.attach_parasite(_parasite(name, data))
        # GIMP selects a layer it inserts; the photograph stays selected instead, so Filters >
        # Repeat (Ctrl+F) runs the filter on it again, not on its own result.
        image.set_selected_layers([layer])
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
    shadow.set(_rect(0, 0, iw, ih), _format(1, "<f4"), b"".join(rows))
    shadow.flush()
    selection.merge_shadow(True)
    selection.update(0, 0, iw, ih)


def _add_path_combos(dialog, config, image, job):
    """A combo box of the image's paths for each path argument of ``job``, at the top of
    ``dialog``; "(by name)" (None) first, the config's path (last run's) shown when it is
    one of this image's."""
    gi.require_version("Gtk", "3.0")
    from gi.repository import Gtk

    paths = {str(path.get_id()): path for path in image.get_paths()}
    grid = Gtk.Grid()
    grid.set_row_spacing(6)
    grid.set_column_spacing(12)
    row = 0
    for choice in hosts.choices(job):
        if choice.kind != "path":
            continue
        name = hosts.property_name(choice)
        combo = Gtk.ComboBoxText()
        combo.append("", "(by name)")
        for key, path in paths.items():
            combo.append(key, path.get_name())
        last = config.get_property(name)
        key = str(last.get_id()) if last is not None else ""
        if key not in paths:
            key = ""
            config.set_property(name, None)
        combo.set_active_id(key)
        combo.set_tooltip_text(choice.help)
        combo.connect("changed", lambda box, name=name: config.set_property(
            name, paths.get(box.get_active_id() or "")))
        label = Gtk.Label(label=choice.empty_label)
        label.set_xalign(0.0)
        grid.attach(label, 0, row, 1, 1)
        grid.attach(combo, 1, row, 1, 1)
        row += 1
    if row:
        content = dialog.get_content_area()
        content.pack_start(grid, False, False, 0)
        content.reorder_child(grid, 0)
        grid.show_all()


def _chosen(job, config):
    """The layers and paths chosen in the dialog (or by a script), by choice name."""
    return {c.name: config.get_property(hosts.property_name(c)) for c in hosts.choices(job)}


def _request(job, host, config):
    """The job's request from the dialog's (or the script's) arguments."""
    return hosts.collect(job, host, _params(job, config), chosen=_chosen(job, config),
                         document=f"gimp-image-{host.gimp_image.get_id()}-"
                         f"{host.gimp_layer.get_id()}")


def _all_layers(items):
    """``items`` and, within groups, their children, top first."""
    for item in items:
        yield item
        if item.is_group():
            yield from _all_layers(item.get_children())


def _glance(image):
    """A quick look at ``image``: each layer's place, size, visibility and small preview,
    the selection's bounds and preview, each path's control points. When it changes, the
    dialog's preview reads the job's layers and paths again (reading them every
    GLANCE_MS would take a large image's time each time)."""
    def preview(drawable):
        return drawable.get_thumbnail_data(GLANCE_SIDE, GLANCE_SIDE)[0].get_data()

    layers = tuple((la.get_id(), tuple(la.get_offsets()), la.get_width(), la.get_height(),
                    la.get_visible(), preview(la))
                   for la in _all_layers(image.get_layers()))
    paths = tuple((path.get_id(), path.get_name(),
                   tuple(tuple(path.stroke_get_points(stroke)[1])
                         for stroke in path.get_strokes()))
                  for path in image.get_paths())
    selection = (tuple(Gimp.Selection.bounds(image)), preview(image.get_selection()))
    return layers, paths, selection


def _add_preview(dialog, config, host, job):
    """A pane at the foot of ``dialog`` that shows the job's result over the photograph as
    its arguments change (a preview run of the session process, :attr:`Request.preview`),
    with the message of what is missing when it cannot run. The image is not touched, so
    Cancel leaves it, and its undo history, as it was. Returns the function that stops it
    when the dialog ends."""
    gi.require_version("Gtk", "3.0")
    gi.require_version("GdkPixbuf", "2.0")
    from gi.repository import GdkPixbuf, Gtk

    picture, status = Gtk.Image(), Gtk.Label(label="")
    status.set_line_wrap(True)
    status.set_xalign(0.0)
    content = dialog.get_content_area()
    for widget in (picture, status):
        content.pack_start(widget, False, False, 0)
        widget.show()
    pending = []
    # GIMP's canvas stays live while the dialog is open (the user may paint on the brush
    # layer, move an object layer, edit a path): a glance at the image every GLANCE_MS
    # (:func:`_glance`) reads the job's layers and paths again when it sees a change, and so
    # does a look every WATCH_MS (longer where reading them takes long) for what a glance
    # misses; the pane follows when they differ. A new value alone reuses what was read.
    seen = {}

    def chosen_ids():
        return tuple((name, None if item is None else item.get_id())
                     for name, item in _chosen(job, config).items())

    def read():
        """Read the job's layers and paths: the request (or what is missing) and its digest."""
        key = chosen_ids()
        try:
            request = _request(job, host, config)
            digest = request.inputs_digest()
        except hosts.JobError as err:
            request, digest = err, f"missing: {err}"
        return {"key": key, "request": request, "digest": digest}

    def update():
        pending.clear()
        if seen.get("key") != chosen_ids():  # another layer or path chosen in the dialog
            seen.update(read())
        try:
            if isinstance(seen["request"], hosts.JobError):
                raise seen["request"]
            request = dataclasses.replace(seen["request"], params=_params(job, config),
                                          preview=PREVIEW_SIDE)
            bridge = _session_bridge()
            try:
                raster = bridge.run(request).layers[0][1]
            finally:
                bridge.close()
        except hosts.JobError as err:
            status.set_text(f"Preview: {err}")
            return False
        picture.set_from_pixbuf(GdkPixbuf.Pixbuf.new_from_bytes(
            GLib.Bytes.new(raster.data), GdkPixbuf.Colorspace.RGB, False, 8, raster.width,
            raster.height, raster.width * 3))
        status.set_text("")
        return False  # once per change

    def changed(*_):
        # A drag sends many changes: the preview follows the last one.
        for source in pending:
            GLib.source_remove(source)
        pending[:] = [GLib.timeout_add(PREVIEW_DELAY_MS, update)]

    def look():
        try:
            now = read()
        except GLib.Error:  # an item removed while it was read: the next look reads again
            return
        if now["digest"] != seen.get("digest"):
            seen.update(now)
            changed()

    watching = []

    def watch():  # every layer and path read: what a glance misses (a few pixels changed)
        begun = time.monotonic()
        look()
        # reading a large image takes a while: look less often than 10 times its cost
        wait = max(WATCH_MS, round(10_000 * (time.monotonic() - begun)))
        watching[:] = [GLib.timeout_add(wait, watch)]
        return False

    glanced = [_glance(host.gimp_image)]

    def glance():  # an object moved, a path edited, a stroke painted: read at once
        try:
            now = _glance(host.gimp_image)
        except GLib.Error:  # an item removed while it was looked at: the next glance sees it
            return True
        if now != glanced[0]:
            glanced[0] = now
            look()
        return True

    handler = config.connect("notify", changed)
    changed()
    watching[:] = [GLib.timeout_add(WATCH_MS, watch)]
    glancing = GLib.timeout_add(GLANCE_MS, glance)

    def stop():
        """The dialog has ended: no preview may run after it."""
        config.disconnect(handler)
        for source in pending + watching + [glancing]:
            GLib.source_remove(source)
        pending.clear()
        watching.clear()

    return stop


def _failure(procedure, status, message):
    return procedure.new_return_values(status, GLib.Error(message))


class Patina(Gimp.PlugIn):
    def do_query_procedures(self):
        # The dialogs' Help button: each procedure's help id (its name) maps to its page in
        # the pages install-plugin wrote next to this file (patina.hosts.help).
        self.set_help_domain(HELP_DOMAIN, Gio.File.new_for_path(
            os.path.join(HERE, hosts.HELP_FOLDER)))
        return [hosts.procedure_name(job) for job in hosts.JOBS.values()]

    def do_set_i18n(self, name):
        return False

    def do_create_procedure(self, name):
        _init_gegl()
        job = _job_of(name)
        procedure = Gimp.ImageProcedure.new(self, name, Gimp.PDBProcType.PLUGIN, self.run, None)
        procedure.set_image_types("RGB*")
        procedure.set_sensitivity_mask(Gimp.ProcedureSensitivityMask.DRAWABLE)
        procedure.set_menu_label(job.label + "...")  # it opens a dialog (GIMP's convention)
        procedure.add_menu_path(_menu_path(job))
        needs = "; ".join(f"{i.role}: {i.help}" for i in job.inputs)
        procedure.set_documentation(job.label, f"{job.help} Inputs: {needs}.", name)
        procedure.set_attribution("Patina contributors", "GPL-3.0-or-later", "2026")
        for choice in hosts.choices(job):  # the inputs first, as the dialog shows them
            add = (procedure.add_layer_argument if choice.kind == "layer"
                   else procedure.add_path_argument)
            add(hosts.property_name(choice), choice.empty_label, choice.help, True,  # none_ok
                GObject.ParamFlags.READWRITE)
        for param in job.params:
            _add_argument(procedure, param)
        return procedure

    def run(self, procedure, run_mode, image, drawables, config, data):
        job = _job_of(procedure.get_name())
        if run_mode == Gimp.RunMode.INTERACTIVE:
            from gi.repository import GimpUi  # GTK: only for the dialog, not for scripts

            GimpUi.init(procedure.get_name())
            _start_session()  # it loads the methods while the user sets the parameters
            dialog = GimpUi.ProcedureDialog.new(procedure, config, f"Patina: {job.label}")
            # GIMP 3.0's dialog has a chooser for a layer but no widget for a path: the
            # path arguments get combo boxes of their own, above the rest.
            dialog.fill([hosts.property_name(c) for c in hosts.choices(job) if c.kind != "path"]
                        + [hosts.property_name(p) for p in job.params])
            _add_path_combos(dialog, config, image, job)
            stop_preview = (_add_preview(dialog, config, GimpHost(image, drawables[0]), job)
                            if job.preview and len(drawables) == 1
                            and isinstance(drawables[0], Gimp.Layer) else None)
            for param in job.params:  # greyed while its switch makes it unused
                if param.unless:
                    dialog.set_sensitive(hosts.property_name(param), True, config,
                                         hosts.property_name(job.param(param.unless)), True)
            accepted = dialog.run()
            if stop_preview is not None:
                stop_preview()
            dialog.destroy()
            if not accepted:
                return procedure.new_return_values(Gimp.PDBStatusType.CANCEL, GLib.Error())
        if len(drawables) != 1 or not isinstance(drawables[0], Gimp.Layer):
            return _failure(procedure, Gimp.PDBStatusType.CALLING_ERROR,
                            f"{job.label} works on one layer: select the photograph's layer.")
        layer = drawables[0]
        host = GimpHost(image, layer)
        try:
            request = _request(job, host, config)
            # the new layers are RGBA at the image's precision: written as they come
            request.layer_dtype, request.layer_alpha = host.native or "<f4", True
            progress = _progress(job)
            bridge = _session_bridge()
            try:
                result = bridge.run(request, progress)
            finally:
                bridge.close()  # hangs up; the session process stays for the next run
            _apply(image, layer, host, job, result)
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
