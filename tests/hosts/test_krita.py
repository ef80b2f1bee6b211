"""The Krita 5.2 plug-in inside a real Krita 5.2.9 (Debian 13 root), in-process and bridge.

Run with ``make test-hosts``. Each mode starts Krita once under Xvfb with a
startup extension running ``krita_cases.py``; ``krita_reference.py`` adds the
core's output on the same inputs (in the root's Python); the tests check the report.
"""

import json

import pytest
from krita_host import KRITARC, PYKRITA, install, run_krita
from root import PATINA, VENV_PYTHON, Root, build

from patina import hosts

MODES = ("in-process", "bridge")
JOBS = {"segment", "colorize", "recolor", "tone", "water_stains", "weather", "deweather",
        "weathering_brush", "weathering_transfer", "reflection_matte", "reflection_composite"}
#: Layers each job adds (the others: one), in a group layer when several.
LAYERS = {"reflection_matte": 3}
#: Jobs whose layer is an edit of the photograph: it must differ from it.
EDITS = {"weather", "deweather", "weathering_brush", "weathering_transfer",
         "reflection_composite"}
STEP = {"U8": 1 / 255, "U16": 1 / 255, "F16": 1 / 255, "F32": 1 / 255}


@pytest.fixture(scope="session")
def krita_root():
    with Root(build()) as opened:
        opened.install_patina()
        install(opened, "krita_cases")
        yield opened


@pytest.fixture(scope="session", params=MODES)
def report(request, krita_root):
    root, mode = krita_root, request.param
    root.set_in_process(mode == "in-process")
    out = f"/tmp/patina-krita-{mode}"
    folder = root.host_path(out)
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.iterdir():
        old.unlink()
    config = f"{out}/config.json"
    groups = ["propagation", "stains", "probe", "failures", "undo", "weathering", "reflection"]
    root.host_path(config).write_text(json.dumps({"out": out, "mode": mode, "groups": groups}))
    run = run_krita(root, {"PATINA_KRITA_CASES": config})
    path = root.host_path(f"{out}/report.json")
    assert path.exists(), f"no report from Krita:\n{run.stdout[-3000:]}\n{run.stderr[-6000:]}"
    root.run(VENV_PYTHON, f"{PATINA}/tests/hosts/krita_reference.py", f"{out}/report.json")
    data = json.loads(path.read_text())
    data["log"] = run.stdout + run.stderr
    return data


def test_installed_and_enabled(krita_root):
    kritarc = krita_root.host_path(KRITARC).read_text()
    assert "[python]" in kritarc and "enable_patina_krita=true" in kritarc
    assert krita_root.host_path(f"{PYKRITA}/patina_krita.desktop").is_file()
    assert krita_root.host_path(f"{PYKRITA}/patina_krita/patina_hosts/jobs.py").is_file()


def test_actions_menu_and_docker_come_from_the_jobs(report):
    """One action patina_<job> per job (the probe job too), all in Tools > Patina in the order
    of ``hosts.JOBS`` (by task, as GIMP's Filters > Patina: test_gimp_ui), and the docker
    offers every job with one field per parameter."""
    in_order = [f"patina_{name}" for name in report["docker_jobs"]]
    assert set(report["docker_jobs"]) >= JOBS | {"probe"}
    assert report["docker_jobs"][:len(hosts.JOBS)] == list(hosts.JOBS)
    assert report["actions"] == sorted(in_order) and report["menu"] == in_order
    assert report["docker_fields"]["water_stains"] == sorted(
        ["water_amount", "particle_size", "absorptivity", "roughness", "deposition_amount",
         "resolvability", "color", "seed"])


def test_mode_and_clean_run(report, request):
    assert report["harness"] == []
    assert report["mode"] == request.node.callspec.params["report"]
    assert "Traceback" not in report["log"], report["log"][-3000:]


def test_bridge_mode_starts_one_bridge_for_jobs_and_shapes(report):
    """Issue 8: every job, the ones with vector shapes too, goes to one kept ``--serve``
    bridge for Krita's session; in-process mode starts none."""
    if report["mode"] == "in-process":
        assert report["bridges_started"] == []
    else:
        assert report["bridges_started"] == [["-m", "patina.hosts.server", "--serve"]]


def test_results_equal_the_core(report):
    done = {}
    for case in [c for c in report["cases"]
                 if "expect" not in c and c["status"] not in ("undo", "probe")]:
        assert case["status"] == "success", (case["name"], case.get("message"),
                                             case.get("trace"))
        done.setdefault(case["job"], []).append(case["depth"])
        assert case["layers_added"] == 1 and case["above_source"], case["name"]
        assert len(case["added"]) == LAYERS.get(case["job"], 1), case["name"]
        assert case["source_conversion"] <= 1 / 255, case["name"]  # Krita's and ours agree
        if case["job"] in EDITS:
            assert case["change"] > 0.05, (case["name"], case["change"])
        assert case["source_unchanged"], case["name"]
        assert case["result_depth"] == case["depth"], case["name"]
        assert case["max_difference"] <= STEP[case["depth"]] + 1e-6, (case["name"],
                                                                      case["max_difference"])
        if "selection_difference" in case:
            assert case["selection_difference"] <= 1 / 255 + 1e-6, case["name"]
    assert set(done) == JOBS
    assert set(done["recolor"]) == {"U8", "U16", "F16", "F32"}
    assert set(done["weather"]) == {"U8", "U16"} and done["deweather"] == ["F32"]


