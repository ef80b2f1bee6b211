"""Tools > Patina in a real Krita 5.2.9 (Debian 13 root, Xvfb at 1280 x 800), driven from the
menu bar: each entry opens its job in the window's Patina docker, with no script error, in a
session started with a file, in one started without, and in a second window opened later.
"""

import json

import numpy as np
import pytest
from krita_host import install, run_krita
from PIL import Image
from root import Root, build

from patina.hosts import JOBS

PHOTO = "/tmp/patina-menu-photo.png"
CLICKS = ("segment", "reflection_matte", "water_stains")


@pytest.fixture(scope="module")
def menu_root():
    with Root(build()) as opened:
        opened.install_patina()
        opened.set_in_process(True)
        install(opened, "krita_menu")
        ramp = np.linspace(0, 255, 64 * 48 * 3).reshape(48, 64, 3).astype(np.uint8)
        Image.fromarray(ramp).save(opened.host_path(PHOTO))
        yield opened


@pytest.mark.parametrize("files", [(PHOTO,), ()], ids=["with a file", "without a file"])
def test_menu_opens_each_job_in_the_docker(menu_root, files):
    out = "/tmp/patina-krita-menu.json"
    menu_root.host_path(out).unlink(missing_ok=True)
    run = run_krita(menu_root, {"PATINA_KRITA_MENU": out}, timeout=300, files=files)
    path = menu_root.host_path(out)
    assert path.exists(), f"no report from Krita:\n{run.stdout[-2000:]}\n{run.stderr[-4000:]}"
    report = json.loads(path.read_text())
    assert report["errors"] == []
    assert report["documents"] == len(files)
    # Two windows (the first, then one opened later), each entry clicked in each.
    assert [w["job"] for w in report["windows"]] == list(CLICKS) * 2
    for clicked in report["windows"]:
        assert clicked["shown"] == clicked["job"], clicked
        assert clicked["visible"], clicked
        assert clicked["label"].endswith("..."), clicked
        assert clicked["status"] == "Patina runs inside Krita.", clicked  # no earlier outcome
        # The docker fits the screen: Krita's window stays the screen's size, Run is in view
        # and no field is squashed below its own minimum height (issue 22 point 2).
        assert clicked["window"][1] <= clicked["screen"][1], clicked
        assert clicked["run_bottom"] < clicked["screen"][1], clicked
        assert clicked["squashed"] == [], clicked
        # and fields are in view above the preview, the rest a scroll away, also in Krita's
        # default layout (more dockers beside it, a window smaller than the screen); the
        # jobs with no preview show all of theirs there
        assert clicked["fields_in_view"] >= 1, clicked
        if not JOBS[clicked["job"]].preview:
            assert clicked["fields_in_view"] >= min(2, clicked["fields"]), clicked
        # Help opens Patina's own page of the job (issue 22 point 5).
        assert [p.rsplit("/", 3)[-3:] for p in clicked["help"]] == [
            ["help", "en", f"{clicked['job']}.html"]], clicked
        assert clicked["help_title"] == JOBS[clicked["job"]].label, clicked
        # The preview pane shows for the jobs that have one (issue 22 point 3); the menu's
        # photo has no source line, so Water Stains' pane says what is missing.
        pane = clicked["preview"]
        assert pane["shown"] == bool(JOBS[clicked["job"]].preview), clicked
        if clicked["job"] == "water_stains":
            assert pane["size"] is None, clicked
            if files:  # the job's own message, naming the missing source line
                assert pane["text"].startswith("Preview: Water Stains"), clicked
                assert "source" in pane["text"], clicked
                # then a source line drawn on the canvas: the pane shows the stains
                assert pane["after_a_source_line"]["size"] == [64, 48], clicked
                # and Run: the progress bar while it runs, the outcome in the status line
                ran = pane["run"]
                assert ran["added"] == ["Patina water stains"], clicked
                assert ran["bar_while_running"] and all(ran["bar_while_running"]), clicked
                assert ran["status"] == "Water Stains: added Patina water stains", clicked
                assert ran["status_after"], clicked
            else:
                assert pane["text"] == "Preview: open an image.", clicked
    # A switch greys the field it leaves unused: the water colour while it is estimated,
    # the wave filter size for flat water (Reflection Matte's two switches flipped in turn).
    matte = [c for c in report["windows"] if c["job"] == "reflection_matte"]
    assert matte and all(c["greyed"] == [["Water colour"], ["Wave filter size (px, 0: from "
                                          "the waves)", "Water colour"], []] for c in matte), matte
    assert all(c["greyed"] == [[]] * len(c["greyed"]) for c in report["windows"]
               if c["job"] != "reflection_matte")
    # Each input the job reads has its combo box, "(by name)" first (nothing named here is
    # chosen at first), then the document's paint layers (or vector layers: none here).
    for clicked in report["windows"]:
        labels = [label for label, _, _ in clicked["choices"]]
        want = {"segment": ["Strokes layer"], "reflection_matte": ["Strokes layer"],
                "water_stains": ["Source path", "Terminal path", "Mesh path"]}[clicked["job"]]
        assert labels == want, clicked
        for label, items, current in clicked["choices"]:
            layers = clicked["paint_layers"] if label.endswith("layer") else []
            assert items == ["(by name)", *layers] and current == "(by name)", clicked
        # picking a layer makes the docker run with that layer (found again by its id)
        assert all(text == name for text, name in clicked["picked"]), clicked
        assert len(clicked["picked"]) == sum(len(items) - 1 for _, items, _ in clicked["choices"])
