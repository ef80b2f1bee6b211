"""patina.water_stains: bad input is refused with InputError naming the argument."""

from __future__ import annotations

import numpy as np
import pytest

import patina

IMG = np.full((60, 80, 3), 0.5, np.float32)
LINE = [np.array([[10.0, 5.0], [70.0, 5.0]])]


def test_source_outside_the_image():
    with pytest.raises(patina.InputError, match=r"sources\[1\]: expected a line crossing"):
        patina.water_stains(IMG, [*LINE, np.array([[10.0, -3.0], [20.0, -3.0]])])
    with pytest.raises(patina.InputError, match=r"sources\[0\]: expected a line crossing"):
        patina.water_stains(IMG, [np.array([[79.5, 5.0], [95.0, 5.0]])])  # touches its edge


def test_a_source_line_leaving_the_image_is_clipped_at_it():
    # As a terminal line is: the part inside emits exactly as the clipped line does.
    leaving = patina.water_stains(IMG, [np.array([[10.0, 5.0], [95.0, 5.0]])])
    clipped = patina.water_stains(IMG, [np.array([[10.0, 5.0], [79.5, 5.0]])])
    assert leaving.particles == clipped.particles > 0
    np.testing.assert_array_equal(leaving.density, clipped.density)
    # An arc through the image and out of it and back: two pieces, both emitting.
    t = np.linspace(0.0, np.pi, 50)
    arc = np.stack([40 + 50 * np.cos(t), 30 - 40 * np.sin(t)], axis=1)
    result = patina.water_stains(IMG, [arc])
    assert result.particles > 0 and result.density[:, :20].max() > 0 and \
        result.density[:, 60:].max() > 0


def test_zero_length_lines():
    with pytest.raises(patina.InputError, match=r"sources\[0\]: expected a line of non-zero"):
        patina.water_stains(IMG, [np.array([[10.0, 5.0], [10.0, 5.0]])])
    with pytest.raises(patina.InputError, match=r"terminals\[0\]: expected a line of non-zero"):
        patina.water_stains(IMG, LINE, [np.array([[3.0, 40.0], [3.0, 40.0], [3.0, 40.0]])])


@pytest.mark.parametrize("lines, match", [
    ([], "at least one source line"),
    ("10,5 70,5", "a list of N x 2 polylines"),
    ([np.array([[10.0, 5.0]])], "N >= 2"),
    ([np.array([[10.0, 5.0, 1.0], [20.0, 5.0, 1.0]])], "N >= 2"),
    ([np.array([[10.0, np.nan], [20.0, 5.0]])], "finite coordinates"),
])
def test_malformed_sources(lines, match):
    with pytest.raises(patina.InputError, match=match):
        patina.water_stains(IMG, lines)


@pytest.mark.parametrize("mesh, match", [
    ([[0, 0], [40, 20], [80, 40], [0, 59]], "convex quadrilateral"),      # three collinear
    ([[0, 0], [79, 0], [79, 0], [0, 59]], "convex quadrilateral"),        # two coincide
    ([[0, 0], [79, 59], [79, 0], [0, 59]], "convex quadrilateral"),       # crossed order
    ([[0, 0], [79, 0], [79, 59]], "4 corner points or 16"),
    ([[0, 0], [79, 0], [79, 59], [0, 1e6]], "within one image size"),
])
def test_degenerate_mesh(mesh, match):
    with pytest.raises(patina.InputError, match=match):
        patina.water_stains(IMG, LINE, mesh=mesh)


def test_folded_sixteen_point_mesh():
    grid = np.stack(np.meshgrid(np.linspace(0, 79, 4), np.linspace(0, 59, 4)), -1)
    grid[1, 1] = [-70.0, -50.0]  # pulled out past the top-left corner: det J changes sign
    with pytest.raises(patina.InputError, match="does not fold"):
        patina.water_stains(IMG, LINE, mesh=grid.reshape(16, 2))


def test_sources_off_the_mesh():
    with pytest.raises(patina.InputError, match="source lines on the control mesh"):
        patina.water_stains(IMG, LINE, mesh=[[10, 20], [70, 20], [70, 55], [10, 55]])


@pytest.mark.parametrize("name, value", [
    ("water_amount", 0.0), ("water_amount", 1e5), ("particle_size", 0.0),
    ("particle_size", 6.0), ("absorptivity", -0.1), ("absorptivity", 1.5),
    ("roughness", -1.0), ("roughness", 11.0), ("deposition_amount", 2.0),
    ("resolvability", 1.01), ("resolvability", float("nan")), ("roughness", "5"),
])
def test_parameters_out_of_range(name, value):
    with pytest.raises(patina.InputError, match=f"^{name}: expected a number"):
        patina.water_stains(IMG, LINE, **{name: value})
    with pytest.raises(patina.InputError, match=f"^{name}:"):
        patina.StainParameters(**{name: value})


@pytest.mark.parametrize("kwargs, match", [
    ({"color": "#12345"}, "color: expected a hex colour"),
    ({"color": (1.0, 2.0, 0.0)}, "color: expected a hex string or an RGB"),
    ({"color_at": (100.0, 5.0)}, "color_at: expected a point inside"),
    ({"color_at": "here"}, "color_at"),
    ({"color": "#ffffff", "color_at": (1.0, 1.0)}, "not given together"),
    ({"seed": -1}, "seed"),
    ({"progress": 3}, "progress"),
    ({"preview": "yes"}, "preview"),
])
def test_bad_colour_seed_callbacks(kwargs, match):
    with pytest.raises(patina.InputError, match=match):
        patina.water_stains(IMG, LINE, **kwargs)


def test_bad_image():
    with pytest.raises(patina.InputError, match="image"):
        patina.water_stains(np.full((10, 10, 3), np.nan, np.float32), LINE)


def test_parameter_defaults_documented():
    p = patina.StainParameters()
    assert (p.water_amount, p.particle_size, p.absorptivity, p.roughness,
            p.deposition_amount, p.resolvability) == (600.0, 0.5, 0.2, 5.0, 0.15, 0.3)
    for name in ("water_amount", "particle_size", "absorptivity", "roughness",
                 "deposition_amount", "resolvability"):
        assert name in patina.StainParameters.__doc__
