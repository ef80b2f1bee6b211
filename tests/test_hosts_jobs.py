"""One source of parameter facts: the jobs against the core's constants, signatures and CLI."""

import argparse
import inspect
import subprocess
import sys

import numpy as np
import pytest

import patina
from patina.cli import build_parser
from patina.commands import _host_gimp as gimp
from patina.hosts import (
    BLEND_MODES,
    COMPOSITE_SPACES,
    JOBS,
    ROLES,
    Input,
    Job,
    JobCancelled,
    JobError,
    Output,
    Request,
    dump_jobs,
    load_jobs,
    register,
)
from patina.hosts.jobs import IMAGE, RUNNERS
from patina.hosts.run import from_array, run_job

# The core function of each job, whose keyword defaults the job's defaults must equal.
CORE = {"segment": patina.segment, "colorize": patina.colorize, "recolor": patina.recolor,
        "tone": patina.tone, "water_stains": patina.water_stains, "weather": patina.weather,
        "deweather": patina.deweather, "weathering_brush": patina.weather,
        "weathering_transfer": patina.weathering_transfer}
# Parameters that exist only in the hosts (no keyword of the core, no CLI option).
HOST_ONLY = {("segment", "select_label"), ("weathering_brush", "mode")}
# Jobs whose parameter facts are checked in their own module (tests/test_hosts_reflection.py).
OWN_TESTS = {"reflection_matte", "reflection_composite"}


def test_every_job_is_registered_with_known_roles_and_outputs():
    assert set(RUNNERS) == set(JOBS) == set(CORE) | OWN_TESTS
    for job in JOBS.values():
        assert job.inputs[0].role == "image"
        assert {i.role for i in job.inputs} <= set(ROLES)
        keys = [i.key for i in job.inputs]
        assert len(keys) == len(set(keys)), job.name
        for output in job.outputs:
            assert output.blend in BLEND_MODES and output.space in COMPOSITE_SPACES
        assert job.command in build_parser()._subparsers._group_actions[0].choices


