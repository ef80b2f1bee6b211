"""`patina install-plugin`, the doctor's report, the plug-in's copy of patina.hosts, the wheel."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from patina.commands import _host_gimp as gimp
from patina.commands import doctor, install_plugin
from patina.commands._plugins import hosts
from patina.errors import InputError
from patina.hosts import read_config

REPO = Path(__file__).resolve().parents[1]


def test_install_lays_out_the_plugin_as_gimp_requires(tmp_path):
    folder = gimp.install(tmp_path, sys.executable)
    script = folder / "patina-gimp.py"
    assert folder == tmp_path / "patina-gimp" and script.is_file()
    assert os.access(script, os.X_OK)
    assert script.read_text().startswith("#!/usr/bin/env python3\n")
    assert read_config(folder)["python"] == sys.executable
    assert sorted(p.name for p in (folder / "patina_hosts").glob("*.py")) == \
        ["__init__.py", "help.py", "jobs.py", "naming.py", "protocol.py", "remote.py",
         "roles.py"]
    # the Help button's pages, one per job (patina.hosts.help)
    assert (folder / "help" / "en" / "water_stains.html").is_file()
    # installing again replaces the folder
    (folder / "stale.txt").write_text("x")
    gimp.install(tmp_path, sys.executable)
    assert not (folder / "stale.txt").exists()


def test_the_copy_runs_a_job_through_the_bridge_without_numpy(tmp_path):
    folder = gimp.install(tmp_path, sys.executable)
    code = f"""
import sys
sys.modules["numpy"] = None          # a host Python without numpy
sys.path.insert(0, {str(folder)!r})
import patina_hosts as hosts
import struct
h, w = 24, 32
pixels = struct.pack(f"<{{h * w * 3}}f", *([0.5] * (h * w * 3)))
class Host:
    def image(self): return hosts.Raster(pixels, h, w, 3)
    def layer(self, name): return None
    def region(self): return None
    def paths(self): return [("source", [(2.0, 2.0), (30.0, 2.0)], [], False)]
request = hosts.collect("water_stains", Host(), {{"water_amount": 40.0}})
config = hosts.read_config({str(folder)!r})
result = hosts.run_remote(request, config["python"], config["version"])
name, layer = result.layers[0]
hosts.write_npy({str(tmp_path / "out.npy")!r}, layer)
print(name, layer.shape, "numpy" in sys.modules and sys.modules["numpy"] is None)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "Patina water stains (24, 32, 4) True"
    layer = np.load(tmp_path / "out.npy")
    assert layer[..., 3].max() > 0.05 and layer[..., 3].min() == 0.0


def test_doctor_reports_where_and_which_mode(tmp_path, monkeypatch):
    rows = dict(gimp.report(tmp_path))
    assert "not installed" in rows["gimp plug-in"]
    gimp.install(tmp_path, sys.executable)
    monkeypatch.setattr(gimp, "_gimp_python", lambda: sys.executable)
    rows = dict(gimp.report(tmp_path))
    assert rows["gimp plug-in"].endswith("patina-gimp.py (GIMP will find it)")
    assert rows["gimp mode"] == \
        f"in-process ({sys.executable} imports Patina {gimp.__version__})"
    monkeypatch.setattr(gimp, "_gimp_python", lambda: "/nonexistent/python3")
    assert dict(gimp.report(tmp_path))["gimp mode"] == \
        f"bridge through {sys.executable}"
    (tmp_path / "patina-gimp" / "patina-config.json").write_text('{"python": "/nonexistent"}')
    assert dict(gimp.report(tmp_path))["gimp mode"].startswith(
        "broken: the bridge Python fails")
    # GIMP's Python imports another Patina than the plug-in's: the bridge runs the jobs
    monkeypatch.setattr(gimp, "_gimp_python", lambda: sys.executable)
    assert dict(gimp.report(tmp_path))["gimp mode"].startswith("broken")
    (tmp_path / "patina-gimp" / "patina-gimp.py").chmod(0o644)
    assert "not executable" in dict(gimp.report(tmp_path))["gimp plug-in"]


