"""The GIMP 3 plug-in on a mock of GIMP's API (tests/mock): its read-run-write path in make test.

The plug-in is installed (``patina install-plugin gimp``) into a temporary folder and loaded
as GIMP loads it (``Gimp.main`` registers its procedures); the real-host harness's cases
(``tests/hosts/gimp_cases.py``) then run on it, through the plug-in's session bridge, and
the real-host test's checks (``tests/hosts/test_gimp.py``) read their report. The same
cases run in a real GIMP 3.0 under ``make test-hosts``; the probe job's cases need the
probe job in the core and run there only.
"""

from __future__ import annotations

import html
import importlib.util
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import patina
from patina.commands.install_plugin import install
from patina.hosts import JOBS, procedure_name, property_name

TESTS = Path(__file__).resolve().parent
PLUGIN = TESTS.parent / "plugins" / "gimp" / "patina-gimp" / "patina-gimp.py"
HARNESS = TESTS / "hosts"  # the real-host harness (gimp_cases) and its checks (test_gimp)
sys.path.insert(0, str(HARNESS))
from test_gimp import (  # noqa: E402  (the real-host checks, on this module's report)
    test_bad_inputs_fail_cleanly,
    test_every_precision,
    test_results_equal_the_core,
    test_segment_again_goes_on_from_the_session,
    test_stains_layer_renders_as_the_cli_composite,
)

sys.path.remove(str(HARNESS))

__all__ = ["test_bad_inputs_fail_cleanly", "test_every_precision", "test_results_equal_the_core",
           "test_segment_again_goes_on_from_the_session",
           "test_stains_layer_renders_as_the_cli_composite"]


class _Mocked:
    """The mock ``gi`` first on sys.path; sys.path and the modules as they were afterwards."""

    def __enter__(self):
        self.path, self.modules = list(sys.path), dict(sys.modules)
        sys.path[:0] = [str(TESTS / "mock"), str(HARNESS)]
        from gi.repository import Gimp

        Gimp.mock_reset()
        return Gimp

    def __exit__(self, *exc):
        sys.path[:] = self.path
        # Only what came from the mock's folders goes: a library's submodules imported
        # meanwhile stay (numba registers types once per process: a second import fails).
        folders = (str(TESTS / "mock"), str(HARNESS))
        for name in set(sys.modules) - set(self.modules):
            if str(getattr(sys.modules[name], "__file__", None) or "").startswith(folders):
                del sys.modules[name]
        sys.modules.update(self.modules)


def _load(plugin: Path):
    spec = importlib.util.spec_from_file_location("patina_gimp_plugin", plugin)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def plugin(tmp_path_factory):
    """The plug-in installed as ``patina install-plugin gimp`` installs it, in a temporary
    folder; its session bridge lives as long as this test process (GIMP's part)."""
    folder = tmp_path_factory.mktemp("gimp")
    patch = pytest.MonkeyPatch()
    patch.setenv("XDG_RUNTIME_DIR", str(folder))  # the bridge's socket, private to this run
    patch.setattr("os.getppid", os.getpid)  # the plug-in's "GIMP" is this process
    try:
        yield install("gimp", folder / "plug-ins", sys.executable)
    finally:
        patch.undo()


def _end_bridge(path: Path) -> None:
    """Stop the session bridge listening on ``path`` (Linux: its id from the socket)."""
    import signal
    import socket
    import struct
    import time

    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
        try:
            client.connect(str(path))
        except OSError:
            return  # nobody listens (any more)
        pid = struct.unpack("3i", client.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED,
                                                    struct.calcsize("3i")))[0]
    os.kill(pid, signal.SIGTERM)
    for _ in range(300):
        if not Path(f"/proc/{pid}").exists():
            return
        time.sleep(0.1)


@pytest.fixture(scope="module")
def gimp(plugin):
    with _Mocked() as Gimp:
        _load(plugin / "patina-gimp.py")
        try:
            yield Gimp
        finally:  # end the session bridges (GIMP's end, for them)
            for sock in (plugin.parent.parent).glob("patina-*/*.sock"):
                _end_bridge(sock)


