"""Code run inside GIMP with its user interface (under Xvfb): one Edit > Undo per run of the
weathering and reflection procedures, clicked by ``test_gimp_undo.py`` with xdotool.

For each case in :data:`CASES` in turn: an image is built and shown (the only display), the
procedure runs, ``READY-i`` is written (``READY`` and ``UNDONE`` are the driver's paths); the
driver clicks Edit > Undo once and writes ``UNDONE-i``; the image's state (layers and their
bytes, paths, selection, parasites) is compared with the state before the run. The report
goes to ``out_path``.
"""

import json
import os
import time

import gimp_cases as cases
from gi.repository import Gimp


def _wait_for(path, seconds):
    end = time.time() + seconds
    while not os.path.exists(path) and time.time() < end:
        time.sleep(0.2)
    return os.path.exists(path)


def state(image):
    """What one undo must restore: :func:`gimp_cases.state` and the parasites."""
    return {**cases.state(image), "parasites": sorted(image.get_parasite_list())}


def _weather():
    image, layer, _ = cases.weathering_image()
    return image, layer, "patina-weather", {"amount": 0.8, "seed": cases.SEED}


def _deweather():
    image, layer, _ = cases.weathering_image()
    return image, layer, "patina-deweather", {"amount": 0.7, "geometric_details": False,
                                              "seed": cases.SEED}


def _brush():
    image, layer, _, _ = cases.brush_image()
    return image, layer, "patina-weathering-brush", {"amount": 0.9, "seed": cases.SEED}


def _transfer():
    image, layer, _, _ = cases.transfer_image()
    return image, layer, "patina-weathering-transfer", {"amount": 0.2, "seed": cases.SEED}


def _matte():
    image, layer, _ = cases.reflection_image()
    return image, layer, "patina-reflection-matte", {"flat": True}


def _composite():
    """Reflection Composite after a matte (which stays): the undo takes back the composite."""
    image, layer, _ = cases.reflection_image()
    status, message, _ = cases.run("patina-reflection-matte", image, layer, flat=True)
    assert status == "success", message
    cases.add_object(image, (60, 10))
    return image, layer, "patina-reflection-composite", {}


CASES = (_weather, _deweather, _brush, _transfer, _matte, _composite)


def undo_cases(out_path, ready, undone):
    report = []
    for i, build in enumerate(CASES):
        image, layer, procedure, params = build()
        display = Gimp.Display.new(image)
        Gimp.displays_flush()
        before, ids = state(image), cases.layer_ids(image)
        status, message, _ = cases.run(procedure, image, layer, **params)
        after = state(image)
        Gimp.displays_flush()
        with open(f"{ready}-{i}", "w") as f:
            f.write("ready")
        seen = _wait_for(f"{undone}-{i}", 60)
        end = time.time() + 30  # the driver has pressed Ctrl+Z once: until GIMP has undone it
        while not (back := cases.restored(image, ids, before, state)) and time.time() < end:
            time.sleep(0.2)
        report.append({
            "procedure": procedure, "status": status, "message": message, "flag_seen": seen,
            "layers_added": len(after["layers"]) - len(before["layers"]),
            "parasites_added": sorted(set(after["parasites"]) - set(before["parasites"])),
            "restored_by_one_undo": back,
            "layers_after_undo": [la.get_name() for la in image.get_layers()]})
        display.delete()  # the next image's display is the only one: Edit > Undo is its
        image.delete()
        Gimp.displays_flush()
    with open(out_path, "w") as f:
        json.dump(report, f, indent=1)
