"""Odd numbers on the command line: every subcommand's numeric options give a result or
one line and exit status 2, with nothing written."""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reflection_scenes import make_scene

from patina import image
from patina.cli import build_parser, main
from patina.commands._common import hex_color

# A fast, valid run of each subcommand that has numeric options ({d}: the inputs' folder,
# {o}: an empty output folder). A new subcommand with numeric options needs a line here.
BASE = {
    "stains": ["{d}/wall.png", "--source", "1,2 14,2", "--terminal=-1e9,12 1e9,12",
               "--out", "{o}/out.png", "--layer", "{o}/layer.png", "--quiet"],
    "segment": ["{d}/photo.png", "--scribbles", "{d}/strokes.png", "--method", "ip",
                "--no-refine", "--out", "{o}/labels.png", "--masks-dir", "{o}/masks", "--quiet"],
    "colorize": ["{d}/photo.png", "--scribbles", "{d}/strokes.png", "--method", "ip",
                 "--out", "{o}/out.png", "--quiet"],
    "recolor": ["{d}/photo.png", "--scribbles", "{d}/strokes.png", "--method", "levin",
                "--out", "{o}/out.png", "--quiet"],
    "tone": ["{d}/photo.png", "--scribbles", "{d}/strokes.png", "--method", "levin",
             "--exposure", "0.5,-0.5", "--out", "{o}/out.png", "--quiet"],
    "reflection-matte": ["{d}/lake.png", "--region", "{d}/water.png", "--scribbles",
                         "{d}/lake-strokes.png", "--flat", "--out-dir", "{o}/matte", "--quiet"],
    "reflection-composite": ["{d}/lake.png", "--matte", "{d}/matte", "--object", "{d}/pole.png",
                             "--at", "45,50", "--out", "{o}/out.png", "--quiet"],
    # the strokes' two rectangles are the region; a pick in each
    "weather": ["{d}/photo.png", "--roi", "{d}/strokes.png", "--least", "4,3", "--most",
                "14,15", "--out", "{o}/out.png", "--degree", "{o}/degree.png", "--quiet"],
    "deweather": ["{d}/photo.png", "--roi", "{d}/strokes.png", "--least", "4,3", "--most",
                  "14,15", "--out", "{o}/out.png", "--quiet"],
    "weather-transfer": ["{d}/photo.png", "--roi", "{d}/strokes.png", "--exemplar",
                         "{d}/wall.png", "--exemplar-roi", "{d}/wall.png", "--exemplar-least",
                         "2,2", "--exemplar-most", "12,12", "--out", "{o}/out.png", "--quiet"],
}
NOT_NUMERIC = (str, hex_color)


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _numeric_options(parser: argparse.ArgumentParser) -> dict[str, bool]:
    """Options whose value is parsed as numbers -> whether it is one (int, float) or a list."""
    return {a.option_strings[-1]: a.type in (int, float) for a in parser._actions
            if a.option_strings and a.type is not None and a.type not in NOT_NUMERIC}


def test_every_subcommand_with_numeric_options_is_fuzzed():
    numeric = {name for name, p in _subparsers().items() if _numeric_options(p)}
    assert numeric == set(BASE), f"add a fast invocation to BASE for {numeric - set(BASE)}"


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    rng = np.random.default_rng(5)
    image.save(d / "wall.png", rng.random((16, 16, 3)).astype(np.float32))
    image.save(d / "photo.png", rng.random((20, 20, 3)).astype(np.float32))
    strokes = np.zeros((20, 20, 4), np.float32)
    strokes[2:6, 2:8] = [1, 0, 0, 1]
    strokes[13:18, 12:18] = [0, 0, 1, 1]
    image.save(d / "strokes.png", strokes)
    scene = make_scene(height=80, width=120, seed=3)  # a small flat lake, and its matte
    image.save(d / "lake.png", scene.image, bits=16)
    image.save(d / "water.png", scene.region.astype(np.float32))
    image.save(d / "lake-strokes.png", scene.strokes)
    pole = np.zeros((12, 4, 4), np.float32)
    pole[:, :] = (0.8, 0.2, 0.1, 1.0)
    image.save(d / "pole.png", pole)
    assert main(["reflection-matte", str(d / "lake.png"), "--region", str(d / "water.png"),
                 "--scribbles", str(d / "lake-strokes.png"), "--flat", "--out-dir",
                 str(d / "matte"), "--quiet"]) == 0
    return d