def test_the_job_table_round_trips_and_the_plugin_copy_loads_it(tmp_path):
    assert load_jobs(dump_jobs(JOBS.values())) == JOBS
    folder = gimp.install(tmp_path, sys.executable)
    code = (f"import sys; sys.modules['numpy'] = None; sys.path.insert(0, {str(folder)!r}); "
            "import patina_hosts as h; print(h.dump_jobs(h.JOBS.values()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert load_jobs(out.stdout) == JOBS


def test_stains_parameters_are_the_core_constants():
    from patina.stains.params import RANGES, StainParameters
    from patina.stains.render import DEFAULT_COLOR, parse_color

    job = JOBS["water_stains"]
    defaults = StainParameters()
    for name, (low, high) in RANGES.items():
        param = job.param(name)
        assert (param.kind, param.low, param.high, param.default) == \
            ("float", low, high, getattr(defaults, name))
    assert job.param("color").default == parse_color(DEFAULT_COLOR).tolist()
    assert [p.name for p in job.params] == [*RANGES, "color", "seed"]


def test_propagation_parameters_are_the_core_constants():
    from patina.propagation.propagator import METHODS
    from patina.specs.propagation import VALUES

    assert [v for v, _ in JOBS["segment"].param("method").choices] == list(METHODS)
    for name in ("colorize", "recolor", "tone"):
        assert [v for v, _ in JOBS[name].param("method").choices] == list(VALUES["method"].values())
    exposure = JOBS["tone"].param("exposure")
    assert (exposure.low, exposure.high) == (VALUES["exposure"].low, VALUES["exposure"].high)
    # the core takes the ends of the range and refuses beyond them
    image = np.random.default_rng(0).random((12, 12, 3)).astype(np.float32)
    labels = np.full((12, 12), -1, np.int32)
    labels[2, 2:6], labels[9, 6:10] = 0, 1
    strokes = patina.Scribbles.from_labels(labels)
    patina.tone(image, strokes, [exposure.low, exposure.high], method="levin")
    with pytest.raises(patina.InputError, match="exposure"):
        patina.tone(image, strokes, [exposure.low, exposure.high + 0.5], method="levin")


@pytest.mark.parametrize("name", list(CORE))
def test_job_defaults_are_the_core_functions_defaults(name):
    job = JOBS[name]
    signature = inspect.signature(CORE[name]).parameters
    for param in job.params:
        if (name, param.name) in HOST_ONLY or param.kind in ("floats", "color"):
            continue  # exposure has no default; colour: None means DEFAULT_COLOR (above)
        default = signature[param.name].default
        if default is None and name == "water_stains":
            continue  # None: from the StainParameters dataclass (checked above)
        assert default == param.default, param.name


def _options(command: str) -> dict[str, argparse.Action]:
    sub = build_parser()._subparsers._group_actions[0].choices[command]
    return {a.option_strings[0]: a for a in sub._actions if a.option_strings}


@pytest.mark.parametrize("name", list(CORE))
def test_cli_options_agree_with_the_job(name):
    job = JOBS[name]
    options = _options(job.command)
    for param in job.params:
        flag = "--" + param.name.replace("_", "-")
        if (name, param.name) in HOST_ONLY:
            assert flag not in options
            continue
        action = options[flag]
        if param.kind == "choice":
            assert list(action.choices) == [v for v, _ in param.choices]
            assert action.default == param.default
        elif param.kind == "floats":
            assert action.required  # one value per stroke: no default on the command line
            assert action.type(param.default) == [float(v) for v in param.default.split(",")]
        elif param.kind == "color":
            assert action.default is None  # the core's DEFAULT_COLOR
        elif param.kind == "bool":
            assert action.default == param.default and action.type is None  # a flag
        else:
            assert action.default == param.default and action.type(str(param.default)) == \
                param.default
    assert job.command != "stains" or all(
        f"[{p.low:g}, {p.high:g}]" in options["--" + p.name.replace("_", "-")].help
        for p in job.params if p.kind == "float")


def test_job_errors_are_patina_errors():
    assert issubclass(JobError, patina.PatinaError)
    assert not issubclass(JobError, patina.Cancelled)
    assert issubclass(JobCancelled, patina.Cancelled)


@pytest.fixture
def probe_job():
    """A job registered for a test (and removed after it) that raises what it is told to."""
    job = Job("probe", "Probe", "Raises.", inputs=(IMAGE, Input("file", "notes", required=False)),
              outputs=(Output("layer", "Patina probe", blend="multiply", opacity=0.5),
                       Output("file", "notes")))
    raised = {}

    @register(job)
    def probe(inputs, params, session, progress):
        session["runs"] = session.get("runs", 0) + 1
        if "error" in raised:
            raise raised["error"]
        notes = inputs["notes"]
        count = 0 if notes is None else int(notes["count"])
        return {"Patina probe": inputs["image"] * 0.5, "notes": {"count": np.array(count + 1)}}

    yield raised
    del JOBS["probe"], RUNNERS["probe"]


def test_run_job_maps_every_patina_error_and_files_round_trip(probe_job):
    image = from_array(np.full((3, 4, 3), 0.5, np.float32))
    first = run_job(Request("probe", {}, {"image": image}))
    assert [n for n, _ in first.layers] == ["Patina probe"] and set(first.files) == {"notes"}
    second = run_job(Request("probe", {}, {"image": image}, files=first.files))
    from patina.hosts.run import unpack_file

    assert int(unpack_file(second.files["notes"])["count"]) == 2
    with pytest.raises(JobError, match="'notes' kept with the image is unreadable"):
        run_job(Request("probe", {}, {"image": image}, files={"notes": b"garbage"}))
    for error, kind, match in ((patina.InputError("x", "a number", "y"), JobError,
                                r"^Probe: x: expected a number"),
                               (patina.Cancelled("stop"), JobCancelled, "Probe was cancelled"),
                               (JobError("as is"), JobError, "^as is$")):
        probe_job["error"] = error
        with pytest.raises(kind, match=match):
            run_job(Request("probe", {}, {"image": image}))
    probe_job["error"] = RuntimeError("a bug")
    with pytest.raises(RuntimeError, match="a bug"):  # bugs keep their type and traceback
        run_job(Request("probe", {}, {"image": image}))


def test_register_refuses_bad_jobs():
    with pytest.raises(ValueError, match="registered twice"):
        register(JOBS["tone"])(lambda *a: {})
    with pytest.raises(ValueError, match="first input must be the image"):
        register(Job("x", "X", "", inputs=()))(lambda *a: {})
    with pytest.raises(ValueError, match="two outputs called the same"):
        register(Job("x", "X", "", inputs=(IMAGE,), outputs=(Output("layer", "a"),
                                                              Output("file", "a"))))(None)
    assert "x" not in JOBS
    with pytest.raises(ValueError, match="blend 'screen'"):
        Output("layer", "a", blend="screen")
    with pytest.raises(ValueError, match="opacity 2"):
        Output("layer", "a", opacity=2)
    with pytest.raises(ValueError, match="a file needs a name"):
        Output("file")
