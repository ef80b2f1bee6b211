"""GIMP with its user interface (Xvfb in the root): undo and cancel as a user does them.

The driver polls on state and finds what it presses from what the screen shows
(``ui.py``): Ctrl+Z in the focused image window, and the Cancel button that appears
in the status bar while the filter runs.
"""

import json
import os
import time

import numpy as np
import pytest
from root import VENV_PYTHON, Root, build
from ui import GIMP_LOG, gimp_ui, poll, proc_stat

from patina import hosts

GO = "/tmp/patina-ui-go"  # tells cancel_case to start the run
#: A folder in the root for the dialogs' screenshots, when set (for a look at them).
SHOTS = os.environ.get("PATINA_GIMP_DIALOG_SHOTS")


def _shot(display, name):
    """A screenshot of the display as ``name``.png in :data:`SHOTS`, when it is set."""
    if SHOTS:
        display.run("scrot", "-o", f"{SHOTS}/{name}.png")


def _log_tail(root):
    """The end of GIMP's log of the run (for a failure's message)."""
    return root.host_path(GIMP_LOG).read_text(errors="replace")[-4000:]


def _clean_log(root):
    """GIMP's log of the run, which must hold no Python traceback."""
    log = root.host_path(GIMP_LOG).read_text(errors="replace")
    assert "Traceback" not in log, log[-4000:]
    return log


@pytest.fixture(scope="module")
def root():
    with Root(build()) as opened:
        opened.install_patina()
        opened.set_in_process(True)
        yield opened


def test_one_undo_step_takes_back_layer_and_selection(root):
    out, ready = "/tmp/patina-ui-undo.json", "/tmp/patina-ui-ready"
    root.host_path(out).unlink(missing_ok=True)
    code = f"import gimp_ui; gimp_ui.undo_case('{out}', '{ready}')"
    with gimp_ui(root, code, ready) as display:
        display.key(display.window(), "ctrl+z")  # once: GIMP's Edit > Undo shortcut
        assert poll(root.host_path(out).exists, 90), "no report from GIMP:\n" + _log_tail(root)
    report = json.loads(root.host_path(out).read_text())
    assert report["status"] == "success", report["message"]
    assert report["changed_by_run"] and report["selection_changed_by_run"]
    assert "Patina regions" in report["layers_after_run"]
    assert report["restored_by_one_undo"], report["layers_after_undo"]
    assert "Patina regions" not in report["layers_after_undo"]


def _processes(root, pattern):
    """Process ids in the root whose command line matches ``pattern``."""
    return root.run("pgrep", "-f", pattern, check=False).stdout.split()


def _socket_of(root, pattern):
    """The ``--socket`` path of the session process matching ``pattern``."""
    line = root.run("pgrep", "-af", pattern).stdout.split("\n")[0].split()
    return line[line.index("--socket") + 1]


def _parent(pid):
    """The parent process id of ``pid`` ("" once it has gone)."""
    fields = proc_stat(pid)
    return "" if fields is None else fields[1]


def _cpu_seconds(pid):
    """User + system CPU time of a process so far (0 once it has gone)."""
    fields = proc_stat(pid)
    if fields is None:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.parametrize("mode", ["in-process", "bridge"])
def test_cancel_in_the_status_bar_stops_the_work(root, mode):
    """GIMP ends the plug-in's process; the session process it talked to stops the job (its
    progress callback raises Cancelled), GIMP reports the run cancelled, the image is as it
    was, and the session process stays (idle) for the next run."""
    out, ready = f"/tmp/patina-ui-cancel-{mode}.json", "/tmp/patina-ui-ready"
    root.host_path(out).unlink(missing_ok=True)
    root.host_path(GO).unlink(missing_ok=True)
    root.set_in_process(mode == "in-process")
    worker, session = "patina-gimp.py", "patina.hosts.server --serve --socket"
    code = f"import gimp_ui; gimp_ui.cancel_case('{out}', '{ready}', '{GO}')"
    try:
        with gimp_ui(root, code, ready) as display:
            window = display.window()
            idle = display.settled()  # the status bar before the run
            root.host_path(GO).write_text("go")

            def at_work():  # this GIMP's session process is at work (started, learning)
                workers = _processes(root, worker)
                if not workers:  # the session process of an earlier GIMP may still be ending
                    return None
                mine = f"patina.hosts.server --serve --socket .* --parent {_parent(workers[0])}"
                servers = _processes(root, mine)
                return mine if any(_cpu_seconds(pid) > 1.0 for pid in servers) else None

            session = poll(at_work, 120, every=0.5)
            assert session, f"no {worker} or {session} at work"
            button = poll(lambda: display.new_button(idle, window), 30)
            assert button, "no Cancel in the status bar while the filter runs"
            display.click(*button)
            ended = poll(lambda: root.host_path(out).exists() and not _processes(root, worker),
                         60)
            assert ended, f"{worker} still running after Cancel"

            def idle_session():  # having stopped the job, the session process waits, idle
                before = {pid: _cpu_seconds(pid) for pid in _processes(root, session)}
                time.sleep(2.0)
                busy = [_cpu_seconds(pid) - b for pid, b in before.items()]
                return bool(before) and max(busy) < 0.3

            stopped = poll(idle_session, 60, every=0)
            log = root.host_path(_socket_of(root, session)).with_suffix(".log").read_text(
                errors="replace")
    finally:
        root.set_in_process(True)
    report = json.loads(root.host_path(out).read_text())
    assert report["status"] == "cancel", report
    assert report["unchanged"], report
    assert stopped, "the session process is still at work (or gone) after Cancel"
    assert "Segment by Scribbles was cancelled" in log, log[-2000:]  # its progress raised