# Numbers as a user (or a script gone wrong) types them.
number = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**30, 10**30).map(str),
    st.floats(-2, 12).map(lambda v: f"{v:.3g}"),
    st.sampled_from(["0", "-0", "1", "-1", "1e308", "-1e308", "1e-300", "1e999", "nan", "inf",
                     "-inf", "0x10", "1_000", " 5 ", "", "1,", ",", "1.5", "2**8", "1e3"]),
)
numbers = st.one_of(number, st.lists(number, min_size=1, max_size=4).map(",".join))


def _run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exit_:  # argparse
            code = exit_.code
    return code, err.getvalue()


def _fuzz(command: str, inputs, data) -> None:
    options = _numeric_options(_subparsers()[command])
    chosen = data.draw(st.lists(st.sampled_from(sorted(options)), min_size=1, max_size=3,
                                unique=True))
    with tempfile.TemporaryDirectory() as out:
        argv = [command, *(a.format(d=inputs, o=out) for a in BASE[command])]
        for option in chosen:
            argv.append(f"{option}={data.draw(number if options[option] else numbers)}")
        code, err = _run(argv)
        written = sorted(os.listdir(out))
        if code == 0:
            assert written, argv
            for name in written:
                if name.endswith(".png"):
                    assert np.all(np.isfinite(image.load(os.path.join(out, name))))
        else:
            assert code == 2, (argv, code, err)
            assert err.count("\n") == 1, (argv, err)
            assert err.startswith(f"patina {command}: error: "), (argv, err)
            assert "Traceback" not in err and "Warning" not in err
            assert written == [], (argv, written)


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_stains_numeric_options(inputs, data):
    _fuzz("stains", inputs, data)


@pytest.mark.parametrize("command", ["segment", "colorize", "recolor", "tone",
                                     "reflection-matte", "reflection-composite"])
