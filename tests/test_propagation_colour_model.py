"""The fusion's colour models: GrabCut's mixtures as a second data term beside the network's."""

import functools

import numpy as np
import pytest

from patina.propagation.colour_model import colour_costs, fuse_with_colour
from patina.propagation.graphcut import PixelGraph, data_costs, fuse_labels

_BLUE, _ORANGE, _WHITE = (0.1, 0.2, 0.8), (0.9, 0.5, 0.1), (0.95, 0.95, 0.95)


@pytest.fixture
def chest():
    """An object of orange and white stripes with a plain white part (an animal's chest)
    on blue; the network's maps are right except on the white part, which they give to
    the background at p = 0.98, as the network does where it extrapolates from strokes
    that missed it."""
    rng = np.random.default_rng(0)
    image = np.empty((80, 100, 3), np.float32)
    image[:] = _BLUE
    stripes = np.arange(10, 36)
    image[10:50, stripes] = np.where(((stripes - 10) // 4 % 2 == 0)[:, None], _ORANGE, _WHITE)
    image[10:50, 36:50] = _WHITE
    image += rng.normal(0, 0.02, image.shape).astype(np.float32)
    image = np.clip(image, 0, 1)
    truth = np.zeros((80, 100), bool)
    truth[10:50, 10:50] = True
    p_object = np.where(truth, 0.98, 0.02)
    p_object[10:50, 36:50] = 0.02
    probabilities = np.stack([p_object, 1 - p_object], axis=2)
    strokes = np.full((80, 100), -1, np.int32)
    strokes[30, 12:34] = 0  # across the stripes: the stroke has both colours
    strokes[70, 10:90] = 1
    return image, probabilities, strokes, truth


def _fuse(image, strokes, segments=None):
    return functools.partial(fuse_labels, strokes=strokes, graph=PixelGraph.from_image(image),
                             smoothness=40.0, segments=segments)


@pytest.mark.parametrize("start_iterations", [0, 5])
def test_colour_models_recover_a_part_the_network_gives_away(chest, start_iterations):
    # From the network's cut or from GrabCut's start: the stroke's white stripes carry
    # the white part into the object's mixture either way. (From GrabCut's start a
    # stroke on the orange stripes only would leave the white to the background.)
    image, probabilities, strokes, truth = chest
    fuse = _fuse(image, strokes)
    alone = fuse_with_colour(image, probabilities, strokes, fuse, iterations=0,
                             start_iterations=start_iterations,
                             rng=np.random.default_rng(0)).labels
    fused = fuse_with_colour(image, probabilities, strokes, fuse,
                             start_iterations=start_iterations,
                             rng=np.random.default_rng(0)).labels
    part = np.zeros_like(truth)
    part[10:50, 36:50] = True
    assert np.mean(alone[part] == 0) < 0.05  # the network's term alone follows its mistake
    assert np.mean(fused[part] == 0) > 0.95  # the colour models take the white part back
    assert np.mean((fused == 0) == truth) > 0.99
    assert np.all(fused[strokes >= 0] == strokes[strokes >= 0])


def test_no_iterations_is_the_network_fusion_and_a_seed_repeats(chest):
    image, probabilities, strokes, _ = chest
    fuse = _fuse(image, strokes)
    alone = fuse_with_colour(image, probabilities, strokes, fuse, iterations=0,
                             rng=np.random.default_rng(0))
    np.testing.assert_array_equal(alone.labels, fuse(probabilities).labels)
    runs = [fuse_with_colour(image, probabilities, strokes, fuse,
                             rng=np.random.default_rng(3)).labels for _ in range(2)]
    np.testing.assert_array_equal(*runs)


def test_each_cut_gets_the_data_term_of_its_maps(chest):
    # The combined term goes to the cut as costs made from D, not from the maps exp(-D):
    # they must be the maps' own -ln p, capped at the fusion's floor as the network's is.
    image, probabilities, strokes, _ = chest
    fuse = _fuse(image, strokes)
    seen = []

    def recording(maps, *, cost, **options):
        seen.append((maps, cost))
        return fuse(maps, cost=cost, **options)

    fuse_with_colour(image, probabilities, strokes, recording, rng=np.random.default_rng(0))
    assert len(seen) == 3  # the network's cut, then one per colour iteration
    for maps, cost in seen:
        np.testing.assert_allclose(cost, data_costs(maps), rtol=0, atol=1e-12)
        assert cost.max() <= -np.log(1e-4) + 1e-12
    maps = seen[-1][0]
    np.testing.assert_allclose(maps.sum(axis=2), 1.0, atol=1e-12)
    assert (maps < 1e-4).any()  # the cap is reached: the colour term is confident somewhere


@pytest.fixture
def jacket():
    """A face stroked as the object above a jacket of its own colour that no stroke
    covers, on foliage stroked as the background (label 0 here, holding the border);
    the network extends the face's label over the jacket at p = 0.98."""
    rng = np.random.default_rng(4)
    image = np.empty((80, 100, 3), np.float32)
    image[:] = (0.2, 0.45, 0.15)
    image[15:45, 35:65] = (0.9, 0.7, 0.6)  # the face
    image[45:80, 25:75] = (0.55, 0.55, 0.6)  # the jacket
    image += rng.normal(0, 0.02, image.shape).astype(np.float32)
    image = np.clip(image, 0, 1)
    face = np.zeros((80, 100), bool)
    face[15:45, 35:65] = True
    jacket = np.zeros_like(face)
    jacket[45:80, 25:75] = True
    p_face = np.where(face | jacket, 0.98, 0.02)
    probabilities = np.stack([1 - p_face, p_face], axis=2)
    strokes = np.full((80, 100), -1, np.int32)
    strokes[20:40, 50] = 1
    strokes[5, 5:95] = strokes[10:70, 8] = 0
    return image, probabilities, strokes, face, jacket


def test_grabcut_start_leaves_an_unstroked_part_of_new_colours_to_the_background(jacket):
    # Where the alternation starts decides an ambiguous part (module doc): from the
    # network's cut the jacket's colours join the face's mixture and stay; from GrabCut's
    # start (unstroked = the border's label) the face's mixture never takes them.
    image, probabilities, strokes, face, jacket = jacket
    fuse = _fuse(image, strokes)
    grid = _fuse(image, strokes)
    network_start = fuse_with_colour(image, probabilities, strokes, fuse,
                                     rng=np.random.default_rng(0)).labels
    grabcut_start = fuse_with_colour(image, probabilities, strokes, fuse, start=grid,
                                     start_iterations=5, rng=np.random.default_rng(0)).labels
    assert np.mean(network_start[jacket] == 1) > 0.95
    assert np.mean(grabcut_start[jacket] == 0) > 0.95
    assert np.mean(grabcut_start[face] == 1) > 0.95
    assert np.all(grabcut_start[strokes >= 0] == strokes[strokes >= 0])


def test_grabcut_start_cuts_with_the_colour_term_alone_and_an_update_resumes(jacket):
    image, probabilities, strokes, _, _ = jacket
    fuse = _fuse(image, strokes)
    starts, cuts = [], []

    def start(maps, *, cost, **options):
        starts.append(options)
        return fuse(maps, cost=cost, **options)

    def recording(maps, *, cost, previous=None, **options):
        cuts.append(previous)
        return fuse(maps, cost=cost, previous=previous, **options)

    fuse_with_colour(image, probabilities, strokes, recording, start=start, start_iterations=3,
                     rng=np.random.default_rng(0))
    assert len(starts) == 3 and starts[0]["previous"] is None
    assert all(options["previous"] is not None for options in starts[1:])
    assert len(cuts) == 2 and cuts[0] is None and cuts[1] is not None
    # An update (a previous fusion) resumes from its labels: no start, no network's cut;
    # without a start it begins with the network's cut resumed from it.
    cuts.clear()
    last = fuse(probabilities)
    fuse_with_colour(image, probabilities, strokes, recording, start=start, start_iterations=3,
                     previous=last, rng=np.random.default_rng(0))
    assert len(starts) == 3 and len(cuts) == 2 and cuts[0] is last
    cuts.clear()
    fuse_with_colour(image, probabilities, strokes, recording, previous=last,
                     rng=np.random.default_rng(0))
    assert len(cuts) == 3 and cuts[0] is last


def test_colour_costs_favour_each_labels_own_colours():
    rng = np.random.default_rng(1)
    image = np.empty((30, 40, 3), np.float32)
    image[:, :20], image[:, 20:] = _ORANGE, _BLUE
    image += rng.normal(0, 0.02, image.shape).astype(np.float32)
    labels = np.zeros((30, 40), np.int64)
    labels[:, 20:] = 1
    cost = colour_costs(image, labels, 2, rng=rng).reshape(30, 40, 2)
    assert np.all(cost.min(axis=2) == 0.0)
    assert np.all(cost[:, :20, 0] == 0) and np.all(cost[:, 20:, 1] == 0)
    assert cost[:, :20, 1].min() > 5 and cost[:, 20:, 0].min() > 5  # nats


def test_three_labels_with_superpixels_keep_strokes_and_colours():
    from skimage.segmentation import slic

    rng = np.random.default_rng(2)
    image = np.empty((60, 90, 3), np.float32)
    image[:, :30], image[:, 30:60], image[:, 60:] = _ORANGE, _WHITE, _BLUE
    image += rng.normal(0, 0.02, image.shape).astype(np.float32)
    image = np.clip(image, 0, 1)
    truth = np.repeat(np.arange(3), 30)[None].repeat(60, axis=0)
    # Maps that blur the three regions into each other: right only near the strokes.
    x = np.arange(90)
    p = np.stack([np.exp(-((x - c) / 25.0) ** 2) for c in (10, 45, 80)], axis=1) + 0.05
    probabilities = np.broadcast_to((p / p.sum(axis=1, keepdims=True))[None], (60, 90, 3))
    strokes = np.full((60, 90), -1, np.int32)
    strokes[10:50, 10], strokes[10:50, 45], strokes[10:50, 80] = 0, 1, 2
    segments = slic(image, n_segments=60, start_label=0).astype(np.int32)
    fused = fuse_with_colour(image, probabilities, strokes, _fuse(image, strokes, segments),
                             rng=np.random.default_rng(0)).labels
    assert set(np.unique(fused)) == {0, 1, 2}
    assert np.all(fused[strokes >= 0] == strokes[strokes >= 0])
    assert np.mean(fused == truth) > 0.98


def test_a_start_from_maps_takes_its_labels_from_the_start_maps_when_given(jacket):
    # GrabCut's start from the maps' labels: the data term's maps (the jacket the face's)
    # unless other maps are given for the start (the jacket the foliage's, as a learned
    # encoder's mask would give it); the start decides the ambiguous jacket.
    image, probabilities, strokes, face, jacket = jacket
    fuse = _fuse(image, strokes)
    p_face = np.where(face, 0.98, 0.02)
    others = np.stack([1 - p_face, p_face], axis=2)
    runs = [fuse_with_colour(image, probabilities, strokes, fuse, start=fuse, start_iterations=5,
                             start_from_maps=True, start_maps=maps,
                             rng=np.random.default_rng(0)).labels
            for maps in (None, probabilities, others)]
    assert np.array_equal(runs[0], runs[1])
    assert np.mean(runs[0][jacket] == 1) > 0.95
    assert np.mean(runs[2][jacket] == 0) > 0.95 and np.mean(runs[2][face] == 1) > 0.95
