"""``patina stains``: files in, files out, one-line errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

import patina
from patina.cli import main
from patina.image import load, save

WALL = np.full((60, 80, 3), 0.7, np.float32)
SVG = """<svg xmlns="http://www.w3.org/2000/svg"
     xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" width="80" height="60">
  <path id="source-1" d="M 10 5 H 70"/>
  <path id="p2" inkscape:label="terminal-low" d="M 0 40 L 80 40"/>
  <path id="mesh" d="M 2 2 L 78 2 L 78 58 L 2 58 Z"/>
</svg>"""


@pytest.fixture
def wall(tmp_path):
    path = tmp_path / "wall.png"
    save(path, WALL)
    return path


def test_cli_writes_composite_deposits_and_layer(tmp_path, wall):
    out, dep, lay = tmp_path / "out.png", tmp_path / "d.png", tmp_path / "l.png"
    code = main(["stains", str(wall), "--source", "10,5 70,5", "--terminal", "0,40 80,40",
                 "--out", str(out), "--deposits", str(dep), "--layer", str(lay),
                 "--color", "#203040", "--absorptivity", "0", "--seed", "2", "--quiet"])
    assert code == 0
    expected = patina.water_stains(WALL, [np.array([[10.0, 5.0], [70.0, 5.0]])],
                                   [np.array([[0.0, 40.0], [80.0, 40.0]])], color="#203040",
                                   absorptivity=0.0, seed=2)
    raw = cv2.imread(str(dep), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.shape == (60, 80)
    np.testing.assert_allclose(raw / 65535.0, 1 - np.exp(-expected.density), atol=1 / 65535)
    layer = load(lay)
    assert layer.shape == (60, 80, 4)
    np.testing.assert_allclose(layer[:, :, 3], expected.layer[:, :, 3], atol=1 / 255)
    np.testing.assert_allclose(load(out), expected.composite, atol=1 / 255)
    assert raw[45:].max() == 0  # below the terminal line


def test_cli_reads_roles_from_svg(tmp_path, wall):
    svg = tmp_path / "paths.svg"
    svg.write_text(SVG)
    out = tmp_path / "out.png"
    assert main(["stains", str(wall), "--paths", str(svg), "--out", str(out), "--quiet",
                 "--absorptivity", "0", "--deposits", str(tmp_path / "d.png")]) == 0
    expected = patina.water_stains(WALL, [np.array([[10.0, 5.0], [70.0, 5.0]])],
                                   [np.array([[0.0, 40.0], [80.0, 40.0]])],
                                   mesh=[[2, 2], [78, 2], [78, 58], [2, 58]], absorptivity=0.0)
    np.testing.assert_allclose(load(out), expected.composite, atol=1 / 255)
    raw = cv2.imread(str(tmp_path / "d.png"), cv2.IMREAD_UNCHANGED)
    assert raw[:, :2].max() == 0 and raw[45:].max() == 0 and raw.max() > 0


def test_cli_color_at_and_parameters(tmp_path, wall):
    out = tmp_path / "out.png"
    assert main(["stains", str(wall), "--source", "10,5 70,5", "--out", str(out), "--quiet",
                 "--color-at", "3,3", "--water-amount", "50", "--particle-size", "2",
                 "--roughness", "0", "--deposition-amount", "0.5",
                 "--resolvability", "0.9"]) == 0
    # The colour is picked from the file's 8-bit values, so compare with the loaded photo.
    expected = patina.water_stains(load(wall), [np.array([[10.0, 5.0], [70.0, 5.0]])],
                                   color_at=(3, 3), water_amount=50, particle_size=2,
                                   roughness=0, deposition_amount=0.5, resolvability=0.9)
    np.testing.assert_allclose(load(out), expected.composite, atol=1 / 255)


@pytest.mark.parametrize("model", ["realistic", "thesis"])
def test_cli_model_and_layer_blend(tmp_path, wall, model):
    out, lay = tmp_path / "out.png", tmp_path / "l.png"
    assert main(["stains", str(wall), "--source", "10,5 70,5", "--out", str(out), "--quiet",
                 "--layer", str(lay), "--model", model, "--deposition-amount", "0.6"]) == 0
    expected = patina.water_stains(WALL, [np.array([[10.0, 5.0], [70.0, 5.0]])], model=model,
                                   deposition_amount=0.6, seed=0)
    np.testing.assert_allclose(load(out), expected.composite, atol=1 / 255)
    layer, photo = load(lay), load(wall)
    a, c = layer[:, :, 3:], layer[:, :, :3]
    # The layer on the photo in its blend mode (Multiply / Normal) gives --out.
    blended = photo * (1 - a * (1 - c)) if model == "realistic" else photo * (1 - a) + c * a
    assert expected.blend == ("multiply" if model == "realistic" else "normal")
    np.testing.assert_allclose(blended, load(out), atol=2 / 255)
    assert np.abs(load(out) - photo).max() > 0.1


@pytest.mark.parametrize("extra, message", [
    (["--source", "10,5 10,5"],
     "--source: expected a line of non-zero length, got [[10.0, 5.0], [10.0, 5.0]]"),
    (["--source", "90,5 95,5"],
     "--source: expected a line crossing the 80 x 60 image, got [[90.0, 5.0], [95.0, 5.0]]"),
    (["--source", "10,5 70,5", "--mesh", "0,0 40,20 60,30 0,59"],
     "--mesh: expected four corners forming a convex quadrilateral (top-left, top-right, "
     "bottom-right, bottom-left), got [[0.0, 0.0], [40.0, 20.0], [60.0, 30.0], [0.0, 59.0]] "
     "(three are collinear, two coincide, or the order crosses over)"),
    (["--source", "10,5 70,5", "--mesh", "0,0 40,20 79,40"],
     "--mesh: expected 4 corner points (TL, TR, BR, BL) or 16 points row by row, got '3 points'"),
    (["--source", "10,5 70,5", "--absorptivity", "3"],
     "--absorptivity: expected a number in [0, 1], got 3.0"),
    (["--source", "10,5 70,5", "--mesh", "10,20 70,20 70,55 10,55"],
     "--source: expected source lines on the control mesh, got '1 line(s) entirely off it'"),
    ([], "--source: expected at least one source line (--source or a 'source' path in "
         "--paths), got None"),
])
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, wall, capsys, extra, message):
    out = tmp_path / "out.png"
    assert main(["stains", str(wall), "--out", str(out), "--quiet", *extra]) == 2
    assert capsys.readouterr() == ("", f"patina stains: error: {message}\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wall.png"]


def test_cli_refuses_to_overwrite_its_input(wall, capsys):
    assert main(["stains", str(wall), "--source", "10,5 70,5", "--out", str(wall),
                 "--quiet"]) == 2
    assert capsys.readouterr().err == (
        f"patina stains: error: --out: expected an output file that is not one of the inputs, "
        f"got {str(wall)!r} (refusing to overwrite an input)\n")
    np.testing.assert_allclose(load(wall), WALL, atol=1 / 255)


def test_demo_panels_show_stains(demo_panels):
    from patina.commands import stains

    panels = [p for p in demo_panels if p.command == "stains"]
    assert [p.title for p in panels] == [s[0] for s in stains.demo_scenes()]
    for (_, sample, kwargs), panel in zip(stains.demo_scenes(), panels, strict=True):
        original = patina.samples.load_sample(sample)
        np.testing.assert_array_equal(panel.image, original)
        assert panel.result.shape == original.shape
        changed = np.abs(panel.result - original).max(axis=2) > 0.02
        assert 0.01 < changed.mean() < 0.6
        # The source lines are drawn in the source colour where they lie.
        x, y = np.round(kwargs["sources"][0].mean(axis=0)).astype(int)
        np.testing.assert_allclose(panel.controls[y, x], [0, 230 / 255, 1, 1], atol=1e-6)
        mesh = np.all(np.abs(panel.controls - [1, 220 / 255, 0, 1]) < 1e-6, axis=2)
        assert ("mesh" in kwargs) == bool(mesh.any())


def test_host_job_blends_the_layer_as_the_core_composites():
    from patina.hosts import JOBS

    output = JOBS["water_stains"].outputs[0]
    result = patina.water_stains(WALL, [np.array([[10.0, 5.0], [70.0, 5.0]])])
    assert (output.blend, output.space, output.opacity) == (result.blend, "perceptual", 1.0)