def test_a_dialog_with_switches_opens(root):
    """Reflection Matte's dialog binds its water colour and wave filter size to their
    switches (GimpUi.ProcedureDialog.set_sensitive) and opens; Escape cancels it."""
    ready = "/tmp/patina-ui-ready"
    code = f"import gimp_ui; gimp_ui.dialog_case('{ready}', 'patina-reflection-matte')"
    with gimp_ui(root, code, ready) as display:
        dialog = display.window("Patina: Reflection Matte", timeout=90)
        if SHOTS:
            display.settled()
        _shot(display, "patina-reflection-matte")
        display.key(dialog, "Escape")
    _clean_log(root)


@pytest.mark.parametrize("procedure, title", [
    ("patina-segment", "Patina: Segment by Scribbles"),
    ("patina-water-stains", "Patina: Water Stains")])
def test_a_dialog_shows_the_layers_and_paths_it_reads(root, procedure, title):
    """Segment's dialog has a layer chooser for its strokes (GIMP's procedure dialog makes a
    DrawableChooser for the layer argument); Water Stains' has its path combo boxes (GIMP
    3.0 has no widget for a path argument); GIMP made a widget for every argument the
    plug-in's dialog asked for (screenshots: :data:`SHOTS`)."""
    ready, widgets = "/tmp/patina-ui-ready", "/tmp/patina-ui-widgets.json"
    root.host_path(widgets).unlink(missing_ok=True)
    code = f"import gimp_ui; gimp_ui.dialog_case('{ready}', '{procedure}', '{widgets}')"
    with gimp_ui(root, code, ready) as display:
        dialog = display.window(title, timeout=90)
        display.settled()
        _shot(display, procedure)
        display.key(dialog, "Escape")
    log = _clean_log(root)
    assert "non supported type" not in log, log[-4000:]
    found = json.loads(root.host_path(widgets).read_text())
    if procedure == "patina-segment":
        assert found == {"scribbles-layer": "DrawableChooser"}


RECORDER = "/tmp/patina-open-url"
OPENED = "/tmp/patina-opened-url"


def test_help_opens_patinas_page_of_the_filter(root):
    """F1 in Segment's dialog opens Patina's page of Segment (the plug-in's help domain),
    not "The GIMP user manual is not installed": GIMP's help system hands the page to the
    desktop's browser, here a recorder set as the default for HTML."""
    recorder = root.host_path(RECORDER)
    recorder.write_text(f"#!/bin/sh\necho \"$1\" > {OPENED}\n")
    recorder.chmod(0o755)
    apps = root.host_path("/root/.local/share/applications")
    apps.mkdir(parents=True, exist_ok=True)
    (apps / "patina-recorder.desktop").write_text(
        "[Desktop Entry]\nType=Application\nName=Recorder\n"
        f"Exec={RECORDER} %u\nMimeType=text/html;x-scheme-handler/file;\n")
    mimeapps = root.host_path("/root/.config/mimeapps.list")
    mimeapps.parent.mkdir(parents=True, exist_ok=True)
    mimeapps.write_text("[Default Applications]\ntext/html=patina-recorder.desktop\n"
                        "x-scheme-handler/file=patina-recorder.desktop\n")
    opened = root.host_path(OPENED)
    opened.unlink(missing_ok=True)
    ready = "/tmp/patina-ui-ready"
    code = f"import gimp_ui; gimp_ui.dialog_case('{ready}', 'patina-segment')"
    try:
        with gimp_ui(root, code, ready, gimprc="(help-browser web-browser)\n") as display:
            dialog = display.window("Patina: Segment by Scribbles", timeout=90)
            display.key(dialog, "F1")
            found = poll(opened.exists, 60)
            display.key(dialog, "Escape")
    finally:
        for path in (recorder, apps / "patina-recorder.desktop", mimeapps):
            path.unlink(missing_ok=True)
    assert found, _log_tail(root)
    url = opened.read_text().strip()
    assert url.endswith("/patina-gimp/help/en/segment.html"), url
    page = root.host_path(url.removeprefix("file://")).read_text(encoding="utf-8")
    assert "<h1>Segment by Scribbles</h1>" in page


