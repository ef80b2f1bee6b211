"""The GIMP 3 plug-in inside a real GIMP 3.0 (Debian 13 root), in-process and through the bridge.

Run with ``make test-hosts`` (needs root: debootstrap, chroot, mount). Each mode
runs ``gimp_cases.py`` once in ``gimp-console-3.0``; the tests check its report.
"""

import json

import pytest
from root import GIMP_PLUGINS, PATINA, Root, build

MODES = ("in-process", "bridge")


@pytest.fixture(scope="session")
def root():
    with Root(build()) as opened:
        opened.install_patina()
        yield opened


@pytest.fixture(scope="session", params=MODES)
def report(request, root):
    mode = request.param
    root.set_in_process(mode == "in-process")
    out = f"/tmp/patina-gimp-{mode}.json"
    root.host_path(out).unlink(missing_ok=True)
    code = (f"import sys; sys.path.insert(0, '{PATINA}/tests/hosts'); import gimp_cases; "
            f"gimp_cases.main('{out}', '{mode}')")
    run = root.gimp_batch(code, timeout=1200)
    path = root.host_path(out)
    assert path.exists(), f"no report from GIMP:\n{run.stdout[-3000:]}\n{run.stderr[-6000:]}"
    data = json.loads(path.read_text())
    data["log"] = run.stdout + run.stderr
    return data


def kind_of(case):
    return ("mode" if "mode_probe" in case else "failure" if "expect" in case else
            "reflection" if "reflection" in case else
            "probe" if "probe" in case else "flatten" if "flatten" in case["name"] else
            "session" if "session" in case else
            "success")


def cases(report, kind):
    chosen = [c for c in report["cases"] if kind_of(c) == kind]
    assert chosen
    return chosen


def test_no_harness_errors_and_clean_log(report):
    assert [c["message"] for c in report["cases"] if c["status"] == "harness"] == []
    assert "inconsistent state" not in report["log"]   # undo groups closed
    assert "Traceback" not in report["log"]
    assert "harness error" not in report["log"]


def test_plugin_mode(root, report):
    python = root.run("python3", "-c", "import patina.hosts", check=False)
    assert (python.returncode == 0) == (report["mode"] == "in-process")
    doctor = root.run(f"{PATINA}/venv/bin/python", "-m", "patina", "doctor").stdout
    assert f"{GIMP_PLUGINS}/patina-gimp/patina-gimp.py (GIMP will find it)" in doctor
    expected = "in-process (" if report["mode"] == "in-process" else "bridge through"
    assert "gimp mode" in doctor and expected in doctor
    # the plug-in really runs the mode: a broken bridge Python fails only the bridge mode
    (probe,) = cases(report, "mode")
    if report["mode"] == "in-process":
        assert probe["status"] == "success", probe["message"]
    else:
        assert probe["status"] == "calling-error"
        assert "cannot start the Patina bridge '/nonexistent/python3'" in probe["message"]


def test_results_equal_the_core(report):
    procedures = set()
    for case in cases(report, "success"):
        assert case["status"] == "success", (case["name"], case["message"])
        procedures.add(case["procedure"])
        assert case["layers_added"] == 1, case["name"]
        assert case["new_layer"] == case["expected_name"], case["name"]
        assert case["above_source"] and case["same_parent"], case["name"]
        assert case["offsets_match"] and case["size_match"], case["name"]
        assert case["source_unchanged"], case["name"]
        assert case["source_selected"], case["name"]  # Filters > Repeat runs on the photograph
        assert case["max_difference"] <= case["tolerance"], (case["name"], case["max_difference"])
        if "selection_difference" in case:
            assert case["selection_difference"] <= case["tolerance"], case["name"]
            assert case["selection_outside"] == 0.0, case["name"]
    assert procedures == {"patina-segment", "patina-colorize", "patina-recolor", "patina-tone",
                          "patina-water-stains", "patina-weather", "patina-deweather",
                          "patina-weathering-brush", "patina-weathering-transfer"}


def test_every_precision(report):
    done = {c["precision"] for c in cases(report, "success") if c["status"] == "success"}
    if report["mode"] == "in-process":
        assert len({p for p in done if p}) == 18
    else:
        assert {"U8_NON_LINEAR", "U16_LINEAR", "FLOAT_PERCEPTUAL"} <= done