@settings(max_examples=8, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_propagation_numeric_options(inputs, command, data):
    _fuzz(command, inputs, data)


@pytest.mark.parametrize("command", ["weather", "deweather", "weather-transfer"])
@settings(max_examples=8, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_weathering_numeric_options(inputs, command, data):
    _fuzz(command, inputs, data)


@pytest.mark.parametrize(("argv", "line"), [
    (["stains", "w.png", "--source", "0,0 1,1", "--out", "o.png", "--seed", "1.5"],
     "patina stains: error: argument --seed: invalid int value: '1.5' (see patina stains "
     "--help)\n"),
    (["segment", "w.png", "--scribbles", "s.png", "--out", "o.png", "--method", "magic"],
     "patina segment: error: argument --method: invalid choice: 'magic' (choose from "
     "'deepprop', 'ip', 'scm') (see patina segment --help)\n"),
    (["frobnicate"], None),
])
def test_argparse_errors_are_one_line_with_a_hint(argv, line):
    code, err = _run(argv)
    assert code == 2
    assert err.count("\n") == 1 and "--help)" in err, err
    if line is not None:
        assert err == line


def test_messages_name_the_cli_option(inputs, tmp_path):
    code, err = _run(["stains", str(inputs / "wall.png"), "--source", "1,2 14,2",
                      "--water-amount", "nan", "--out", str(tmp_path / "o.png")])
    assert (code, err) == (2, "patina stains: error: --water-amount: expected a number, got "
                              "nan\n")
    # A source line leaving the image is clipped at it (as terminal lines are); one wholly
    # outside it is refused.
    code, err = _run(["stains", str(inputs / "wall.png"), "--source", "1,2 99,2",
                      "--out", str(tmp_path / "clipped.png")])
    assert code == 0, err
    (tmp_path / "clipped.png").unlink()  # the rest of this test writes nothing
    code, err = _run(["stains", str(inputs / "wall.png"), "--source", "50,2 99,2",
                      "--out", str(tmp_path / "o.png")])
    assert code == 2 and err.startswith("patina stains: error: --source: expected a line "
                                        "crossing the 16 x 16 image"), err
    code, err = _run(["tone", str(inputs / "photo.png"), "--scribbles", str(inputs /
                      "wall.png"), "--exposure", "1", "--out", str(tmp_path / "o.png")])
    assert code == 2 and err.startswith("patina tone: error: --scribbles: expected an RGBA"), err
    svg = tmp_path / "lines.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg"><path id="source" d="M1 2 L1e999 2"/>'
                   "</svg>")
    code, err = _run(["stains", str(inputs / "wall.png"), "--paths", str(svg), "--out",
                      str(tmp_path / "o.png")])
    assert code == 2 and err.startswith("patina stains: error: --paths: expected a number "
                                        "within the floating-point range"), err
    svg.unlink()
    code, err = _run(["stains", str(inputs), "--source", "1,2 9,2", "--out",
                      str(tmp_path / "o.png")])
    assert code == 2 and "image: expected an image file" in err and "it is a directory" in err
    assert list(tmp_path.iterdir()) == []


def test_warnings_before_an_error_are_not_printed(inputs, tmp_path, monkeypatch):
    import warnings

    from patina import InputError
    def noisy_load(path, name):
        np.float32(1e38) * np.float32(10)  # NumPy's overflow RuntimeWarning
        warnings.warn("something odd", UserWarning, stacklevel=1)
        raise InputError(name, "a photo", str(path))

    monkeypatch.setattr(image, "load_as", noisy_load)  # the command loads through it
    code, err = _run(["stains", str(inputs / "wall.png"), "--source", "1,2 9,2", "--out",
                      str(tmp_path / "o.png")])
    assert code == 2 and err.count("\n") == 1 and "Warning" not in err, err


@pytest.mark.parametrize(("files", "match"), [
    ({"job.json": "[1, 2]"}, "unreadable job"),
    ({"job.json": '{"version": "v", "job": "water_stains", "params": {}, "paths": {}, '
                  '"rasters": {"image": 3}}'}, "unreadable job"),
    ({"job.json": '{"version": "v", "job": 7, "params": {}, "paths": {}, "rasters": {}}'},
     "unreadable job"),
    ({"job.json": '{"version": "v", "job": "water_stains", "params": [], "paths": {}, '
                  '"rasters": {}}'}, "unreadable job"),
    ({"job.json": '{"version": "v", "job": "water_stains", "params": {}, '
                  '"paths": {"source": [[[0, "x"]]]}, "rasters": {}}'}, "finite"),
    ({"job.json": '{"version": "v", "job": "water_stains", "params": {}, '
                  '"paths": {"source": [[[0, NaN]]]}, "rasters": {}}'}, "finite"),
    ({"job.json": '{"version": "v", "job": "water_stains", "params": {}, "paths": {}, '
                  '"rasters": {"image": "in.npy"}}', "in.npy": b"\x93NUMPY"}, "not a .npy"),
    ({"job.json": '{"version": "v", "job": "water_stains", "params": {}, "paths": {}, '
                  '"rasters": {"image": "in.npy"}}', "in.npy": "int32"}, "unsupported value type"),
    ({"job.json": '{"version": "v", "job": "water_stains", "params": {}, "paths": {}, '
                  '"rasters": {"image": "in.npy"}}', "in.npy": "short"}, "bytes for a 5 x 4 x 3"),
])
def test_bridge_answers_a_malformed_job_with_a_job_error(tmp_path, files, match):
    """A job file is outside input: each malformation is a job error (exit 2), no traceback."""
    import json

    from patina import bridge

    for name, content in files.items():
        if content in ("int32", "short"):
            array = np.zeros((4, 5, 3), np.int32 if content == "int32" else np.float32)
            np.save(tmp_path / name, array)
            if content == "short":
                data = (tmp_path / name).read_bytes()
                (tmp_path / name).write_bytes(data[:-8])
        elif isinstance(content, bytes):
            (tmp_path / name).write_bytes(content)
        else:
            (tmp_path / name).write_text(content)
    if "job.json" in files and files["job.json"].startswith("{"):
        doc = json.loads(files["job.json"])
        doc["version"] = __import__("patina").__version__
        for key, empty in (("files", {}), ("values", {}), ("document", "")):
            doc.setdefault(key, empty)
        (tmp_path / "job.json").write_text(json.dumps(doc))
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = bridge.run(str(tmp_path), watch_stdin=False)
    assert code == 2, (stdout.getvalue(), stderr.getvalue())
    last = stdout.getvalue().strip().splitlines()[-1]
    assert last.startswith("error ") and match in last and "internal" not in last, last
    assert "Traceback" not in stderr.getvalue()
