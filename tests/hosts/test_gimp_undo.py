"""One Edit > Undo takes back a run of each weathering and reflection procedure, in real GIMP
with its user interface (Xvfb in the root), pressed as a user would: Ctrl+Z in the focused
image window (``gimp_undo.py``, ``ui.py``)."""

import json

import pytest
from root import Root, build
from ui import GIMP_LOG, gimp_ui, poll

OUT = "/tmp/patina-undo.json"
READY, UNDONE = "/tmp/patina-undo-ready", "/tmp/patina-undo-undone"


@pytest.fixture(scope="module", params=["in-process", "bridge"])
def report(request):
    with Root(build()) as root:
        root.install_patina()
        root.set_in_process(request.param == "in-process")
        out = root.host_path(OUT)
        out.unlink(missing_ok=True)
        for flag in root.host_path("/tmp").glob("patina-undo-*-*"):
            flag.unlink()
        code = f"import gimp_undo; gimp_undo.undo_cases('{OUT}', '{READY}', '{UNDONE}')"
        try:
            with gimp_ui(root, code, f"{READY}-0", timeout=300) as display:
                for i in range(20):  # each case GIMP makes ready, until the report is there
                    ready = root.host_path(f"{READY}-{i}")
                    poll(lambda ready=ready: ready.exists() or out.exists(), 120, every=0.5)
                    if not ready.exists():
                        break
                    display.settled()  # the display has drawn the new layers
                    display.key(display.window(), "ctrl+z")  # once: Edit > Undo's shortcut
                    root.host_path(f"{UNDONE}-{i}").write_text("done")
                assert poll(out.exists, 60, every=0.5), "no report from GIMP:\n" + \
                    root.host_path(GIMP_LOG).read_text(errors="replace")[-4000:]
            yield {"mode": request.param, "cases": json.loads(out.read_text())}
        finally:
            root.set_in_process(True)


#: New layers (and kept files) of each procedure's run.
EXPECTED = {"patina-weather": (1, []), "patina-deweather": (1, []),
            "patina-weathering-brush": (1, []),
            "patina-weathering-transfer": (1, []),
            "patina-reflection-matte": (3, ["patina-reflection matte"]),
            "patina-reflection-composite": (1, [])}


def test_one_undo_takes_back_each_run(report):
    assert [c["procedure"] for c in report["cases"]] == list(EXPECTED)
    for case in report["cases"]:
        layers, parasites = EXPECTED[case["procedure"]]
        assert case["status"] == "success", (case["procedure"], case["message"])
        assert (case["layers_added"], case["parasites_added"]) == (layers, parasites), case
        assert case["flag_seen"], case["procedure"]
        assert case["restored_by_one_undo"], (case["procedure"], case["layers_after_undo"])