@pytest.fixture(scope="module")
def report(gimp):
    """gimp_cases' report, in-process, every precision: what test_gimp.py checks."""
    import gimp_cases as cases

    found = [*cases.stains_cases(list(cases.PRECISIONS)), *cases.propagation_cases(),
             *cases.session_cases(), *cases.weathering_cases(), *cases.choice_cases()]
    for case in found:
        case["mode"] = "in-process"
    return {"mode": "in-process", "cases": found}


def test_one_procedure_per_job_with_its_parameters(gimp):
    procedures = gimp.get_pdb().procedures
    assert sorted(procedures) == sorted(procedure_name(job) for job in JOBS.values())
    for place, job in enumerate(JOBS.values()):
        procedure = procedures[procedure_name(job)]
        assert procedure.menu_label == job.label + "..."
        # Filters > Patina, in a section named for the job's place: the menu's order
        assert procedure.menu_paths == [f"<Image>/Filters/Patina/[{place:02d}]"]
        assert procedure.image_types == "RGB*"
        config = procedure.create_config()
        for param in job.params:
            value = config.get_property(property_name(param))
            if param.kind == "color":
                value = list(np.frombuffer(value.get_bytes(_format("R'G'B' double")).get_data()))
            assert value == pytest.approx(param.default), (job.name, param.name)


def test_help_opens_patinas_page_of_each_filter(gimp):
    """The dialogs' Help button (issue 22): the plug-in's help domain maps each procedure's
    help id to a page of that job, with its inputs and every parameter's label."""
    import xml.etree.ElementTree as ET

    folder = Path(gimp.HELP_DOMAINS["patina"])
    mapping = {item.get("id"): item.get("ref")
               for item in ET.parse(folder / "en" / "gimp-help.xml").getroot()}
    for job in JOBS.values():
        help_id = gimp.get_pdb().procedures[procedure_name(job)].documentation[2]
        page = (folder / "en" / mapping[help_id]).read_text(encoding="utf-8")
        assert f"<h1>{html.escape(job.label)}</h1>" in page
        for text in [p.label for p in job.params] + [i.help for i in job.inputs]:
            assert html.escape(text) in page, (job.name, text)


def test_gegl_starts_without_its_operation_modules(gimp, monkeypatch):
    """The plug-in runs no GEGL operation: GEGL starts with no module folder (loading them is
    most of its start-up, paid every run), and GEGL_PATH is the user's again afterwards."""
    from gi.repository import Gegl

    name = procedure_name(JOBS["segment"])
    for user in (None, "/opt/my-gegl-ops"):
        if user is None:
            monkeypatch.delenv("GEGL_PATH", raising=False)
        else:
            monkeypatch.setenv("GEGL_PATH", user)
        Gegl.MODULE_PATHS.clear()
        gimp.get_pdb().procedures[name].plugin.do_create_procedure(name)
        assert Gegl.MODULE_PATHS == [""]
        assert os.environ.get("GEGL_PATH") == user


def _format(name):
    from gi.repository import Babl

    return Babl.format(name)


def test_the_report_has_every_case(report):
    names = [c["name"] for c in report["cases"]]
    assert len(names) == len(set(names)) and len(names) >= 1 + 18 + 1 + 2 + 11 + 1
    assert [c for c in report["cases"] if c["status"] == "harness"] == []


def test_progress_reaches_the_host_bar(gimp):
    import gimp_cases as cases

    gimp.PROGRESS.clear()
    image, layer, _, _ = cases.stains_image("U8_NON_LINEAR")
    status, message, _ = cases.run("patina-water-stains", image, layer, water_amount=20.0,
                                   color=cases.STAIN)
    assert status == "success", message
    kinds = [kind for kind, _ in gimp.PROGRESS]
    assert kinds[0] == "init" and kinds[-1] == "end"
    fractions = [v for kind, v in gimp.PROGRESS if kind == "update"]
    assert fractions[-1] == 1.0 and np.all(np.diff(fractions) >= 0) and len(fractions) > 3
    assert ("init", "Water Stains") in gimp.PROGRESS


