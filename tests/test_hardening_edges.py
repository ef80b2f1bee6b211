"""Hostile inputs at the edges: damaged files say one line, points on the last pixel are
inside, many paths are refused at once naming the cap, source lines leaving the image are
clipped (tests/test_stains_inputs.py)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import patina
from patina.inputs import svg


@pytest.fixture
def wall(tmp_path):
    path = tmp_path / "wall.png"
    rng = np.random.default_rng(0)
    Image.fromarray((rng.random((48, 64, 3)) * 255).astype(np.uint8)).save(path)
    return path


def _cli(*argv) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "patina", *map(str, argv)], capture_output=True,
                          text=True, timeout=120)


def test_a_truncated_png_gives_one_line_of_patinas_own(wall, tmp_path):
    data = wall.read_bytes()
    cut = tmp_path / "cut.png"
    cut.write_bytes(data[: len(data) // 2])
    run = _cli("stains", cut, "--source", "1,2 9,2", "--out", tmp_path / "o.png")
    # OpenCV's own warning (written by C to the process's stderr) is silenced.
    assert run.returncode == 2
    assert run.stderr.splitlines() == [
        f"patina stains: error: image: expected a readable PNG file, got '{cut}' "
        "(image file is truncated)"]
    assert not (tmp_path / "o.png").exists()


def test_any_point_inside_the_images_area_is_a_colour_pick():
    image = np.zeros((48, 64, 3), np.float32)
    image[-1, -1] = (1.0, 0.5, 0.25)
    line = [np.array([[10.0, 5.0], [50.0, 5.0]])]
    for at, inside in (((63.4, 47.4), True), ((-0.5, -0.5), True), ((63.5, 47.5), True),
                       ((63.6, 47.0), False), ((10.0, -0.6), False)):
        if inside:
            result = patina.water_stains(image, line, color_at=at)
            assert result.color.shape == (3,)
        else:
            with pytest.raises(patina.InputError, match="color_at: expected a point inside "
                               "the 64 x 48 image"):
                patina.water_stains(image, line, color_at=at)
    # The pick on the last pixel averages the 2 x 2 corner around it.
    corner = patina.water_stains(image, line, color_at=(63.4, 47.4)).color
    np.testing.assert_allclose(corner, np.float32([1.0, 0.5, 0.25]) / 4, atol=1e-6)


def test_many_paths_are_refused_at_once_naming_the_cap(wall, tmp_path):
    paths = "".join(f'<path id="source{i}" d="M {1 + i % 60} {1 + (i // 60) % 40} l 2 0"/>'
                    for i in range(5000))
    many = tmp_path / "many.svg"
    many.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" width="64" height="48">{paths}'
                    "</svg>")
    with pytest.raises(patina.InputError, match="at most 1,000 lines"):
        svg.read_paths(many)
    run = _cli("stains", wall, "--paths", many, "--out", tmp_path / "o.png")
    assert run.returncode == 2 and run.stderr.count("\n") == 1
    assert "--paths: expected at most 1,000 lines" in run.stderr
    # At the cap itself the file is read.
    capped = tmp_path / "capped.svg"
    capped.write_text(many.read_text().replace(paths, paths[: paths.index('<path id="source'
                                                                          f'{svg.MAX_LINES}"')]))
    assert len(svg.read_paths(capped)["source"]) == svg.MAX_LINES
