"""DeepProp end to end: synthetic scenes with known answers, updates, applications, bad input."""

import dataclasses

import cv2
import numpy as np
import pytest
import torch

import patina
from patina import InputError, Scribbles
from patina.errors import Cancelled
from patina.image import rgb_to_lab
from patina.propagation.estimate import superpixel_centres

NO_FUSION = patina.FusionOptions(refine=False)  # DeepProp alone
# The thesis's propagation, which gives a stroke's label to similar regions anywhere.
ANYWHERE = {"fusion": NO_FUSION, "smoothing": patina.SmoothingOptions(connected=False)}
WHOLE = patina.LearningOptions(update="whole")  # updates retrain the whole network


def _f1(pred, truth):
    tp = np.sum(pred & truth)
    precision, recall = tp / max(pred.sum(), 1), tp / truth.sum()
    return 2 * precision * recall / max(precision + recall, 1e-9)


@pytest.fixture(scope="module")
def texture_scene():
    """Quadrants of horizontal and vertical stripes with the same two grey values."""
    n = 64
    yy, xx = np.mgrid[:n, :n]
    horizontal = np.where(yy % 2 == 0, 0.2, 0.8)
    vertical = np.where(xx % 2 == 0, 0.2, 0.8)
    truth = (yy < n // 2) == (xx < n // 2)  # top-left and bottom-right: horizontal stripes
    image = np.where(truth, horizontal, vertical).astype(np.float32)
    labels = np.full((n, n), -1, np.int32)
    labels[4:28, 8:10] = 0  # top-left quadrant only
    labels[4:28, 40:42] = 1  # top-right quadrant only
    return image, Scribbles.from_labels(labels), truth


def test_texture_separates_regions_of_one_colour(texture_scene):
    image, strokes, truth = texture_scene
    seg = patina.segment(image, strokes, fusion=patina.FusionOptions(refine=False))
    assert _f1(seg.labels == 0, truth) >= 0.9
    # Colour-only propagation (IP without the spatial term) cannot tell the stripes apart.
    colour_only = patina.segment(image, strokes, method="ip",
                                 estimation=patina.EstimationOptions(sigma_s=0.0),
                                 fusion=NO_FUSION)
    assert _f1(colour_only.labels == 0, truth) < 0.8


@pytest.fixture(scope="module")
def two_squares():
    image = np.zeros((48, 64, 3), np.float32)
    image[18:30, 6:18] = 1.0
    image[18:30, 46:58] = 1.0
    labels = np.full((48, 64), -1, np.int32)
    labels[22:26, 9:15] = 0
    labels[22:26, 49:55] = 1
    labels[3:6, 5:60] = 2
    labels[41:44, 5:60] = 2
    colors = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    return image, Scribbles(labels, colors)  # labels as numbered here


def test_spatial_features_separate_objects_of_one_colour(two_squares):
    image, strokes = two_squares
    seg = patina.segment(image, strokes, fusion=patina.FusionOptions(refine=False))
    assert np.mean(seg.labels[18:30, 6:18] == 0) >= 0.9
    assert np.mean(seg.labels[18:30, 46:58] == 1) >= 0.9
    assert np.mean(seg.labels[34:48] == 2) >= 0.9
    np.testing.assert_allclose(seg.probabilities.sum(axis=2), 1.0, atol=1e-5)
    assert seg.probabilities.dtype == np.float32 and seg.labels.dtype == np.int32
    np.testing.assert_array_equal(seg.labels, np.argmax(seg.probabilities, axis=2))
    assert seg.mask(1).shape == (48, 64)


def test_deepprop_alone_gives_regions_cut_off_from_their_strokes_to_their_neighbours(
        two_squares):
    # The right square, of the left's colour, has no stroke of its own: the thesis's
    # propagation gives it the left's label; DeepProp alone (connected, the default) gives
    # it to the background around it, as the fusion does.
    image, strokes = two_squares
    colors = strokes.colors[[0, 2]]
    first = np.where(strokes.labels == 2, 1, np.where(strokes.labels == 1, -1, strokes.labels))
    first = Scribbles(first.astype(np.int32), colors)
    thesis = patina.Propagator(image, **ANYWHERE).fit(first).predict()
    assert np.mean(thesis.labels[18:30, 46:58] == 0) >= 0.5
    alone = patina.Propagator(image, fusion=NO_FUSION).fit(first).predict()
    assert np.mean(alone.labels[18:30, 46:58] == 1) >= 0.9
    assert np.mean(alone.labels[18:30, 6:18] == 0) >= 0.9
    np.testing.assert_array_equal(alone.labels, np.argmax(alone.probabilities, axis=2))
    np.testing.assert_allclose(alone.probabilities.sum(axis=2), 1.0, atol=1e-5)
    np.testing.assert_allclose(np.sort(alone.probabilities, axis=2),
                               np.sort(thesis.probabilities, axis=2))  # swapped, not changed
    on = first.labels >= 0
    assert np.all(alone.labels[on] == first.labels[on])


def test_refined_segmentation_keeps_strokes_and_regions(two_squares):
    image, strokes = two_squares
    seg = patina.segment(image, strokes)
    on = strokes.labels >= 0
    assert np.mean(seg.labels[on] == strokes.labels[on]) >= 0.99
    assert np.mean(seg.labels[18:30, 6:18] == 0) >= 0.9


def test_same_seed_same_result_and_grey_input(two_squares):
    image, strokes = two_squares
    grey = image[:, :, 0]
    first = patina.segment(grey, strokes, seed=3)
    cv2.randu(np.empty(100), 0, 1)  # OpenCV's global generator must not matter
    second = patina.segment(grey, strokes, seed=3)
    np.testing.assert_array_equal(first.probabilities, second.probabilities)
    assert np.mean(first.labels[18:30, 6:18] == 0) >= 0.9


def test_update_adds_and_removes_labels_like_a_fresh_fit(two_squares):
    image, strokes = two_squares
    three = strokes.labels.copy()
    two = np.where(three == 1, -1, three)  # the right square's stroke not drawn yet
    colors = strokes.colors
    two = np.where(two == 2, 1, two)
    prop = patina.Propagator(image, fusion=NO_FUSION).fit(Scribbles(two, colors[[0, 2]]))
    assert prop.predict().n_labels == 2
    prop.update(strokes)
    updated = prop.predict()
    fresh = patina.Propagator(image, fusion=NO_FUSION).fit(strokes).predict()
    assert prop.net.n_labels == 3 and len(prop.epochs) == 1  # warm start: one stage
    assert np.mean(updated.labels == fresh.labels) >= 0.95
    np.testing.assert_allclose(updated.colors, fresh.colors)
    # Remove the background label: its estimator row goes, the others stay.
    fewer = np.where(three == 2, -1, three)
    prop.update(Scribbles(fewer, colors[:2]))
    assert prop.net.n_labels == 2
    result = prop.predict()
    assert result.labels[24, 12] == 0 and result.labels[24, 52] == 1


def test_update_trains_the_head_on_cached_features_and_learns_the_new_stroke(two_squares):
    image, strokes = two_squares
    # First the background and the left square: the right one, of the same colour, takes
    # the left's label; a background stroke is then drawn on it, which the update must learn.
    colors = strokes.colors[[0, 2]]
    first = np.where(strokes.labels == 2, 1, np.where(strokes.labels == 1, -1, strokes.labels))
    first = first.astype(np.int32)
    prop = patina.Propagator(image, **ANYWHERE).fit(Scribbles(first, colors))
    before = prop.predict()
    assert np.mean(before.labels[18:30, 46:58] == 0) >= 0.5
    extractor = [p.detach().clone() for p in prop.net.vfe.parameters()]
    cached = len(prop._cache.index)
    # The stroke runs on over the background below, which the network labels right
    # already: it is not contradicted (see the next test), so only the head trains.
    more = np.where(strokes.labels == 1, 1, first).astype(np.int32)
    more[32:35, 40:60] = 1
    prop.update(Scribbles(more, colors))
    after = prop.predict()
    assert len(prop.epochs) == 1 and prop.trained == "head"
    for old, new in zip(extractor, prop.net.vfe.parameters(), strict=True):
        assert torch.equal(old, new)  # the feature extractors keep their parameters
    assert len(prop._cache.index) > cached  # the new stroke's features joined the cache
    assert np.mean(after.labels[18:30, 46:58] == 1) >= 0.9
    assert np.mean(after.labels[18:30, 6:18] == 0) >= 0.9
    on = more >= 0
    assert np.mean(after.labels[on] == more[on]) >= 0.95
    # The thesis's whole-network update is still there.
    whole = patina.Propagator(image, **ANYWHERE, learning=WHOLE).fit(Scribbles(first, colors))
    whole.update(Scribbles(more, colors))
    assert np.mean(whole.predict().labels[18:30, 46:58] == 1) >= 0.9


def _corrected_squares(two_squares):
    """The right square first takes the left's label (same colour, no stroke of its own);
    then a background stroke on it alone, which the network labels none of right."""
    image, strokes = two_squares
    colors = strokes.colors[[0, 2]]
    first = np.where(strokes.labels == 2, 1, np.where(strokes.labels == 1, -1, strokes.labels))
    more = np.where(strokes.labels == 1, 1, first).astype(np.int32)
    return image, Scribbles(first.astype(np.int32), colors), Scribbles(more, colors)


@pytest.mark.parametrize("refine", [False, True])
def test_a_contradicted_update_trains_the_head_to_the_fresh_fits_answer(
        two_squares, refine):
    image, first, more = _corrected_squares(two_squares)
    prop = patina.Propagator(image, fusion=patina.FusionOptions(refine=refine)).fit(first)
    prop.predict()  # (the fusion's connectivity step gives the square to the background)
    assert np.mean(prop.estimate()[18:30, 46:58].argmax(axis=2) == 0) >= 0.5  # the network
    extractor = [p.detach().clone() for p in prop.net.vfe.parameters()]
    prop.update(more)
    updated = prop.predict()
    assert prop.trained == "correction" and len(prop.epochs) == 1
    for old, new in zip(extractor, prop.net.vfe.parameters(), strict=True):
        assert torch.equal(old, new)  # from the learned parameters: the head alone trains
    fresh = patina.Propagator(image, fusion=patina.FusionOptions(refine=refine)).fit(more).predict()
    assert np.mean(updated.labels == fresh.labels) >= 0.95
    assert np.mean(updated.labels[18:30, 46:58] == 1) >= 0.9
    assert np.mean(updated.labels[18:30, 6:18] == 0) >= 0.9


def test_a_contradicted_whole_network_update_is_a_fresh_fit(two_squares):
    image, first, more = _corrected_squares(two_squares)
    prop = patina.Propagator(image, fusion=NO_FUSION, learning=WHOLE).fit(first)
    prop.update(more)
    updated = prop.predict()
    fresh = patina.Propagator(image, fusion=NO_FUSION).fit(more).predict()
    assert prop.trained == "fit" and len(prop.epochs) == 2  # both stages: started over
    np.testing.assert_array_equal(updated.probabilities, fresh.probabilities)


def test_large_images_are_fused_and_segmented_on_a_reduced_grid(two_squares):
    image, strokes = two_squares
    full = patina.Propagator(image).fit(strokes)
    reduced = patina.Propagator(image, fusion=patina.FusionOptions(fusion_pixels=1200)).fit(strokes)
    assert reduced.fusion_scale < 0.7
    assert reduced.segments.shape == image.shape[:2]
    result = reduced.predict()
    assert np.mean(result.labels == full.predict().labels) >= 0.95
    on = strokes.labels >= 0
    assert np.all(result.labels[on] == strokes.labels[on])


def test_the_reduced_grid_starts_above_the_grabcut_images_size():
    # 640 x 480 (the largest GrabCut image) is fused and segmented at its own size, at 1 %
    # superpixels; above 307,200 pixels the grid shrinks to 307,200 and SLIC is asked for
    # 4,000 superpixels (its grid of seeds gives about as many), scaled back to the image.
    small = patina.Propagator(np.zeros((480, 640, 3), np.float32))
    assert small.fusion_scale == 1.0
    assert patina.Propagator(np.zeros((481, 640, 3), np.float32)).fusion_scale < 1.0
    rng = np.random.default_rng(0)
    image = cv2.resize(rng.random((70, 100, 3)).astype(np.float32), (1000, 700))
    large = patina.Propagator(image)
    h, w = large.graph.shape
    assert 300_000 <= h * w <= 307_200
    assert large.segments.shape == (700, 1000)
    assert 3_600 <= large.segments.max() + 1 <= 4_400


def test_single_label_gives_the_whole_image():
    image = np.random.default_rng(0).random((20, 20, 3)).astype(np.float32)
    labels = np.full((20, 20), -1, np.int32)
    labels[5, 5:10] = 0
    seg = patina.segment(image, Scribbles.from_labels(labels))
    assert np.all(seg.labels == 0) and np.all(seg.probabilities == 1.0)


def test_bad_inputs_raise_input_error(two_squares):
    image, strokes = two_squares
    empty = np.zeros((48, 64, 4), np.float32)
    with pytest.raises(InputError, match="stroke"):
        patina.segment(image, empty)
    with pytest.raises(InputError, match="size"):
        patina.segment(image[:40], strokes)
    small_labels = np.full((8, 8), -1, np.int32)
    small_labels[1, 1], small_labels[6, 6] = 0, 1
    with pytest.raises(InputError, match="9 x 9"):
        patina.segment(np.zeros((8, 8)), Scribbles.from_labels(small_labels))
    nan = image.copy()
    nan[0, 0, 0] = np.nan
    with pytest.raises(InputError, match="finite"):
        patina.segment(nan, strokes)
    with pytest.raises(InputError, match="method"):
        patina.segment(image, strokes, method="magic")
    with pytest.raises(InputError, match=r"^batch_size: expected an integer in \[1, inf\], got 0$"):
        patina.segment(image, strokes, learning=patina.LearningOptions(batch_size=0))
    with pytest.raises(TypeError, match="no_such_option"):  # every option is a named keyword
        patina.segment(image, strokes, no_such_option=1)
    with pytest.raises(InputError, match="learning: expected a LearningOptions or None"):
        patina.segment(image, strokes, learning={"max_steps": 10})
    with pytest.raises(InputError, match="exposure"):
        patina.tone(image, strokes, [1.0])
    with pytest.raises(InputError, match=r"^colour_iterations: expected an integer"):
        patina.segment(image, strokes, fusion=patina.FusionOptions(colour_iterations=1.5))
    with pytest.raises(InputError, match=r"^grabcut_iterations: expected"):
        patina.segment(image, strokes, fusion=patina.FusionOptions(grabcut_iterations=-1))
    with pytest.raises(InputError, match=r"^network_weight: expected"):
        patina.segment(image, strokes, fusion=patina.FusionOptions(network_weight=0.0))


def test_rgba_stroke_layer_is_accepted(two_squares):
    image, strokes = two_squares
    layer = np.zeros((48, 64, 4), np.float32)
    on = strokes.labels >= 0
    layer[on, :3] = strokes.colors[strokes.labels[on]]
    layer[on, 3] = 1.0
    seg = patina.segment(image, layer, fusion=NO_FUSION)
    assert seg.n_labels == 3
    # Labels are numbered by first appearance in the layer: the background comes first.
    np.testing.assert_allclose(seg.colors, strokes.colors[[2, 0, 1]], atol=1 / 255)
    assert seg.labels[24, 12] == 1 and seg.labels[24, 52] == 2


def test_cancel_propagates(two_squares):
    image, strokes = two_squares

    def cancel(fraction, message):
        if fraction > 0.1:
            raise Cancelled("stopped by the test")

    with pytest.raises(Cancelled, match=r"^stopped by the test$"):
        patina.segment(image, strokes, progress=cancel)


def test_colorize_keeps_lightness_and_follows_strokes(two_squares):
    image, _ = two_squares
    grey = 0.2 + 0.6 * image[:, :, 0]
    labels = np.full((48, 64), -1, np.int32)
    labels[22:26, 9:15] = 0
    labels[4:6, 5:60] = 1
    strokes = Scribbles.from_labels(labels, np.array([[0.7, 0.45, 0.45], [0.45, 0.5, 0.7]]))
    for method in ("deepprop", "levin"):
        out = patina.colorize(grey, strokes, method=method)
        assert out.shape == (48, 64, 3) and out.dtype == np.float32
        lab = rgb_to_lab(out)
        grey_l = rgb_to_lab(np.repeat(grey[:, :, None], 3, axis=2))[:, :, 0]
        assert np.median(np.abs(lab[:, :, 0] - grey_l)) < 1.0
        assert lab[24, 12, 1] > 8  # reddish square (positive a*)
        assert lab[40, 30, 2] < -8  # bluish background (negative b*)


def test_recolor_keeps_alpha_and_kept_label(two_squares):
    image, strokes = two_squares
    rgba = np.concatenate([image * 0.5 + 0.25, np.full((48, 64, 1), 0.7, np.float32)], axis=2)
    rgba[18:30, 6:18, :3] = [0.8, 0.7, 0.2]
    out = patina.recolor(rgba, strokes, keep=[2])
    assert out.shape == rgba.shape
    np.testing.assert_array_equal(out[:, :, 3], rgba[:, :, 3])
    # The kept background keeps its (grey) colour; the left square turns the stroke colour.
    np.testing.assert_allclose(out[44, 30, :3], rgba[44, 30, :3], atol=0.02)
    # Out of gamut at the square's lightness, the stroke's red keeps its hue.
    a, b = rgb_to_lab(strokes.colors[None])[0, 0, 1:]
    new_a, new_b = rgb_to_lab(out[24:25, 12:13, :3])[0, 0, 1:]
    assert abs(np.degrees(np.arctan2(new_b, new_a) - np.arctan2(b, a))) < 10
    assert np.hypot(new_a, new_b) > 40


def test_tone_applies_exposure_per_region(two_squares):
    image, strokes = two_squares
    base = (0.2 + 0.3 * image).astype(np.float32)
    out = patina.tone(base, strokes, [1.0, 0.0, -1.0], method="levin")
    linear = patina.image.srgb_to_linear
    ratio_left = linear(out)[24, 12, 0] / linear(base)[24, 12, 0]
    ratio_bg = linear(out)[2, 30, 0] / linear(base)[2, 30, 0]
    assert ratio_left == pytest.approx(2.0, rel=0.05)
    assert ratio_bg == pytest.approx(0.5, rel=0.05)
    assert out[24, 52, 0] == pytest.approx(base[24, 52, 0], abs=0.01)
    curves = [None, np.array([[0, 0], [1, 0.5]]), None]
    halved = patina.tone(base, strokes, [0.0, 0.0, 0.0], method="levin", curves=curves)
    assert halved[24, 52, 0] == pytest.approx(base[24, 52, 0] / 2, abs=0.01)
    assert halved[24, 12, 0] == pytest.approx(base[24, 12, 0], abs=0.01)


def test_full_resolution_estimation_agrees_with_superpixels(two_squares):
    image, strokes = two_squares
    full = patina.Propagator(image, estimation=patina.EstimationOptions(superpixel_fraction=None),
                             fusion=NO_FUSION).fit(strokes)
    per_superpixel = patina.Propagator(image, fusion=NO_FUSION).fit(strokes)
    z_full, z_super = full.estimate(), per_superpixel.estimate()
    assert z_full.shape == z_super.shape == (48, 64, 3)
    # Same seed, same network: superpixel maps are the full maps sampled at the centres.
    centres = superpixel_centres(per_superpixel.segments)
    np.testing.assert_allclose(z_super.reshape(-1, 3)[centres], z_full.reshape(-1, 3)[centres],
                               atol=1e-5)
    assert len(np.unique(z_super[:, :, 0][per_superpixel.segments == 0])) == 1
    assert np.mean(np.argmax(z_full, 2) == np.argmax(z_super, 2)) >= 0.9


def test_update_through_a_single_label_and_back(two_squares):
    image, strokes = two_squares
    prop = patina.Propagator(image, fusion=NO_FUSION).fit(strokes)
    only_background = np.where(strokes.labels == 2, 0, -1).astype(np.int32)
    prop.update(Scribbles(only_background, strokes.colors[2:]))
    assert np.all(prop.predict().labels == 0)
    prop.update(strokes)
    assert prop.net.n_labels == 3 and len(prop.epochs) == 1
    result = prop.predict()
    assert result.labels[24, 12] == 0 and result.labels[24, 52] == 1 and result.labels[40, 30] == 2


def test_predict_again_keeps_the_fusion_until_the_network_or_options_change(two_squares,
                                                                              monkeypatch):
    import patina.propagation.propagator as module

    image, strokes = two_squares
    prop = patina.Propagator(image).fit(strokes)
    first = prop.predict()
    calls = []
    fuse = module.fuse_with_colour
    monkeypatch.setattr(module, "fuse_with_colour",
                        lambda *args, **kwargs: calls.append(1) or fuse(*args, **kwargs))
    # The colour models' alternation, run again on its own result, could move the labels:
    # an unchanged Propagator gives the same segmentation without another cut.
    again = prop.predict()
    assert calls == []
    np.testing.assert_array_equal(again.probabilities, first.probabilities)
    prop.fusion = dataclasses.replace(prop.fusion, smoothness=20.0)
    prop.predict()
    assert calls == [1]
    more = strokes.labels.copy()
    more[32:35, 40:60] = 2
    prop.update(Scribbles(more, strokes.colors))
    prop.predict()
    assert calls == [1, 1]