def test_one_undo_step_takes_back_layer_and_selection(gimp):
    import gimp_cases as cases

    image, layer = cases.scribbled_image()
    image.select_rectangle(gimp.ChannelOps.REPLACE, 6, 4, 20, 10)
    before, steps = cases.state(image), image.mock_undo_steps()
    status, message, _ = cases.run("patina-segment", image, layer, method="ip",
                                   select_label=1, seed=cases.SEED)
    assert status == "success", message
    after = cases.state(image)
    assert [name for name, _ in after["layers"]] == ["scribbles", "Patina regions", "photo"]
    assert after["selection"] != before["selection"]
    assert image.mock_undo_steps() == steps + 1
    image.mock_undo()
    assert cases.state(image) == before


def test_interactive_run_shows_the_dialog_and_cancel_changes_nothing(gimp):
    import gimp_cases as cases
    from gi.repository import GimpUi

    image, layer, _, _ = cases.stains_image("U8_NON_LINEAR")
    before = cases.state(image)
    procedure = gimp.get_pdb().lookup_procedure("patina-water-stains")
    GimpUi.ANSWER = False  # the user presses Cancel
    try:
        status = _run_interactive(gimp, procedure, image, layer)
    finally:
        GimpUi.ANSWER = True
    assert status == "cancel"
    assert GimpUi.SHOWN[-1] == "Patina: Water Stains"
    assert cases.state(image) == before


def test_the_dialog_starts_the_session_process(gimp, tmp_path, monkeypatch):
    """Opening a dialog starts this GIMP's session process, which loads the methods while
    the user sets the parameters (issue 22: the first run's time); Cancel leaves it."""
    import socket

    import gimp_cases as cases
    from gi.repository import GimpUi

    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))  # no session process yet
    image, layer, _, _ = cases.stains_image("U8_NON_LINEAR")
    procedure = gimp.get_pdb().lookup_procedure("patina-segment")
    config = procedure.create_config()
    config.set_property("run-mode", gimp.RunMode.INTERACTIVE)
    config.set_property("image", image)
    config.set_core_object_array("drawables", [layer])
    GimpUi.ANSWER = False
    try:
        procedure.run(config)
        sockets = list(tmp_path.glob("patina-*/gimp-*.sock"))
        assert len(sockets) == 1
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
            client.connect(str(sockets[0]))  # it listens
    finally:
        GimpUi.ANSWER = True
        for sock in tmp_path.glob("patina-*/*.sock"):
            _end_bridge(sock)


def test_the_dialog_previews_the_job_and_cancel_leaves_the_image(gimp):
    """Water Stains' dialog (issue 22 point 3): a pane shows the stains over the photo,
    reduced (the core's preview of the same request), follows a changed argument and a
    source line drawn on the canvas while the dialog is open (GIMP's canvas stays live: the
    pane looks at the image every WATCH_MS), and Cancel leaves the image as it was (the
    preview never touches it)."""
    import gimp_cases as cases
    from gi.repository import GimpUi, GLib, Gtk

    from patina.hosts import collect, run_job

    image, layer, _, (source, _) = cases.stains_image("U8_NON_LINEAR")
    layers = cases.state(image)["layers"]
    procedure = gimp.get_pdb().lookup_procedure("patina-water-stains")
    config = procedure.create_config()
    config.set_property("run-mode", gimp.RunMode.INTERACTIVE)
    config.set_property("image", image)
    config.set_core_object_array("drawables", [layer])
    config.set_property("color", cases.color(cases.STAIN))
    plugin = type(procedure.plugin).run.__globals__  # the plug-in script's own names
    host = plugin["GimpHost"](image, layer)
    shown = []

    def core_preview(params):
        request = collect(JOBS["water_stains"], host, {"color": cases.STAIN, **params})
        request.preview = plugin["PREVIEW_SIDE"]
        return run_job(request).layers[0][1]

    def user(dialog):
        pane = next(w for w in dialog.get_content_area().children if isinstance(w, Gtk.Image))
        GLib.run_pending()  # as opened: the preview (and the first look at the image)
        shown.append(("opened", pane.pixbuf, core_preview({})))
        config.set_property("water-amount", 120.0)
        GLib.run_pending()
        shown.append(("a new value", pane.pixbuf, core_preview({"water_amount": 120.0})))
        GLib.run_pending()  # nothing changed: the pane stays
        assert pane.pixbuf is shown[-1][1]
        # a second source line drawn on the canvas, no argument changed: within a glance
        # (GLANCE_MS), before the next full look (WATCH_MS)
        quick = plugin["GLANCE_MS"]
        assert quick < plugin["WATCH_MS"]
        # a glance that meets an error of GIMP's (an item removed as it looked) goes on
        real = plugin["_glance"]

        def failing(image):
            raise GLib.Error("no such item")

        plugin["_glance"] = failing
        try:
            GLib.run_pending(longest=quick)
        finally:
            plugin["_glance"] = real
        cases.add_path(image, "source 2", [(x, y + 12) for x, y in source])
        GLib.run_pending(longest=quick)  # the glance sees it and reads the image
        GLib.run_pending(longest=quick)  # and the preview runs
        shown.append(("a source line drawn", pane.pixbuf,
                      core_preview({"water_amount": 120.0})))

    GimpUi.USER, GimpUi.ANSWER = user, False
    try:
        procedure.run(config)
    finally:
        GimpUi.USER, GimpUi.ANSWER = None, True
    assert GLib.run_pending() == 0  # the dialog has ended: nothing more runs
    for what, pixbuf, want in shown:
        assert (pixbuf.width, pixbuf.height) == (want.width, want.height), what
        # an image smaller than the pane previews at its own size
        assert (want.width, want.height) == (layer.get_width(), layer.get_height())
        assert pixbuf.data == want.data, what
    assert len({pixbuf.data for _, pixbuf, _ in shown}) == 3  # each change shows
    assert cases.state(image)["layers"] == layers  # no layer added, none changed