def test_registry_doctor_and_install_command(tmp_path, monkeypatch):
    assert "gimp" in hosts() and hosts()["gimp"].label == "GIMP 3"
    monkeypatch.setenv("GIMP3_DIRECTORY", str(tmp_path / "gimp3"))
    assert hosts()["gimp"].folder() == tmp_path / "gimp3" / "plug-ins"
    rows = dict(doctor.report())
    assert rows["gimp plug-ins"] == f"{tmp_path / 'gimp3' / 'plug-ins'} (not created yet)"
    assert "not installed" in rows["gimp plug-in"]
    target = install_plugin.install("gimp")
    assert target == tmp_path / "gimp3" / "plug-ins" / "patina-gimp"
    assert dict(doctor.report())["gimp plug-in"].endswith("(GIMP will find it)")
    with pytest.raises(InputError, match="host: expected one of gimp"):
        install_plugin.install("photoshop")
    with pytest.raises(InputError, match="--python: expected a Python that can run"):
        install_plugin.install("gimp", tmp_path, "/nonexistent/python")


def test_doctor_and_install_plugin_do_not_import_each_other():
    for module, other in (("doctor", "install_plugin"), ("install_plugin", "doctor")):
        code = (f"import sys, patina.commands.{module}, patina.commands._plugins as p; p.hosts(); "
                f"print('patina.commands.{other}' in sys.modules)")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=120)
        assert out.stdout.strip() == "False", out.stderr


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The wheel CI built (``PATINA_WHEEL``), or one built here from this checkout."""
    if os.environ.get("PATINA_WHEEL"):
        return Path(os.environ["PATINA_WHEEL"])
    out = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                    "--no-build-isolation", "-w", str(out), str(REPO)], check=True, timeout=300)
    (found,) = out.glob("patina_imaging-*.whl")
    return found


def test_the_wheel_installs_the_plugins_from_its_package_data(wheel, tmp_path):
    fresh = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(fresh)], check=True)
    python = fresh / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q",
                    "--no-deps", "--no-index", str(wheel)], check=True, timeout=300)
    # the dependencies from this environment (its own Patina, an editable install, is not seen)
    site = next((fresh / "lib").glob("python3*/site-packages"))
    deps = next(p for p in map(Path, sys.path) if p.name == "site-packages" and
                (p / "numpy").is_dir())
    (site / "deps.pth").write_text(f"{deps}\n")
    where = subprocess.run([str(python), "-c", "import patina; print(patina.__file__)"],
                           capture_output=True, text=True, check=True).stdout.strip()
    assert Path(where).is_relative_to(fresh)
    plugins = tmp_path / "plug-ins"
    out = subprocess.run([str(fresh / "bin" / "patina"), "install-plugin", "gimp", "--dir",
                          str(plugins)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    installed = plugins / "patina-gimp"
    source = REPO / "plugins" / "gimp" / "patina-gimp" / "patina-gimp.py"
    assert (installed / "patina-gimp.py").read_bytes() == source.read_bytes()
    assert read_config(installed)["python"] == str(python)
    assert (installed / "patina_hosts" / "jobs.json").is_file()


def test_krita_install_lays_out_pykrita_and_enables_it(tmp_path, monkeypatch):
    from patina.commands import _host_krita as krita

    source = tmp_path / "src"
    (source / "patina_krita").mkdir(parents=True)
    (source / "patina_krita" / "__init__.py").write_text("# the plug-in\n")
    (source / "patina_krita.desktop").write_text("[Desktop Entry]\nX-KDE-Library=patina_krita\n")
    (source / "patina_krita.action").write_text("<ActionCollection/>\n")
    monkeypatch.setattr(krita, "plugin_source", lambda host: source)
    pykrita, kritarc = tmp_path / "krita" / "pykrita", tmp_path / "kritarc"
    kritarc.write_text("[General]\nA=1\n\n[python]\nenable_x=true\n\n[theme]\nT=2\n")
    assert dict(krita.report(pykrita, kritarc))["krita plug-in"].startswith("not installed")
    target = krita.install(pykrita, sys.executable, kritarc)
    assert target == pykrita / "patina_krita"
    assert (target / "__init__.py").is_file() and (pykrita / "patina_krita.desktop").is_file()
    assert (tmp_path / "krita" / "actions" / "patina_krita.action").is_file()
    assert (target / "patina_hosts" / "jobs.json").is_file()
    assert kritarc.read_text() == ("[General]\nA=1\n\n[python]\nenable_x=true\n"
                                   "enable_patina_krita=true\n\n[theme]\nT=2\n")
    rows = dict(krita.report(pykrita, kritarc))
    assert rows["krita plug-in"] == f"{target} (enabled)"
    assert rows["krita bridge"].startswith(sys.executable)
    kritarc.write_text("[python]\nenable_patina_krita=false\n")
    assert "not enabled" in dict(krita.report(pykrita, kritarc))["krita plug-in"]
