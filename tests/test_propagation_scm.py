"""The Sparse Control Model baseline (``method="scm"``): known answers, sparsity, seeds, errors."""

import numpy as np
import pytest

import patina
from patina import InputError, Scribbles
from patina.propagation.instant import InstantPropagation
from patina.propagation.sparse_control import SparseControlModel, discrimination_scales

NO_FUSION = patina.FusionOptions(refine=False)  # the thesis's pipeline alone


def _two_regions(seed=0):
    """Noisy left/right halves of different colours, a vertical stroke in each."""
    rng = np.random.default_rng(seed)
    image = np.zeros((40, 60, 3), np.float32)
    image[:, :30] = (0.8, 0.3, 0.2)
    image[:, 30:] = (0.2, 0.4, 0.8)
    image = np.clip(image + rng.normal(0, 0.03, image.shape), 0, 1).astype(np.float32)
    labels = np.full((40, 60), -1, np.int32)
    labels[5:35, 8:10] = 0
    labels[5:35, 48:50] = 1
    truth = np.zeros((40, 60), bool)
    truth[:, :30] = True
    return image, labels, truth


def _same_colour_apart(seed=0):
    """Red object (label 0), blue background, and a second red object far right that is
    background (label 1), stroked only near its top: colour says 0 there, position 1."""
    rng = np.random.default_rng(seed)
    image = np.zeros((40, 90, 3), np.float32)
    image[:] = (0.2, 0.4, 0.8)
    image[:, :30] = image[:, 60:] = (0.8, 0.3, 0.2)
    image = np.clip(image + rng.normal(0, 0.03, image.shape), 0, 1).astype(np.float32)
    labels = np.full((40, 90), -1, np.int32)
    labels[5:35, 10:12] = 0
    labels[5:35, 45:47] = 1
    labels[6:14, 78:80] = 1
    truth = np.zeros((40, 90), bool)
    truth[:, :30] = True
    return image, labels, truth


def _fit(image, labels, **options):
    index = np.flatnonzero(labels.ravel() >= 0)
    return SparseControlModel(image, **options).fit(index, labels.ravel()[index], 2,
                                                     np.random.default_rng(0)), index


def test_feature_discrimination_separates_same_coloured_objects_by_position():
    image, labels, truth = _same_colour_apart()
    everywhere = np.arange(labels.size)
    accuracy = {}
    for discriminate in (False, True):
        model, _ = _fit(image, labels, discriminate=discriminate)
        fg = (model(everywhere).argmax(axis=1) == 0).reshape(truth.shape)
        accuracy[discriminate] = np.mean(fg == truth)
        right = np.mean(~fg[:, 60:])
        if discriminate:
            # Position grew (x most: the objects are apart in x), colour kept its weight.
            assert model.scales[3] > 3 and model.scales[3] > model.scales[4] > 1
            assert np.all(np.abs(model.scales[:3] - 1) < 0.2)
            assert right == 1.0
        else:
            assert model.scales is None and right < 0.5  # IP's space: colour wins
    assert accuracy[True] == 1.0 and accuracy[False] < 0.8


def test_discrimination_gradient_bounds_and_nothing_to_learn():
    rng = np.random.default_rng(1)
    rows, controls = rng.normal(size=(30, 4)), rng.normal(size=(20, 4))
    row_xy, control_xy = rng.uniform(size=(30, 2)), rng.uniform(size=(20, 2))
    row_y, control_y = rng.integers(0, 2, 30), rng.integers(0, 2, 20)
    scales = discrimination_scales(rows, row_xy, row_y, controls, control_xy, control_y, 2,
                                   radius=0.1, max_scale=2.0)
    assert scales.shape == (4,) and np.all((scales >= 0) & (scales <= 2.0 + 1e-9))
    # The optimum beats the user's weights on E_D (Eq. R2), written out independently here.
    def energy(s):
        d = np.sum(((rows[:, None] - controls[None]) * s) ** 2, axis=2)
        far = np.sum((row_xy[:, None] - control_xy[None]) ** 2, axis=2) > 0.01
        p = np.where(far, np.exp(-d), 0.0)
        same = np.sum(np.where(row_y[:, None] == control_y[None], p, 0.0), axis=1)
        keep = same > 0
        w = 1.0 / (2 * np.bincount(row_y[keep], minlength=2))[row_y[keep]]
        return np.sum(w * -np.log(same[keep] / p[keep].sum(axis=1)))

    assert energy(scales) < energy(np.ones(4)) - 1e-3
    # At an interior optimum coordinate the energy is flat; at a bound it rises inward.
    for d in range(4):
        step = np.zeros(4)
        step[d] = 1e-4
        if 1e-3 < scales[d] < 2.0 - 1e-3:
            slope = (energy(scales + step) - energy(scales - step)) / 2e-4
            assert abs(slope) < 1e-2 * max(1.0, energy(scales))
    # No stroke pixel has a control of its label beyond the radius: nothing to learn.
    ones = discrimination_scales(rows, row_xy, row_y, controls, control_xy, control_y, 2,
                                 radius=2.0, max_scale=2.0)
    np.testing.assert_array_equal(ones, np.ones(4))


def test_two_regions_are_recovered_and_strokes_keep_their_label():
    image, labels, truth = _two_regions()
    seg = patina.segment(image, Scribbles.from_labels(labels), method="scm", fusion=NO_FUSION)
    assert np.mean((seg.labels == 0) == truth) >= 0.99
    on = labels >= 0
    assert np.mean(seg.labels[on] == labels[on]) == 1.0
    np.testing.assert_allclose(seg.probabilities.sum(axis=2), 1.0, atol=1e-5)
    # Far from the boundary the model is sure: the halves' colours are 0.9 apart.
    assert seg.probabilities[:, :20, 0].min() > 0.9 and seg.probabilities[:, 40:, 1].min() > 0.9