def test_a_glance_sees_a_moved_layer_a_new_path_and_paint(gimp):
    """The dialog preview's cue to read the image again (_glance, every GLANCE_MS): the same
    image glances the same; a layer moved, a path drawn and paint on the photograph each
    change it."""
    import gimp_cases as cases

    image, layer, _, (source, _) = cases.stains_image("U8_NON_LINEAR")
    strokes = cases.add_scribbles(image, [(4, 4, 12, 3, cases.RED)])
    procedure = gimp.get_pdb().lookup_procedure("patina-water-stains")
    glance = type(procedure.plugin).run.__globals__["_glance"]
    seen = [glance(image)]
    assert glance(image) == seen[0]
    strokes.set_offsets(3, 2)
    seen.append(glance(image))
    cases.add_path(image, "source 2", [(x, y + 12) for x, y in source])
    seen.append(glance(image))
    pixels = cases.read(layer)
    pixels[:, :, :3] = 1.0 - pixels[:, :, :3]
    cases.write(layer, pixels)
    seen.append(glance(image))
    assert len(set(seen)) == 4


def test_a_switch_greys_the_parameters_it_leaves_unused(gimp):
    """Reflection Matte's dialog: the water colour follows "Estimate the water colour" and
    the wave filter size "Flat water" (each greyed while its switch is on)."""
    import gimp_cases as cases
    from gi.repository import GimpUi

    image, layer, _, _ = cases.stains_image("U8_NON_LINEAR")
    procedure = gimp.get_pdb().lookup_procedure("patina-reflection-matte")
    GimpUi.ANSWER, GimpUi.BOUND[:] = False, []
    try:
        _run_interactive(gimp, procedure, image, layer)
    finally:
        GimpUi.ANSWER = True
    assert sorted(GimpUi.BOUND) == [
        ("Patina: Reflection Matte", "kernel", True, "flat", True),
        ("Patina: Reflection Matte", "transmission", True, "estimate-transmission", True)]