def test_bad_inputs_fail_cleanly(report):
    for case in cases(report, "failure"):
        assert case["status"] == "calling-error", (case["name"], case["status"], case["message"])
        assert case["expect"] in case["message"], (case["name"], case["message"])
        assert case["unchanged"], case["name"]


def test_every_role_and_output_kind_through_the_plugin(report):
    """The probe job (tests/hosts/probe_job.py): point pair, mask layer, layers by prefix and a
    file input; a multiply layer at half opacity in linear light, the selection, a file."""
    (probe,) = cases(report, "probe")
    assert probe["status"] == "success", probe["message"]
    assert probe["layer_name"] == "Patina probe"
    assert (probe["layer_mode"], probe["opacity"]) == ("multiply", 50.0)
    assert probe["composite_space"] == probe["blend_space"] == "rgb-linear"
    assert probe["layer_difference"] <= 1 / 255 + 1e-6
    assert probe["selection_difference"] <= 1 / 255 + 1e-6
    assert probe["flatten_difference"] <= 2 / 255, probe["flatten_difference"]
    notes = probe["notes"]
    assert notes["runs"] == 1 and notes["pair"] == probe["expected_pair"]
    assert abs(notes["brush_sum"] - probe["expected_brush_sum"]) <= 1e-3 * notes["brush_sum"]
    assert [(o["name"], o["offset"], o["shape"]) for o in notes["objects"]] == \
        [(o["name"], o["offset"], o["shape"]) for o in probe["expected_objects"]]
    for got, want in zip(notes["objects"], probe["expected_objects"], strict=True):
        assert abs(got["mean"] - want["mean"]) <= 1 / 255
    # saved as XCF and opened again, the next run finds the notes it left
    assert probe["reopened_status"] == "success", probe["reopened_message"]
    assert probe["reopened_notes"]["runs"] == 2


def test_stains_layer_renders_as_the_cli_composite(report):
    """GIMP's flattened stack equals `patina stains --out` within 2/255 (8 bits), with the
    layer set up as the job declares (normal now; multiply when the model says so)."""
    (case,) = cases(report, "flatten")
    assert case["status"] == "success", case["message"]
    assert case["layer_mode"] == {"normal": "normal", "multiply": "multiply"}[case["blend"]]
    assert case["composite_space"] == {"perceptual": "rgb-perceptual",
                                       "linear": "rgb-linear"}[case["space"]]
    assert case["stain_max"] > 0.05  # there is a stain to see
    assert case["flatten_difference"] <= 2 / 255, case["flatten_difference"]


def test_segment_again_goes_on_from_the_session(report):
    """Segment again after an added stroke of a new label and after erasing it (the session's
    Propagator.update, with a label more and one fewer) gives the regions of a fresh fit on
    the same strokes, within the propagation tests' update tolerance."""
    (case,) = cases(report, "session")
    runs = case["runs"]
    assert [r["edit"] for r in runs] == ["first", "added", "removed"], case
    assert all(r["status"] == "success" for r in runs), case
    assert case["regions_layers"] == 3
    for r in runs[1:]:
        assert r["agreement"] >= 0.95, r


def test_reflection_jobs(report):
    """Reflection Matte adds alpha, reflection and water colour and keeps the matte with the
    image; Reflection Composite reads it (again after a move, and after save and reopen)."""
    (case,) = cases(report, "reflection")
    assert case["status"] == "success", case["message"]
    assert case["new_layers"] == ["Patina reflection", "Patina reflection alpha",
                                  "Patina transmission"]
    assert case["layers_added"] == 3 and case["kept"]
    assert case["source_unchanged"] and case["source_unchanged_after"]
    assert case["alpha_difference"] <= 1 / 255 + 1e-6
    assert case["composite_status"] == "success", case["composite_message"]
    assert max(case["composite_differences"]) <= 1 / 255 + 1e-6, case["composite_differences"]
    assert case["reopened_status"] == "success", case["reopened_message"]


def test_weathering_brush_runs_again_from_the_session(report):
    """Two Weathering Brush runs on the same layer, selection and points: both equal the core
    (test_results_equal_the_core); the times are reported for the benchmark's figure."""
    runs = [c for c in cases(report, "success") if c["name"].startswith("weathering brush")]
    assert [c["status"] for c in runs] == ["success", "success"], runs
    print(f"{report['mode']}: weathering brush {runs[0]['seconds']} s, then "
          f"{runs[1]['seconds']} s")
