"""One spec per method: the core's checks, the CLI's options and ``--help``, the host jobs'
parameters and ``docs/parameters.md`` are all made from :mod:`patina.specs`."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import patina
from patina import specs
from patina.hosts import JOBS
from patina.specs import reflection as reflection_spec
from patina.specs import stains as stains_spec

ROOT = Path(__file__).resolve().parents[1]

# Run in a copy of the package whose specs were edited: what each of the four surfaces shows.
_PROBE = """
import json
from patina.cli import build_parser
from patina.hosts import JOBS
from patina.specs import document
import patina

sub = build_parser()._subparsers._group_actions[0].choices
def option(command, dest):
    return next(a for a in sub[command]._actions if a.dest == dest)

out = {}
for command, job, name in (("stains", "water_stains", "absorptivity"),
                           ("stains", "water_stains", "roughness"),
                           ("reflection-matte", "reflection_matte", "ior")):
    action, param = option(command, name), JOBS[job].param(name)
    out[name] = {"cli_default": action.default, "cli_help": action.help,
                 "job": [param.default, param.low, param.high]}
out["core_roughness"] = patina.StainParameters().roughness
out["core_ior"] = patina.MattingParameters().ior
for name, make in (("absorptivity", lambda: patina.StainParameters(absorptivity=1.5)),
                   ("ior", lambda: patina.MattingParameters(ior=4.0))):
    try:
        make()
        out[f"core_accepts_{name}"] = True
    except patina.InputError:
        out[f"core_accepts_{name}"] = False
# Propagation: the method's default (every surface) and the exposure's range.
import inspect
import numpy as np
propagator = inspect.signature(patina.Propagator).parameters
out["method"] = {"core": [propagator["method"].default,
                          inspect.signature(patina.colorize).parameters["method"].default],
                 "cli": [option(c, "method").default for c in ("segment", "colorize")],
                 "job": [JOBS[j].param("method").default for j in ("segment", "colorize")]}
out["exposure"] = {"cli_help": option("tone", "exposure").help,
                   "job": [JOBS["tone"].param("exposure").low, JOBS["tone"].param("exposure").high]}
one = np.zeros((9, 9), np.int32)  # one stroke label: nothing to learn, every pixel takes it
try:
    patina.tone(np.full((9, 9, 3), 0.5, np.float32), patina.Scribbles.from_labels(one), [15.0])
    out["exposure"]["core_accepts_15"] = True
except patina.InputError:
    out["exposure"]["core_accepts_15"] = False
out["refine_cli"] = option("segment", "refine").help
out["core_fusion"] = patina.FusionOptions().smoothness
out["core_learning"] = patina.LearningOptions().max_steps
# Weathering: the amount's range (every surface), the threshold's default.
plate = np.full((32, 32, 3), (0.2, 0.4, 0.2), np.float32)
plate[:, 24:] = (0.5, 0.25, 0.1)
try:
    patina.weather(plate, np.ones((32, 32), np.float32), (4, 16), (28, 16), amount=1.5)
    out["core_accepts_amount"] = True
except patina.InputError:
    out["core_accepts_amount"] = False
out["amount"] = {"cli_help": option("weather", "amount").help,
                 "job": [JOBS["weather"].param("amount").low, JOBS["weather"].param("amount").high]}
out["threshold"] = [option("weather", "threshold").default,
                    patina.WeatheringParameters().threshold]