def test_bridge_mode_gives_the_core_result(gimp, plugin, tmp_path, monkeypatch):
    """In a GIMP whose Python lacks the core, jobs go to the Python in the plug-in's config."""
    import gimp_cases as cases

    # A GIMP with no session process yet: one already listening would be used as it is.
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    registered = dict(gimp.get_pdb().procedures)
    config_path = plugin / "patina-config.json"
    config = json.loads(config_path.read_text())
    # The same interpreter by another name: a bridge process of its own (sockets are per Python).
    other = Path(sys.executable).with_name("python3")
    assert other.exists() and str(other) != config["python"]
    try:
        gimp.get_pdb().procedures.clear()
        module = _load(plugin / "patina-gimp.py")
        module._imports_core = lambda version: False  # GIMP's Python cannot import the core
        config_path.write_text(json.dumps({**config, "python": str(other)}))
        image, layer = cases.scribbled_image()
        strokes = cases.scribbles_over(image, layer)
        found = cases.success_case(
            "recolor through the bridge", "patina-recolor", image, layer,
            lambda s: (patina.recolor(s, strokes, method="ip", seed=cases.SEED), None),
            layer_name="Patina recolored", method="ip", seed=cases.SEED)
        config_path.write_text(json.dumps({**config, "python": "/no/python"}))
        image, layer, _, _ = cases.stains_image("U8_NON_LINEAR")
        broken = cases.run("patina-water-stains", image, layer, water_amount=20.0,
                           color=cases.STAIN)
    finally:
        for sock in tmp_path.glob("patina-*/*.sock"):  # this test's bridge of the other Python
            _end_bridge(sock)
        config_path.write_text(json.dumps(config))
        gimp.get_pdb().procedures.clear()
        gimp.get_pdb().procedures.update(registered)
    assert found["status"] == "success", found
    assert found["max_difference"] <= found["tolerance"], found
    assert found["source_unchanged"] and found["layers_added"] == 1, found
    assert broken[0] == "calling-error"
    assert broken[1].startswith("cannot start the Patina bridge '/no/python'"), broken


def test_each_layer_and_path_a_job_reads_is_an_argument(gimp):
    """Layer and path arguments (none_ok: empty reads the one named as before), before the
    parameters, labelled with what empty means."""
    from patina.hosts import choices

    procedures = gimp.get_pdb().procedures
    for job in JOBS.values():
        procedure = procedures[procedure_name(job)]
        config = procedure.create_config()
        names = [property_name(c) for c in choices(job)]
        assert list(procedure.arguments)[:len(names)] == names, job.name
        for choice in choices(job):
            name = property_name(choice)
            assert procedure.arguments[name][0] == choice.kind
            assert procedure.labels[name] == choice.empty_label
            assert config.get_property(name) is None
    segment = procedures["patina-segment"]
    assert segment.labels["scribbles-layer"] == "Strokes layer (empty: the layer named scribbles)"
    stains = procedures["patina-water-stains"]
    assert [stains.labels[n] for n in ("source-path", "terminal-path", "mesh-path")] == [
        "Source path (empty: the paths named source...)",
        "Terminal path (empty: the paths named terminal...)",
        "Mesh path (empty: the path named mesh)"]
    with pytest.raises(TypeError, match="expected a Layer"):
        segment.create_config().set_property("scribbles-layer", "scribbles")


def test_a_chosen_layer_is_used_and_empty_is_the_named_one(gimp):
    """Two stroke layers: the chosen one's strokes make the regions whatever its name; left
    empty, the layer named scribbles does, as before the argument."""
    import gimp_cases as cases

    def regions(image, layer, **chosen):
        status, message, _ = cases.run("patina-segment", image, layer, method="ip",
                                       seed=cases.SEED, **chosen)
        assert status == "success", message
        new = image.get_layers()[image.get_layers().index(layer) - 1]
        found = cases.read(new, channels=4)
        image.remove_layer(new)
        return found

    image, layer = cases.scribbled_image()
    other = cases.add_scribbles(image, [(6, 4, 10, 3, cases.BLUE), (30, 24, 10, 4, cases.GREEN)])
    other.set_name("other strokes")
    named = next(la for la in image.get_layers() if la.get_name() == "scribbles")
    source = cases.read(layer)[..., :3]
    for strokes, chosen in ((named, {}), (named, {"scribbles_layer": None}),
                            (other, {"scribbles_layer": other})):
        want = patina.segment(source, cases.scribbles_over(image, layer, strokes.get_name()),
                              method="ip", seed=cases.SEED).label_image()
        got = regions(image, layer, **chosen)
        assert np.abs(got[..., :3] - want).max() <= 1 / 255 + 1e-6, (strokes.get_name(), chosen)


