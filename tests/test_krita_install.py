"""`patina install-plugin krita`: the pykrita layout, kritarc, the action file, SVG strokes."""

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import patina
from patina.commands import _host_krita as install_plugin
from patina.errors import InputError
from patina.hosts import JOBS, JobError, action_name, read_config
from patina.hosts.run import svg_strokes

PLUGIN = Path(__file__).resolve().parents[1] / "plugins" / "krita"

KRITARC = """[General]
DontUseNativeFileDialog=true

[python]
enable_assignprofiledialog=true
enable_patina_krita=false

[theme]
Theme=Krita dark
"""


def test_install_lays_out_the_plugin_as_krita_requires(tmp_path):
    pykrita, kritarc = tmp_path / "krita" / "pykrita", tmp_path / "kritarc"
    folder = install_plugin.install(pykrita, sys.executable, kritarc)
    assert folder == pykrita / "patina_krita"
    assert {"__init__.py", "adapter.py", "ui.py", "manual.html"} <= {
        p.name for p in folder.iterdir()}
    desktop = (pykrita / "patina_krita.desktop").read_text()
    assert "X-KDE-Library=patina_krita\n" in desktop
    assert "ServiceTypes=Krita/PythonPlugin\n" in desktop
    assert (tmp_path / "krita" / "actions" / "patina_krita.action").is_file()
    assert read_config(folder)["python"] == sys.executable
    assert sorted(p.name for p in (folder / "patina_hosts").glob("*.py")) == \
        ["__init__.py", "help.py", "jobs.py", "naming.py", "protocol.py", "remote.py",
         "roles.py"]
    # the Help button's pages, one per job (patina.hosts.help)
    assert (folder / "help" / "en" / "water_stains.html").is_file()
    assert (folder / "patina_hosts" / "jobs.json").is_file()
    assert kritarc.read_text() == "[python]\nenable_patina_krita=true\n"
    (folder / "stale.txt").write_text("x")
    install_plugin.install(pykrita, sys.executable, kritarc)
    assert not (folder / "stale.txt").exists()


@pytest.mark.parametrize(("before", "after"), [
    (KRITARC, KRITARC.replace("enable_patina_krita=false", "enable_patina_krita=true")),
    ("[General]\nA=1\n\n[python]\nenable_x=true\n\n[theme]\nT=2\n",
     "[General]\nA=1\n\n[python]\nenable_x=true\nenable_patina_krita=true\n\n[theme]\nT=2\n"),
    ("[General]\nA=1\n", "[General]\nA=1\n\n[python]\nenable_patina_krita=true\n"),
    ("", "[python]\nenable_patina_krita=true\n"),
])
def test_kritarc_keeps_everything_else(tmp_path, before, after):
    kritarc = tmp_path / "kritarc"
    if before:
        kritarc.write_text(before)
    install_plugin.enable_in_kritarc(kritarc)
    assert kritarc.read_text() == after
    install_plugin.enable_in_kritarc(kritarc)  # idempotent
    assert kritarc.read_text() == after


def test_install_refuses_a_patina_without_the_plugin(tmp_path, monkeypatch):
    from patina.commands import _plugins

    monkeypatch.setattr(_plugins, "__file__", str(tmp_path / "a" / "b" / "c" / "x.py"))
    with pytest.raises(InputError, match="krita plug-in"):
        install_plugin.install(tmp_path / "pykrita", sys.executable, tmp_path / "rc")


def test_action_file_names_jobs_that_exist():
    """The file gives texts to the actions; jobs added later get theirs from JOBS at start-up."""
    root = ET.parse(PLUGIN / "patina_krita.action").getroot()
    names = {a.get("name") for a in root.iter("Action")}
    assert "patina" in names and len(names) >= 6
    assert names - {"patina"} <= {action_name(job) for job in JOBS.values()}


def test_svg_strokes_give_pixels_anchors_and_closed():
    svg = ('<svg xmlns="http://www.w3.org/2000/svg"><g transform="scale(2 2)">'
           '<path transform="translate(1, 1)" d="M0 0 C1 1 2 1 3 0 L3 3 Z"/></g></svg>')
    ((line, anchors, closed),) = svg_strokes([svg])[0]
    assert closed and anchors == [[2.0, 2.0], [8.0, 2.0], [8.0, 8.0]]
    assert line[0] == line[-1] == [2.0, 2.0] and len(line) > 5
    assert max(y for _, y in line[:-2]) <= 8.0 and min(y for _, y in line) == 2.0
    with pytest.raises(JobError, match="vector shape Patina cannot read"):
        svg_strokes(['<svg xmlns="http://www.w3.org/2000/svg"><rect width="2"/></svg>'])


def test_kept_bridge_reads_shapes_between_jobs(tmp_path):
    """``paths FOLDER`` in the ``--serve`` bridge: strokes as JSON, errors as messages, the
    same process before and after, and a plug-in from another version refused."""
    from patina.hosts import Bridge

    svgs = ['<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 L4 0 L4 2"/></svg>']
    kept = Bridge(sys.executable, patina.__version__)
    try:
        assert kept.paths(svgs) == [[[[[0, 0], [4, 0], [4, 2]], [[0, 0], [4, 0], [4, 2]],
                                      False]]]
        process = kept._proc
        with pytest.raises(JobError, match="vector shape Patina cannot read"):
            kept.paths(['<svg xmlns="http://www.w3.org/2000/svg"><rect width="2"/></svg>'])
        assert kept.paths(svgs + svgs)[1] == kept.paths(svgs)[0]
        assert kept._proc is process and kept.alive
    finally:
        kept.close()
    other = Bridge(sys.executable, "0.0.1")
    try:
        with pytest.raises(JobError, match=r"installed from Patina 0\.0\.1 but the bridge"):
            other.paths(svgs)
    finally:
        other.close()
    folder = tmp_path / "job"
    folder.mkdir()
    (folder / "paths.json").write_text(json.dumps({"version": patina.__version__,
                                                   "svgs": {"a": 1}}))
    out = subprocess.run([sys.executable, "-m", "patina.hosts.server", "--serve"],
                         input=f"paths {folder}\n", capture_output=True, text=True, timeout=120)
    assert out.returncode == 0
    assert out.stdout.startswith("error bridge: expected a list of SVG texts")
    assert not (folder / "strokes.json").exists()
