"""GIMP with its user interface (Xvfb in the root): one Ctrl+Z takes back all a filter did."""

import json
import time

import pytest
from root import Root, build
from ui import gimp_ui

EDIT_MENU = ("59", "12")    # on the 1280 x 800 Xvfb display
UNDO_ITEM = ("158", "37")


@pytest.fixture(scope="module")
def root():
    with Root(build()) as opened:
        opened.install_patina()
        opened.set_in_process(True)
        yield opened


def test_one_undo_step_takes_back_layer_and_selection(root):
    out, ready = "/tmp/patina-ui-undo.json", "/tmp/patina-ui-ready"
    root.host_path(out).unlink(missing_ok=True)
    root.host_path("/tmp/patina-ui-undone").unlink(missing_ok=True)
    code = f"import gimp_ui; gimp_ui.undo_case('{out}', '{ready}')"
    with gimp_ui(root, code, ready) as on_display:
        # Edit > Undo (the first item: "Undo Segment by Scribbles"), clicked as a user would;
        # GIMP's welcome dialog has the keyboard focus, so no Ctrl+Z.
        on_display("xdotool", "mousemove", "--sync", *EDIT_MENU, "click", "1")
        time.sleep(1.5)
        on_display("xdotool", "mousemove", "--sync", *UNDO_ITEM, "click", "1")
        root.host_path("/tmp/patina-ui-undone").write_text("done")
        for _ in range(60):
            if root.host_path(out).exists():
                break
            time.sleep(0.5)
    report = json.loads(root.host_path(out).read_text())
    assert report["status"] == "success", report["message"]
    assert report["changed_by_run"] and report["selection_changed_by_run"]
    assert "Patina regions" in report["layers_after_run"]
    assert report["flag_seen"]
    assert report["restored_by_one_undo"], report["layers_after_undo"]
    assert "Patina regions" not in report["layers_after_undo"]
