"""The patina command: help, version, doctor, demo, and one-line errors with exit status 2."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import patina
from patina import image
from patina.cli import main


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for command in ("demo", "doctor"):
        assert command in out


def test_version(capsys):
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"patina {patina.__version__}"


def test_python_dash_m_runs_the_cli():
    result = subprocess.run([sys.executable, "-m", "patina", "--version"], capture_output=True,
                            text=True, check=True)
    assert result.stdout.strip() == f"patina {patina.__version__}"


def test_doctor_reports_versions_and_plugin_folders(capsys):
    assert main(["doctor"]) == 0
    out = capsys.readouterr().out
    for item in ("python", "numpy", "scipy", "scikit-image", "opencv", "torch", "numba",
                 "cpu threads", "gpu", "gimp plug-ins", "krita plug-ins"):
        assert any(line.startswith(item) for line in out.splitlines()), item


def test_demo_writes_a_contact_sheet(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--quiet"]) == 0
    sheet = image.load(tmp_path / "contact_sheet.png")
    assert sheet.shape[0] >= 320 and sheet.shape[1] >= 4 * 320
    assert sheet.std() > 0.05  # the samples are drawn, not an empty canvas
    assert len(list(tmp_path.glob("*.png"))) >= 2


def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "sub"
    out.mkdir()
    (out / "contact_sheet.png").mkdir()  # a folder where the sheet should go
    before = sorted(p.name for p in out.iterdir())
    code = main(["demo", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("patina demo: error: ")
    assert sorted(p.name for p in out.iterdir()) == before


def test_exported_members():
    public = {name for name in dir(patina) if not name.startswith("_")}
    assert set(patina.__all__) - {"__version__"} <= public
    for name in patina.__all__:
        assert getattr(patina, name) is not None
    assert issubclass(patina.InputError, ValueError)


def test_input_error_message_names_argument_expected_and_given():
    err = patina.InputError("mask", "an H x W mask", np.zeros((2, 3, 4)))
    assert str(err) == "mask: expected an H x W mask, got an array of shape (2, 3, 4) and dtype " \
                       "float64"