def test_stains_layer_flattens_like_the_cli(report):
    """Point 9: Krita's own rendering of the stack equals `patina stains --out` (sRGB documents)."""
    (case,) = [c for c in report["cases"] if c["name"].startswith("water-stains 144")]
    output = hosts.JOBS["water_stains"].output(case["added"][0])
    assert case["blending"] == output.blend and case["opacity"] == round(255 * output.opacity)
    assert case["flattened_difference"] <= 2 / 255, case["flattened_difference"]


def test_every_role_and_output_kind_through_the_probe_job(report):
    """point_pair from a vector layer, mask_layer, layers_by_prefix with offsets, a file kept
    as an annotation and read back, a multiply layer at half opacity, the selection."""
    (case,) = [c for c in report["cases"] if c["name"] == "probe"]
    assert case["status"] == "probe", case.get("message")
    first, second = case["notes"]
    assert [first["runs"], second["runs"]] == [1, 2]
    assert first["pair"] == [[5.0, 6.0], [40.0, 20.0]]
    assert first["brush_sum"] == 200.0
    ((piece,),) = [first["objects"]]
    assert piece["name"] == "object 1" and piece["offset"] == [30, 4]
    assert piece["shape"] == [5, 6, 4]
    assert case["blending"] == "multiply" and case["opacity"] == 128
    assert case["max_difference"] <= 1 / 255 + 1e-6
    assert case["selection_difference"] <= 1 / 255 + 1e-6


def test_bad_inputs_give_a_message_and_change_nothing(report):
    failures = [c for c in report["cases"] if "expect" in c]
    assert len(failures) >= 8
    for case in failures:
        assert case["status"] == "error", (case["name"], case["status"], case["message"])
        assert case["expect"] in case["message"], (case["name"], case["message"])
        assert case["unchanged"], case["name"]


def test_one_undo_removes_the_result(report):
    """Edit > Undo once takes back a run, whatever it added (the matte's three layers too)."""
    undone = {c["job"]: c for c in report["cases"] if c["name"].startswith("undo ")}
    assert set(undone) == {"recolor", "weather", "weathering_brush", "weathering_transfer",
                           "reflection_matte"}
    for job, case in undone.items():
        # Under Xvfb without a window manager no window has the focus, so Krita's
        # setActiveNode does nothing (case["active"] is None) and the case names the layer.
        assert case["status"] == "undo", (job, case.get("message"))
        added = LAYERS.get(job, 1)
        assert case["layers_after_run"] == added + (added > 1), job  # and their group
        assert case["restored"] and case["undos"] == 1, (job, case["nodes_after_each_undo"])


def test_weathering_brush_runs_again_from_the_session(report):
    """Two Weathering Brush runs on the same layer: both equal the core (above); the times
    are reported (the second reuses the session's decomposition; at 80 x 80 that saves little,
    the benchmark measures it)."""
    runs = [c for c in report["cases"] if c["name"].startswith("weathering brush, run")]
    assert [c["status"] for c in runs] == ["success", "success"], runs
    print(f"{report['mode']}: weathering brush {runs[0]['seconds']} s, then "
          f"{runs[1]['seconds']} s")


def test_reflection_matte_is_kept_and_composited_again(report):
    """Reflection Matte's three layers equal the core's and the matte is kept as an
    annotation; Reflection Composite reads it, again after the object layer moved and after
    the document was saved as .kra and opened again."""
    (matte,) = [c for c in report["cases"] if c["name"] == "reflection matte"]
    assert matte["added"] == ["Patina reflection alpha", "Patina reflection",
                              "Patina transmission"]
    assert matte["top"] == ["Patina Reflection Matte", "grouplayer"]
    assert matte["kept"] and "patina-reflection matte" in matte["annotations_after_save"]
    assert matte["Patina_reflection_difference"] <= 1 / 255 + 1e-6
    assert matte["Patina_transmission_difference"] <= 1 / 255 + 1e-6
    composites = [c for c in report["cases"] if c.get("job") == "reflection_composite"
                  and "expect" not in c]
    assert [c["name"] for c in composites] == [
        "reflection composite", "reflection composite, object moved",
        "reflection composite after save and reopen"]
    assert all(c["status"] == "success" for c in composites), composites
    assert composites[0]["max_difference"] <= 1 / 255 + 1e-6
    print(f"{report['mode']}: composite {composites[0]['seconds']} s, after the move "
          f"{composites[1]['seconds']} s, after reopening {composites[2]['seconds']} s")
