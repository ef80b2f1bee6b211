"""The API convention of docs/api.md, checked across every method."""

import inspect

import numpy as np
import pytest

import patina
from patina import InputError, Scribbles, StainParameters
from patina.validate import check_seed

QUICK = patina.LearningOptions(max_epochs=2)
NO_FUSION = patina.FusionOptions(refine=False)

# Inputs a method may take positionally after ``image`` (docs/api.md, "Signature").
_INPUTS = {"scribbles", "sources", "terminals", "exposure", "roi", "least", "most", "exemplar",
           "exemplar_roi", "exemplar_least", "exemplar_most"}
_METHODS = [patina.segment, patina.colorize, patina.recolor, patina.tone, patina.water_stains,
            patina.Propagator, patina.weather, patina.deweather, patina.weathering_transfer,
            patina.WeatheringSession]


@pytest.mark.parametrize("method", _METHODS, ids=lambda m: m.__name__)
def test_every_method_has_one_signature_shape(method):
    params = list(inspect.signature(method).parameters.values())
    assert params[0].name == "image"
    positional = [p.name for p in params if p.kind == p.POSITIONAL_OR_KEYWORD]
    assert positional[0] == "image" and set(positional[1:]) <= _INPUTS
    keywords = {p.name: p.default for p in params if p.kind == p.KEYWORD_ONLY}
    assert keywords["seed"] == 0
    if method is not patina.Propagator:  # its fit/update/predict take progress
        assert keywords["progress"] is None


def test_no_public_signature_passes_options_through():
    """Every option is a named keyword (docs/api.md, "Options"): no ``**options``, no ``*args``
    in any public function or class of patina, and every option dataclass checks itself."""
    import dataclasses

    for name in patina.__all__:
        value = getattr(patina, name)
        if not callable(value) or (isinstance(value, type) and issubclass(value, BaseException)):
            continue
        for p in inspect.signature(value).parameters.values():
            assert p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL), (name, p.name)
        if dataclasses.is_dataclass(value) and name.endswith(("Options", "Parameters")):
            with pytest.raises(InputError):
                value(**{dataclasses.fields(value)[0].name: "not a value"})


def test_a_pipeline_takes_one_option_dataclass_per_step():
    prop = patina.Propagator(np.zeros((9, 9, 3), np.float32), fusion=NO_FUSION, learning=QUICK)
    assert (prop.fusion, prop.learning) == (NO_FUSION, QUICK)
    assert prop.estimation == patina.EstimationOptions()
    assert prop.smoothing == patina.SmoothingOptions()
    with pytest.raises(InputError, match="fusion: expected a FusionOptions or None"):
        patina.Propagator(np.zeros((9, 9, 3), np.float32), fusion={"refine": False})
    with pytest.raises(InputError, match="smoothness"):
        patina.FusionOptions(smoothness=-1.0)


@pytest.fixture(scope="module")
def scene():
    """Two halves with an alpha ramp, and a stroke on each half."""
    image = np.zeros((24, 32, 4), np.float32)
    image[:, :16, :3] = (0.7, 0.3, 0.2)
    image[:, 16:, :3] = (0.2, 0.4, 0.7)
    image[:, :, 3] = np.linspace(0.1, 1.0, 32, dtype=np.float32)
    labels = np.full((24, 32), -1, np.int32)
    labels[4:20, 5] = 0
    labels[4:20, 26] = 1
    colors = np.array([[0.9, 0.8, 0.1], [0.1, 0.8, 0.3]], np.float32)
    return image, Scribbles.from_labels(labels, colors)


@pytest.mark.parametrize("run", [
    lambda i, s: patina.segment(i, s, method="ip").label_image(),
    lambda i, s: patina.colorize(i, s, method="levin"),
    lambda i, s: patina.recolor(i, s, method="levin"),
    lambda i, s: patina.tone(i, s, [1.0, -1.0], method="levin"),
    lambda i, s: patina.water_stains(i, [np.array([[2.0, 2.0], [29.0, 2.0]])]).composite,
    lambda i, s: patina.weather(i, np.ones(i.shape[:2]), (3, 12), (28, 12), amount=1).image,
], ids=["segment", "colorize", "recolor", "tone", "water_stains", "weather"])
def test_alpha_passes_through_every_method(scene, run):
    image, strokes = scene
    before = image.copy()
    out = run(image, strokes)
    assert out.shape == image.shape and out.dtype == np.float32
    np.testing.assert_array_equal(out[:, :, 3], image[:, :, 3])
    np.testing.assert_array_equal(image, before)  # the caller's array is untouched