out["docs"] = document()
print(json.dumps(out))
"""


def _probe(core: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(core)}
    run = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                         text=True, timeout=300, check=True)
    return json.loads(run.stdout)


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.count(old) == 1, old
    path.write_text(text.replace(old, new), encoding="utf-8")


def test_editing_a_spec_changes_the_core_the_cli_the_jobs_and_the_docs(tmp_path):
    core = tmp_path / "core"
    shutil.copytree(Path(patina.__file__).parent, core / "patina",
                    ignore=shutil.ignore_patterns("__pycache__", "samples"))
    before = _probe(core)
    # Widen a range, change two defaults (one with an open end): nothing else is edited.
    _edit(core / "patina/specs/stains.py", '"absorptivity", "float", 0.2, 0.0, 1.0',
          '"absorptivity", "float", 0.2, 0.0, 2.0')
    _edit(core / "patina/specs/stains.py", '"roughness", "float", 5.0,',
          '"roughness", "float", 6.0,')
    _edit(core / "patina/specs/reflection.py", '"ior", "float", 1.33, 1.0, 3.0,',
          '"ior", "float", 1.5, 1.0, 5.0,')
    propagation = core / "patina/specs/propagation.py"
    _edit(propagation, '_METHOD = Parameter("method", "choice", "deepprop",',
          '_METHOD = Parameter("method", "choice", "ip",')
    _edit(propagation, '"exposure", "float", 0.0, -10.0, 10.0,',
          '"exposure", "float", 0.0, -20.0, 20.0,')
    _edit(propagation, "(not in the thesis; off: DeepProp alone, the thesis's pipeline and ",
          "(not in the thesis; off: DeepProp alone, the thesis's own pipeline and ")
    _edit(propagation, '"smoothness", "float", 40.0,', '"smoothness", "float", 50.0,')
    _edit(propagation, '"max_steps", "int", 100,', '"max_steps", "int", 120,')
    weathering = core / "patina/specs/weathering.py"
    _edit(weathering, '"amount", "float", 0.5, 0.0, 1.0,', '"amount", "float", 0.5, 0.0, 2.0,')
    _edit(weathering, '"threshold", "float", 0.5,', '"threshold", "float", 0.4,')
    after = _probe(core)

    assert before["absorptivity"]["job"] == [0.2, 0.0, 1.0]
    assert after["absorptivity"]["job"] == [0.2, 0.0, 2.0]
    assert "[0, 1]" in before["absorptivity"]["cli_help"]
    assert "[0, 2]" in after["absorptivity"]["cli_help"]
    assert (before["core_accepts_absorptivity"], after["core_accepts_absorptivity"]) == \
        (False, True)
    assert "| k_a, Eq. 3.1 | 0.2 | [0, 1] |" in before["docs"]
    assert "| k_a, Eq. 3.1 | 0.2 | [0, 2] |" in after["docs"]

    assert [before["roughness"]["cli_default"], before["roughness"]["job"][0],
            before["core_roughness"]] == [5.0, 5.0, 5.0]
    assert [after["roughness"]["cli_default"], after["roughness"]["job"][0],
            after["core_roughness"]] == [6.0, 6.0, 6.0]
    assert "(default 6)" in after["roughness"]["cli_help"]
    assert "| r, Eqs. 3.5-3.7 | 6 | [0, 10] |" in after["docs"]

    assert before["ior"]["job"] == [1.33, 1.01, 3.0]  # the open end: low + the dialog's step
    assert after["ior"]["job"] == [1.5, 1.01, 5.0]
    assert (before["ior"]["cli_default"], after["ior"]["cli_default"]) == (1.33, 1.5)
    assert (before["core_ior"], after["core_ior"]) == (1.33, 1.5)
    assert "(1, 5] (default 1.5)" in after["ior"]["cli_help"]
    assert (before["core_accepts_ior"], after["core_accepts_ior"]) == (False, True)
    assert "| n, Eq. 5.6 | 1.5 | (1, 5] |" in after["docs"]

    assert before["method"] == {"core": ["deepprop"] * 2, "cli": ["deepprop"] * 2,
                                "job": ["deepprop"] * 2}
    assert after["method"] == {"core": ["ip"] * 2, "cli": ["ip"] * 2, "job": ["ip"] * 2}
    assert "| `--method` |  | ip | deepprop / ip / scm / levin |" in after["docs"]
    assert before["exposure"]["job"] == [-10.0, 10.0]
    assert after["exposure"]["job"] == [-20.0, 20.0]
    assert "[-10, 10]" in before["exposure"]["cli_help"]
    assert "[-20, 20]" in after["exposure"]["cli_help"]
    assert (before["exposure"]["core_accepts_15"], after["exposure"]["core_accepts_15"]) == \
        (False, True)
    assert "| 0 | [-20, 20] | EV |" in after["docs"]
    assert "thesis's pipeline and" in before["refine_cli"]
    assert "thesis's own pipeline" in after["refine_cli"]
    assert "thesis's own pipeline" in after["docs"]
    assert (before["core_fusion"], after["core_fusion"]) == (40.0, 50.0)
    assert "| `smoothness` (Cut smoothness) |  |  | 50 |" in after["docs"]
    assert (before["core_learning"], after["core_learning"]) == (100, 120)
    assert "| `max_steps` (Steps) |  |  | 120 |" in after["docs"]

    assert (before["core_accepts_amount"], after["core_accepts_amount"]) == (False, True)
    assert before["amount"]["job"] == [0.0, 1.0] and after["amount"]["job"] == [0.0, 2.0]
    assert "[0, 1]" in before["amount"]["cli_help"] and "[0, 2]" in after["amount"]["cli_help"]
    assert "| §4.1 | 0.5 | [0, 2] |" in after["docs"]
    assert before["threshold"] == [0.5, 0.5] and after["threshold"] == [0.4, 0.4]
    assert "| t, Eqs. 4.3-4.5 | 0.4 | (0, 1] |" in after["docs"]


def test_the_parameters_page_is_current():
    page = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    assert page == specs.document(), "run: python -m patina.specs docs/parameters.md"


ALL_SPECS = [spec for method in specs.SPECS for spec in specs.load(method)]


@pytest.mark.parametrize("spec", ALL_SPECS, ids=lambda s: s.method)
def test_every_default_lies_in_its_range_and_each_check_uses_the_spec(spec):
    from patina.validate import check_parameters

    assert check_parameters(spec, {p.name: p.default for p in spec}).keys() == set(spec.names())
    for p in spec:
        if p.kind not in ("float", "int") or p.high is None:
            continue
        above = p.high + (1 if p.kind == "int" else 1e-6 * max(1.0, abs(p.high)))
        with pytest.raises(patina.InputError, match=p.name):
            check_parameters(spec, {p.name: above})
        if p.low is not None:
            with pytest.raises(patina.InputError, match=p.name):
                check_parameters(spec, {p.name: p.low if p.low_open else p.low - 1})
    with pytest.raises(patina.InputError, match="unknown keyword"):
        check_parameters(spec, {"no_such_parameter": 1})


def test_job_parameters_come_from_the_specs():
    stains = JOBS["water_stains"]
    for p in stains_spec.SPEC.select(stains_spec.USER_PARAMETERS):
        param = stains.param(p.name)
        assert (param.default, param.low, param.high) == (p.default, p.low, p.high)
        # The tooltip: the spec's help, then the thesis's term where it has a symbol.
        assert param.help == (f"{p.help} Thesis: {p.name.replace('_', ' ')} ({p.symbol})."
                              if p.symbol else p.help)
        # The dialog's label carries the unit: "Drop size (%)".
        assert param.label == (f"{p.label} ({p.unit})" if p.unit else p.label)
    matte = JOBS["reflection_matte"]
    gradient = reflection_spec.SPEC["gradient_min"]
    assert matte.param("gradient_min").low == gradient.low + gradient.step
    assert json.loads(json.dumps(matte.param("kernel").default)) == 0  # 0: from the waves
    assert matte.param("kernel").label == "Wave filter size (px, 0: from the waves)"


def test_the_methods_defaults_are_the_specs():
    import inspect

    from patina.specs import propagation, weathering

    options = {**dataclasses.asdict(patina.EstimationOptions()),
               **dataclasses.asdict(patina.SmoothingOptions()),
               **dataclasses.asdict(patina.FusionOptions())}
    assert options == {p.name: p.default for p in propagation.SPEC if p.name != "method"}
    assert dataclasses.asdict(patina.LearningOptions()) == propagation.LEARNING.defaults()
    propagator = inspect.signature(patina.Propagator).parameters
    assert propagator["method"].default == propagation.SPEC["method"].default
    for function in (patina.segment, patina.colorize, patina.recolor, patina.tone):
        assert inspect.signature(function).parameters["method"].default == "deepprop"
    assert JOBS["segment"].param("method").choices == propagation.METHODS
    assert [v for v, _ in JOBS["colorize"].param("method").choices] == \
        [*propagation.SPEC["method"].values(), "levin"]
    for name in ("weather", "deweather"):
        signature = inspect.signature(getattr(patina, name)).parameters
        assert signature["amount"].default == weathering.SPEC["amount"].default
        assert JOBS[name].param("amount").default == weathering.SPEC["amount"].default
    transfer = inspect.signature(patina.weathering_transfer).parameters
    assert transfer["amount"].default == weathering.TRANSFER["amount"].default == 0.0
    fields = patina.WeatheringParameters()
    assert {n: getattr(fields, n) for n in weathering.FIELDS} == \
        {n: weathering.SPEC[n].default for n in weathering.FIELDS}
    matting = patina.MattingParameters()
    assert all(getattr(matting, p.name) == p.default for p in reflection_spec.SPEC)


def test_the_cli_column_names_the_options_there_are():
    """A parameter's CLI cell (and add_options) names an option the CLI has; "" one it has not."""
    from patina.cli import build_parser

    commands = build_parser()._subparsers._group_actions[0].choices.values()
    options = {s for parser in commands for a in parser._actions for s in a.option_strings}
    for spec in ALL_SPECS:
        for p in spec:
            assert (p.option in options) == bool(p.option), (spec.method, p.name, p.option)