def test_the_dialog_previews_and_follows_a_changed_argument(root):
    """Water Stains' dialog (issue 22 point 3): its preview pane fills once the session
    process runs (the dialog, which stays on the 1280 x 800 screen, shows a photograph); the
    keyboard changes an argument and the pane follows; a stroke painted on the photograph on
    GIMP's canvas, the dialog open, shows in the pane too; Escape leaves the image."""
    ready = "/tmp/patina-ui-ready"
    code = f"import gimp_ui; gimp_ui.dialog_case('{ready}', 'patina-water-stains')"
    with gimp_ui(root, code, ready) as display:
        dialog = display.window("Patina: Water Stains", timeout=90)
        # (not the dialog's growth: the pane may fill before the dialog is first seen)
        assert poll(lambda: display.shows_photograph(dialog), 90), \
            "no preview shown:\n" + _log_tail(root)
        width = display.geometry(dialog)[2]
        display.run("xdotool", "windowmove", dialog, str(1280 - width), "0")  # the canvas free
        x, y, w, h = display.geometry(dialog)
        assert y + h <= 800, (x, y, w, h)

        def pane_changed(before, share):
            """Whether ``share`` of the dialog's pixels change (within 30 s)."""
            return poll(lambda: np.mean(np.abs(
                display.settled()[y:y + h, x:x + w].astype(int) - before).max(axis=2) > 24)
                > share, 30)

        before = display.settled()[y:y + h, x:x + w]
        # Tab goes from the dialog's start through the source, terminal and mesh path combos
        # to Water amount (its text selected), where a new value is typed.
        display.key(dialog, "Tab", "Tab", "Tab", "Tab")
        display.run("xdotool", "type", "4000")
        display.key(dialog, "Tab")
        changed = pane_changed(before, 0.01)
        # A black stroke across the photograph with GIMP's paintbrush (the active tool) on
        # the canvas left of the dialog; no argument changes.
        before = display.settled()[y:y + h, x:x + w]
        row = 320
        display.run("xdotool", "mousemove", "--sync", "250", str(row), "mousedown", "1")
        for at in range(250, min(x - 20, 640), 15):
            display.run("xdotool", "mousemove", "--sync", str(at), str(row))
        display.run("xdotool", "mouseup", "1")
        # the stroke, 51 px wide on the 640 px photograph, is a fifth as wide in the pane:
        # some 0.8 % of the dialog
        painted = pane_changed(before, 0.003)
        _shot(display, "painted")
        display.key(dialog, "Escape")
    _clean_log(root)
    assert changed, "the preview did not follow the change"
    assert painted, "the preview did not follow the stroke painted on the canvas"


def _open_from_menu(display, place):
    """Filters > Patina's entry ``place`` (0: the first) chosen from the keyboard: Alt+R
    opens Filters, Up wraps to its last entry, Patina, Right opens it."""
    display.key(display.window(), "alt+r")
    display.run("xdotool", "key", "Up", "Right", *["Down"] * place, "Return")


def test_repeat_runs_on_the_photograph_again(root):
    """Segment from Filters > Patina (OK in its dialog), then Filters > Repeat Last (Ctrl+F,
    issue 22 point 4): the second run segments the photograph again, not the regions layer
    the first one added: two regions layers, the same labels, each at GIMP's overlay
    opacity, the photograph still the selected layer."""
    ready, first, out = "/tmp/patina-ui-ready", "/tmp/patina-ui-first", "/tmp/patina-ui-repeat"
    for path in (first, out):
        root.host_path(path).unlink(missing_ok=True)
    code = f"import gimp_ui; gimp_ui.repeat_case('{out}', '{ready}', '{first}')"
    with gimp_ui(root, code, ready) as display:
        _open_from_menu(display, list(hosts.JOBS).index("segment"))
        dialog = display.window("^Patina: Segment by Scribbles", timeout=90)
        display.key(dialog, "alt+o")  # OK
        assert poll(root.host_path(first).exists, 240), "the first run added no layer"
        display.key(display.window(), "ctrl+f")
        assert poll(root.host_path(out).exists, 300), "no report after Repeat"
    report = json.loads(root.host_path(out).read_text())
    assert report["added"] == ["Patina regions", "Patina regions #1"], report
    assert report["same_pixels"], report
    assert report["selected"] == ["photo"], report
    assert all(opacity < 100 for opacity in report["opacities"]), report


def test_the_menu_lists_the_filters_by_task(root):
    """Filters > Patina, driven from the keyboard (:func:`_open_from_menu`): its n-th entry
    opens the dialog of the n-th job of ``hosts.JOBS``, the order Krita's Tools > Patina has
    (issue 22 point 5: one menu order, by task, in both hosts; GIMP by itself sorts a menu's
    entries by name)."""
    ready = "/tmp/patina-ui-ready"
    labels = json.loads(root.run(VENV_PYTHON, "-c", "import json, patina.hosts as h; "
                                 "print(json.dumps([j.label for j in h.JOBS.values()]))"
                                 ).stdout)
    opened = []
    with gimp_ui(root, f"import gimp_ui; gimp_ui.menu_case('{ready}')", ready) as display:
        for place in range(len(labels)):
            _open_from_menu(display, place)
            dialog = display.window("^Patina: ", timeout=90)
            opened.append(display.run("xdotool", "getwindowname", dialog).strip())
            display.key(dialog, "Escape")
            poll(lambda: not display.run("xdotool", "search", "--onlyvisible", "--name",
                                         "^Patina: ", check=False).split(), 30)
    assert opened == [f"Patina: {label}" for label in labels]