def test_the_report_has_the_chosen_input_cases(report):
    found = {c["name"]: c for c in report["cases"]}
    for name in ("segment with a chosen strokes layer", "water-stains with a chosen source path",
                 "weather with a chosen path"):
        assert found[name]["status"] == "success", found[name]
        assert found[name]["max_difference"] <= found[name]["tolerance"], found[name]
    assert found["segment with the photograph chosen as its strokes"]["status"] == "calling-error"


def test_the_dialog_has_a_combo_box_per_path_argument(gimp):
    """GIMP 3.0's dialog has no widget for a path argument: the plug-in's own combo boxes
    list the image's paths, "(by name)" first; the path picked there is the one the run reads."""
    import gimp_cases as cases
    from gi.repository import GimpUi

    image, layer, paths, drawn = cases.stains_image("U8_NON_LINEAR")
    ox, oy = layer.get_offsets()[1:]
    drip_points = [(ox + 10, oy + 6), (ox + 30, oy + 8)]
    drip = cases.add_path(image, "drip", drip_points)
    procedure = gimp.get_pdb().lookup_procedure("patina-water-stains")

    def pick(dialog):  # the user picks "drip" as the source path
        grid = dialog.get_content_area().children[0]  # above the parameters and the preview
        label, combo = grid.rows()[0]
        assert label.text == "Source path (empty: the paths named source...)"
        assert combo.items == [("", "(by name)")] + [(str(p.get_id()), p.get_name())
                                                    for p in image.get_paths()]
        assert combo.get_active_id() == ""
        combo.set_active_id(str(drip.get_id()))

    GimpUi.USER = pick
    try:
        status = _run_interactive(gimp, procedure, image, layer, water_amount=80.0,
                                  seed=cases.SEED, color=cases.STAIN)
    finally:
        GimpUi.USER = None
    dialog = GimpUi.DIALOGS[-1]
    assert [label.text for label, _ in dialog.get_content_area().children[0].rows()] == [
        "Source path (empty: the paths named source...)",
        "Terminal path (empty: the paths named terminal...)",
        "Mesh path (empty: the path named mesh)"]
    assert "source-path" not in dialog.filled and "water-amount" in dialog.filled
    assert status == "success"
    new = image.get_layers()[image.get_layers().index(layer) - 1]
    source = cases.read(layer)
    want, _ = cases.stains_reference(layer, (drip, paths[1]), (drip_points, drawn[1]))(source)
    got = cases.read(new, channels=4)
    assert cases.difference(got, cases.with_alpha(want[..., :3], want), "U8_NON_LINEAR") \
        <= 1 / 255 + 1e-6
    # the next run's dialog shows the last run's path
    GimpUi.ANSWER = False
    try:
        _run_interactive(gimp, procedure, image, layer, config=dialog.config)
    finally:
        GimpUi.ANSWER = True
    source_combo = GimpUi.DIALOGS[-1].get_content_area().children[0].rows()[0][1]
    assert source_combo.get_active_id() == str(drip.get_id())


def _run_interactive(gimp, procedure, image, layer, config=None, **params):
    """Run ``procedure`` as the menu does (its dialog first); the status's nick."""
    import gimp_cases as cases

    config = config or procedure.create_config()
    config.set_property("run-mode", gimp.RunMode.INTERACTIVE)
    config.set_property("image", image)
    config.set_core_object_array("drawables", [layer])
    for key, value in params.items():
        config.set_property(key.replace("_", "-"), cases.color(value) if key == "color" else value)
    return procedure.run(config).index(0).value_nick


def test_a_layer_chosen_from_another_image_is_refused(gimp):
    """GIMP's layer chooser offers every open image's layers: one of another image is named
    in the message, and nothing changes."""
    import gimp_cases as cases

    image, layer = cases.scribbled_image()
    other, _ = cases.scribbled_image()
    strokes = next(la for la in other.get_layers() if la.get_name() == "scribbles")
    found = cases.failure_case("segment with another image's strokes", "patina-segment", image,
                               layer, "the strokes layer chosen is 'scribbles' of another image",
                               scribbles_layer=strokes)
    assert found["status"] == "calling-error" and found["unchanged"], found
    assert found["expect"] in found["message"], found