def test_same_seed_same_output_other_seed_other_controls():
    image, labels, _ = _two_regions()
    strokes = Scribbles.from_labels(labels)
    a = patina.segment(image, strokes, method="scm", seed=3)
    b = patina.segment(image, strokes, method="scm", seed=3)
    np.testing.assert_array_equal(a.probabilities, b.probabilities)
    index = np.flatnonzero(labels.ravel() >= 0)
    fits = [SparseControlModel(image, max_candidates=40).fit(
        index, labels.ravel()[index], 2, np.random.default_rng(s)) for s in (0, 1)]
    assert not np.array_equal(fits[0].centres, fits[1].centres)


def test_controls_are_sparse_nonnegative_and_minimise_the_energy():
    image, labels, _ = _two_regions()
    index = np.flatnonzero(labels.ravel() >= 0)
    targets = labels.ravel()[index]
    model = SparseControlModel(image).fit(index, targets, 2, np.random.default_rng(0))
    # 120 candidates (every stroke pixel); the L1 term keeps a handful.
    assert model.n_candidates == 120 and 1 <= len(model.centres) <= 20
    assert np.all(model.weights >= 0) and np.all(model.weights.max(axis=1) > 0)
    # Every stroke pixel was a candidate: the weights satisfy the lasso's optimality
    # (KKT) conditions over all of them, for label 0's energy
    # 1/2 sum_i w_i (e(f_i) - y_i)^2 + lambda sum_j a_j with w_i = 1 / (K n_k(i)).
    features = model.features(index)
    phi = np.exp(-np.sum((features[:, None] - features[None]) ** 2, axis=2))
    which = [int(np.argmin(np.sum((features - c) ** 2, axis=1))) for c in model.centres]
    a = np.zeros(len(index))
    a[which] = model.weights[:, 0]
    w = 1.0 / (2 * np.bincount(targets))[targets]
    y = (targets == 0).astype(np.float64)
    lam = model.sparsity * np.max(phi.T @ (w * y))
    gradient = phi.T @ (w * (phi @ a - y)) + lam
    assert np.all(np.abs(gradient[a > 0]) < 1e-6 * lam)
    assert np.all(gradient[a == 0] > -1e-6 * lam)


def test_sparser_than_instant_propagation_and_as_accurate():
    image, labels, _ = _two_regions()
    strokes = Scribbles.from_labels(labels)
    scm = patina.Propagator(image, method="scm", fusion=NO_FUSION).fit(strokes)
    ip = patina.Propagator(image, method="ip", fusion=NO_FUSION).fit(strokes)
    assert isinstance(ip.model, InstantPropagation)
    assert np.count_nonzero(scm.model.weights) < np.count_nonzero(ip.model.weights)
    agree = np.mean(scm.predict().labels == ip.predict().labels)
    assert agree >= 0.99


def test_colorize_and_update_run_with_scm():
    image, labels, truth = _two_regions()
    strokes = Scribbles.from_labels(labels)
    grey = np.where(truth, 0.35, 0.65).astype(np.float32)  # the halves' lightness differs
    colours = Scribbles(labels, np.array([[1, 0, 0], [0, 0, 1]], np.float32))
    out = patina.colorize(grey, colours, method="scm")
    # Red strokes on the left half: red dominates there, blue on the right.
    assert np.mean(out[:, :25, 0] > out[:, :25, 2]) >= 0.95
    assert np.mean(out[:, 35:, 2] > out[:, 35:, 0]) >= 0.95
    prop = patina.Propagator(image, method="scm", fusion=NO_FUSION).fit(strokes)
    fewer = labels.copy()
    fewer[20:35] = -1
    prop.update(Scribbles.from_labels(fewer))
    assert np.mean((prop.predict().labels == 0) == truth) >= 0.99


def test_alpha_passes_through_and_progress_is_reported():
    image, labels, _ = _two_regions()
    alpha = np.linspace(0, 1, 60, dtype=np.float32)[None, :, None].repeat(40, axis=0)
    calls = []
    seg = patina.segment(np.concatenate([image, alpha], axis=2), Scribbles.from_labels(labels),
                         method="scm", progress=lambda f, m: calls.append((f, m)))
    np.testing.assert_array_equal(seg.label_image()[:, :, 3], alpha[:, :, 0])
    fractions = [f for f, _ in calls]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    assert any("control" in m for _, m in calls)


def test_bad_inputs_raise_input_error():
    image, labels, _ = _two_regions()
    strokes = Scribbles.from_labels(labels)
    with pytest.raises(InputError, match=r"^sigma_c: expected a number in \(0, inf\], got 0$"):
        patina.segment(image, strokes, method="scm", estimation=patina.EstimationOptions(sigma_c=0))
    with pytest.raises(InputError, match=r"^method: expected one of 'deepprop', 'ip', 'scm'"):
        patina.segment(image, strokes, method="SCM")


@pytest.mark.parametrize(("option", "value", "message"), [
    ("sparsity", 1, r"^sparsity: expected a number in \(0, 1\), got 1$"),
    ("sparsity", -0.5, r"^sparsity: expected a number in \(0, 1\], got -0.5$"),
    ("max_candidates", 0, r"^max_candidates: expected an integer in \[1, inf\]"),
    ("max_scale", 0.5, r"^max_scale: expected a number in \[1, inf\], got 0.5"),
    ("radius", -1, r"^radius: expected a number in \[0, inf\], got -1"),
    ("discriminate", 1, r"^discriminate: expected True or False, got 1$"),
])
def test_bad_model_options_raise_input_error(option, value, message):
    image, _, _ = _two_regions()
    with pytest.raises(InputError, match=message):
        SparseControlModel(image, **{option: value})
