"""Code run inside GIMP with its user interface (under Xvfb), driven from outside by xdotool.

- :func:`undo_case`: run ``patina-segment`` (a new layer and a new selection) on a
  displayed image, then wait while the driver presses Ctrl+Z once, polling the image
  until it is as before the run: one undo step must take back everything the
  procedure did.
- :func:`cancel_case`: a long segmentation on a displayed image, started when the
  driver creates ``go_path`` (it first takes a screenshot of the idle window), for the driver to
  cancel from the status bar.
- :func:`dialog_case`: open an image with a ``scribbles`` layer (and one more layer of
  strokes) and ``source``/``terminal`` paths and run a procedure (``patina-water-stains``)
  interactively, so its dialog shows for the screenshot; it first reports which widget
  GIMP's procedure dialog makes for each of the procedure's layer arguments.
- :func:`menu_case`: the same image, displayed, for the driver to open Patina's filters
  from the Filters menu.
- :func:`repeat_case`: the same image, displayed; the driver runs Segment from the menu,
  then (told by ``first_path``) Filters > Repeat Last; this code reports the layers the two
  runs added.
"""

import json
import os
import time

import gimp_cases as cases
from gi.repository import Gimp


def _wait_for(condition, seconds):
    end = time.time() + seconds
    while not condition() and time.time() < end:
        time.sleep(0.2)
    return condition()


def undo_case(out_path, ready_path):
    image, layer = cases.scribbled_image()
    image.select_rectangle(Gimp.ChannelOps.REPLACE, 6, 4, 20, 10)
    Gimp.Display.new(image)
    Gimp.displays_flush()
    before, ids = cases.state(image), cases.layer_ids(image)
    status, message, _ = cases.run("patina-segment", image, layer, method="ip", select_label=1,
                                   seed=cases.SEED)
    after = cases.state(image)
    Gimp.displays_flush()
    with open(ready_path, "w") as f:
        f.write("ready")
    # The driver presses Ctrl+Z once, at a moment this code cannot know.
    back = _wait_for(lambda: cases.restored(image, ids, before), 60)
    report = {"status": status, "message": message,
              "changed_by_run": after != before,
              "layers_after_run": [name for name, _ in after["layers"]],
              "selection_changed_by_run": after["selection"] != before["selection"],
              "restored_by_one_undo": back,
              "layers_after_undo": [la.get_name() for la in image.get_layers()]}
    with open(out_path, "w") as f:
        json.dump(report, f)


def _scene():
    """The cement blocks with ``source``/``terminal`` paths and two layers of strokes."""
    image, layer = cases.make_image("cement_blocks", (640, 480), (640, 480), (0, 0))
    for name, points in (("source", [(120, 90), (520, 90)]),
                         ("terminal", [(60, 400), (600, 400)])):
        cases.add_path(image, name, points).set_visible(True)
    cases.add_scribbles(image, [(80, 60, 200, 12, cases.RED), (300, 300, 160, 16, cases.BLUE)])
    cases.add_scribbles(image, [(100, 200, 300, 12, cases.GREEN)]).set_name("more strokes")
    image.set_selected_layers([layer])
    return image, layer


def menu_case(ready_path):
    image, _ = _scene()
    Gimp.Display.new(image)
    Gimp.displays_flush()
    with open(ready_path, "w") as f:
        f.write("ready")


def repeat_case(out_path, ready_path, first_path):
    image, _ = _scene()
    Gimp.Display.new(image)
    Gimp.displays_flush()
    ids = set(cases.layer_ids(image))
    with open(ready_path, "w") as f:
        f.write("ready")

    def added():
        return [la for la in image.get_layers() if la.get_id() not in ids]

    _wait_for(lambda: len(added()) >= 1, 300)  # the driver's run
    with open(first_path, "w") as f:  # tells the driver to Repeat
        f.write("first")
    _wait_for(lambda: len(added()) >= 2, 300)
    time.sleep(2.0)  # room for a wrong third layer to show
    layers = added()
    report = {"added": [la.get_name() for la in layers],
              "opacities": [la.get_opacity() for la in layers],
              "selected": [la.get_name() for la in image.get_selected_layers()],
              "same_pixels": len(layers) == 2 and cases.raw(layers[0]) == cases.raw(layers[1])}
    with open(out_path, "w") as f:
        json.dump(report, f)


def dialog_case(ready_path, procedure_name="patina-water-stains", widgets_path=None):
    image, layer = _scene()
    procedure = Gimp.get_pdb().lookup_procedure(procedure_name)
    if widgets_path is not None:
        with open(widgets_path, "w") as f:
            json.dump(layer_widgets(procedure), f)
    Gimp.Display.new(image)
    Gimp.displays_flush()
    with open(ready_path, "w") as f:
        f.write("ready")
    config = procedure.create_config()
    config.set_property("run-mode", Gimp.RunMode.INTERACTIVE)
    config.set_property("image", image)
    config.set_core_object_array("drawables", [layer])
    if procedure_name == "patina-water-stains":
        config.set_property("color", cases.color(cases.STAIN))  # GIMP 3.0 sends callers black
    procedure.run(config)


def layer_widgets(procedure):
    """``{argument: widget type}`` of the widgets GIMP's procedure dialog makes for the layer
    arguments of ``procedure`` (as the plug-in registered them in the PDB)."""
    import gi

    gi.require_version("GimpUi", "3.0")
    from gi.repository import GimpUi, GObject

    GimpUi.init("patina-dialog-widgets")
    dialog = GimpUi.ProcedureDialog.new(procedure, procedure.create_config(), "widgets")
    names = [arg.name for arg in procedure.get_arguments()
             if arg.value_type.name == "GimpLayer"]
    found = {name: type(dialog.get_widget(name, GObject.TYPE_NONE)).__name__ for name in names}
    dialog.destroy()
    return found


def cancel_case(out_path, ready_path, go_path):
    """A long DeepProp segmentation on a displayed image, for the driver to cancel."""
    image, layer = cases.make_image("lighthouse", (320, 240), (320, 240), (0, 0))
    cases.add_scribbles(image, [(20, 20, 80, 6, cases.RED), (200, 180, 60, 8, cases.BLUE)])
    image.set_selected_layers([layer])
    Gimp.Display.new(image)
    Gimp.displays_flush()
    before = cases.state(image)
    with open(ready_path, "w") as f:
        f.write("ready")
    if not _wait_for(lambda: os.path.exists(go_path), 120):
        return
    start = time.time()
    status, message, _ = cases.run("patina-segment", image, layer, method="deepprop")
    with open(out_path, "w") as f:
        json.dump({"status": status, "message": message, "seconds": time.time() - start,
                   "unchanged": cases.state(image) == before}, f)
