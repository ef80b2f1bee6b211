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


def cases(report, kind):
    chosen = [c for c in report["cases"] if kind == ("mode" if "mode_probe" in c else
                                                     "failure" if "expect" in c else "success")]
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
        assert case["max_difference"] <= case["tolerance"], (case["name"], case["max_difference"])
        if "selection_difference" in case:
            assert case["selection_difference"] <= case["tolerance"], case["name"]
            assert case["selection_outside"] == 0.0, case["name"]
    assert procedures == {"patina-segment", "patina-colorize", "patina-recolor", "patina-tone",
                          "patina-water-stains"}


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