def test_colorize_of_grey_with_alpha_and_without(scene):
    image, strokes = scene
    grey = patina.image.luminance(image)
    plain = patina.colorize(grey, strokes, method="levin")
    assert plain.shape == (24, 32, 3)
    with_alpha = patina.colorize(np.dstack([grey, grey, grey, image[:, :, 3]]), strokes,
                                 method="levin")
    np.testing.assert_allclose(with_alpha[:, :, :3], plain, atol=1e-6)
    np.testing.assert_array_equal(with_alpha[:, :, 3], image[:, :, 3])
    # The stroke colours reach their halves: yellow-green left has more red than right.
    assert plain[12, 2, 0] > plain[12, 30, 0] + 0.1


def test_label_image_is_rgb_without_alpha(scene):
    image, strokes = scene
    seg = patina.segment(image[:, :, :3], strokes, method="ip")
    assert seg.alpha is None and seg.label_image().shape == (24, 32, 3)
    np.testing.assert_array_equal(seg.label_image()[12, 2], strokes.colors[0])
    np.testing.assert_array_equal(seg.colors, strokes.colors)


def test_seed_none_draws_a_seed_that_repeats_the_run():
    wall = np.full((48, 40, 3), 0.6, np.float32)
    wall[::6] = 0.3  # joints, so scattering has something to do
    sources = [np.array([[4.0, 3.0], [35.0, 3.0]])]
    first = patina.water_stains(wall, sources, seed=None, water_amount=60)
    second = patina.water_stains(wall, sources, seed=None, water_amount=60)
    assert first.seed != second.seed
    assert not np.array_equal(first.density, second.density)
    again = patina.water_stains(wall, sources, seed=first.seed, water_amount=60)
    np.testing.assert_array_equal(again.density, first.density)
    assert patina.water_stains(wall, sources, water_amount=60).seed == 0


def test_propagator_seed_none_draws_a_seed_that_repeats_the_run(scene):
    image, strokes = scene
    drawn = patina.segment(image, strokes, seed=None, learning=QUICK, fusion=NO_FUSION)
    assert drawn.seed != patina.Propagator(image, seed=None).seed
    again = patina.segment(image, strokes, seed=drawn.seed, learning=QUICK,
                           fusion=NO_FUSION)
    np.testing.assert_array_equal(again.probabilities, drawn.probabilities)
    assert patina.Propagator(image).seed == 0


def test_check_seed():
    assert check_seed(7) == 7
    drawn = {check_seed(None) for _ in range(4)}
    assert len(drawn) == 4 and all(0 <= s < 2**63 for s in drawn)
    with pytest.raises(InputError, match=r"^seed: expected an integer in \[0, "):
        check_seed(-1)
    with pytest.raises(InputError, match=r"^seed: expected an integer, got 1\.5$"):
        check_seed(1.5)


def test_water_stains_takes_params_or_keywords():
    wall = np.full((40, 32, 3), 0.6, np.float32)
    sources = [np.array([[4.0, 3.0], [27.0, 3.0]])]
    by_params = patina.water_stains(wall, sources,
                                    params=StainParameters(absorptivity=0.6, water_amount=50))
    by_keywords = patina.water_stains(wall, sources, absorptivity=0.6, water_amount=50)
    np.testing.assert_array_equal(by_params.density, by_keywords.density)
    assert by_params.params == StainParameters(absorptivity=0.6, water_amount=50)
    # A keyword overrides that field of params and keeps the others.
    mixed = patina.water_stains(wall, sources, params=StainParameters(absorptivity=0.6,
                                                                      water_amount=50),
                                absorptivity=0.1)
    assert mixed.params == StainParameters(absorptivity=0.1, water_amount=50)
    assert mixed.density.sum() > by_params.density.sum()  # less absorbed: longer streaks
    with pytest.raises(InputError, match=r"^params: expected a StainParameters or None, "
                                         r"got \{'absorptivity': 0\.6\}$"):
        patina.water_stains(wall, sources, params={"absorptivity": 0.6})
    with pytest.raises(InputError, match=r"^absorptivity: expected a number in \[0, 1\], "
                                         r"got 2\.0$"):
        patina.water_stains(wall, sources, params=StainParameters(), absorptivity=2.0)
