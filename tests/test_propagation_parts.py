"""Parts of DeepProp: network shapes, loss, sampling, post-processing, superpixels, IP."""

import numpy as np
import pytest
import scipy.sparse as sp
import torch
from scipy.sparse.linalg import spsolve

from patina.propagation import network
from patina.propagation.estimate import superpixel_centres, superpixels
from patina.propagation.features import FeatureCache, FeatureImage
from patina.propagation.instant import InstantPropagation
from patina.propagation.learning import (
    Adam,
    LearningOptions,
    cross_entropy,
    learn,
    subsample,
    update_sample,
)
from patina.propagation.network import DeepPropNet
from patina.propagation.postprocess import Smoother, edge_beta, levin_affinity


@pytest.mark.parametrize("channels", [1, 3])
def test_network_shapes_and_feature_size(channels):
    net = DeepPropNet(channels, 4, torch.Generator().manual_seed(0))
    patches = torch.rand(5, channels, 9, 9)
    assert net.vfe(patches).shape == (5, 256)  # f_v is 256-dimensional (§6.1.1)
    probs = net(patches, torch.rand(5, 2))
    assert probs.shape == (5, 4)
    assert torch.allclose(probs.sum(1), torch.ones(5))
    assert net.logits(patches, None).shape == (5, 4)  # stage 1 network without the SFE


@pytest.mark.parametrize(("init", "expected"), [("lecun", (128 * 9) ** -0.5),
                                                ("inverse", 1.0 / (128 * 9))])
def test_initialisation_scales_with_fan_in(init, expected):
    net = DeepPropNet(3, 2, torch.Generator().manual_seed(1), init=init)
    std = float(net.vfe[3].weight.detach().std())
    assert std == pytest.approx(expected, rel=0.05)
    assert float(net.fc_v.bias.detach().abs().max()) == 0.0


def test_head_as_convolutions_without_a_blas_gives_the_products_values(monkeypatch):
    # Debian's torch, which the hosts run, has no BLAS: there the head's products are 1 x 1
    # convolutions (network._linear). Both ways give the same logits and gradients.
    net = DeepPropNet(3, 3, torch.Generator().manual_seed(0))
    f_v, f_s = torch.rand(37, 256), torch.rand(37, 256)
    results = []
    for no_blas in (False, True):
        monkeypatch.setattr(network, "_NO_BLAS", no_blas)
        net.zero_grad()
        logits = net.head(f_v, f_s)
        logits.square().sum().backward()
        results.append([logits.detach(), *(p.grad.clone() for p in net.head_parameters())])
    assert len(results[1]) == 7
    for product, convolution in zip(*results, strict=True):
        torch.testing.assert_close(convolution, product, rtol=1e-5, atol=1e-5)


def test_resize_labels_keeps_and_adds_rows():
    gen = torch.Generator().manual_seed(0)
    net = DeepPropNet(1, 3, gen)
    old_w = net.le.weight.detach().clone()
    net.resize_labels([2, None, 0], gen)
    assert net.le.out_features == 3
    assert torch.equal(net.le.weight[0], old_w[2])
    assert torch.equal(net.le.weight[2], old_w[0])
    assert not torch.equal(net.le.weight[1], old_w[1])
    net.resize_labels([1], gen)  # labels 0 and 2 removed
    assert net.le.out_features == 1


def test_cross_entropy_matches_definition():
    logits = torch.tensor([[2.0, -1.0, 0.5], [0.0, 0.0, 30.0]])
    targets = torch.tensor([0, 2])
    y = torch.softmax(logits.double(), 1)
    g = torch.nn.functional.one_hot(targets, 3).double()
    expected = -(g * y.log() + (1 - g) * (1 - y).log()).sum(1)
    assert torch.allclose(cross_entropy(logits.double(), targets), expected, rtol=1e-6)
    assert torch.isfinite(cross_entropy(torch.tensor([[0.0, 200.0]]), torch.tensor([1]))).all()
    # Two labels take a shorter path: the same definition.
    pair = torch.tensor([[2.0, -1.0], [0.0, 6.0], [4.0, 4.0]], dtype=torch.float64)
    y = torch.softmax(pair, 1)
    g = torch.nn.functional.one_hot(torch.tensor([0, 0, 1]), 2).double()
    expected = -(g * y.log() + (1 - g) * (1 - y).log()).sum(1)
    assert torch.allclose(cross_entropy(pair, torch.tensor([0, 0, 1])), expected, rtol=1e-6)


def test_subsample_fraction_minimum_and_cap():
    labels = np.full((100, 100), -1, np.int32)
    labels[:50, :40] = 0  # 2000 pixels
    labels[60:62, :50] = 1  # 100 pixels
    rng = np.random.default_rng(0)
    index, targets = subsample(labels, 0.1, 30, 10_000, rng)
    assert np.sum(targets == 0) == 200 and np.sum(targets == 1) == 30
    assert np.all(labels.ravel()[index] == targets)
    index, targets = subsample(labels, 0.5, 30, 210, rng)
    assert np.sum(targets == 0) == 200 and np.sum(targets == 1) == 30
    assert len(np.unique(index)) == len(index)


def test_features_patch_and_coordinates():
    image = np.arange(12 * 10, dtype=np.float32).reshape(12, 10, 1) / 120
    feats = FeatureImage(image, torch.device("cpu"))
    index = np.array([5 * 10 + 4, 0, 12 * 10 - 1])
    patches = feats.patches(index).numpy()
    assert patches.shape == (3, 1, 9, 9)
    np.testing.assert_array_equal(patches[0, 0], image[1:10, 0:9, 0])
    assert patches[1, 0, 4, 4] == image[0, 0, 0]
    np.testing.assert_allclose(feats.coords(index).numpy(), [[4 / 9, 5 / 11], [0, 0], [1, 1]])


def test_feature_cache_matches_the_extractors_and_computes_each_pixel_once():
    rng = np.random.default_rng(0)
    image = rng.random((20, 30, 3)).astype(np.float32)
    feats = FeatureImage(image, torch.device("cpu"))
    net = DeepPropNet(3, 2, torch.Generator().manual_seed(0))
    cache = FeatureCache(net, feats, chunk=7)
    index = np.array([599, 3, 250, 3, 41])  # unsorted, with a repeat
    f_v, f_s = cache(index)
    with torch.no_grad():
        e_v, e_s = net.extract(feats.patches(index), feats.coords(index))
        logits = net.logits(feats.patches(index), feats.coords(index))
    torch.testing.assert_close(f_v, e_v)
    torch.testing.assert_close(f_s, e_s)
    torch.testing.assert_close(net.head(f_v, f_s), logits)
    assert cache.index.tolist() == [3, 41, 250, 599]
    f_v2, _ = cache(np.array([41, 100]))  # one new pixel joins, the old rows stay
    assert cache.index.tolist() == [3, 41, 100, 250, 599]
    torch.testing.assert_close(f_v2[0], f_v[4])


def test_update_sample_draws_edits_and_replays_unchanged_pixels():
    labels = np.full((40, 50), -1, np.int32)
    labels[:10, :20] = 0  # 200 old pixels
    labels[20:30, :20] = 1  # 200 old pixels
    previous = labels.copy()
    labels[35:38, :40] = 0  # 120 new pixels of label 0
    previous[:2, :20] = 1  # 40 pixels that were label 1, now label 0
    rng = np.random.default_rng(0)
    old_index, old_targets = subsample(previous, 1.0, 10, 400, rng, True)
    options = LearningOptions(max_samples=300, min_per_label=10)
    index, targets = update_sample(labels, previous, old_index, old_targets, options, rng)
    flat = labels.ravel()
    assert len(index) == 300 and len(np.unique(index)) == 300
    assert np.all(flat[index] == targets)
    edited = flat != previous.ravel()
    assert edited[index].sum() == 150  # half the budget: all 160 edited pixels would be more
    replayed = index[~edited[index]]
    assert np.all(np.isin(replayed, old_index))  # the replay comes from the last Omega'
    # Only removals: the replay alone, without the removed pixels.
    fewer = np.where(np.arange(50)[None] < 10, -1, previous)
    index, targets = update_sample(fewer, previous, old_index, old_targets, options, rng)
    assert np.all(fewer.ravel()[index] == targets) and np.all(targets >= 0)


def test_affinity_symmetric_and_normalised_like_levin():
    rng = np.random.default_rng(0)
    image = rng.random((7, 9, 1)).astype(np.float32)
    phi = levin_affinity(image)
    assert abs(phi - phi.T).max() < 1e-12
    assert phi.diagonal().max() == 0 and phi.min() >= 0
    # Row sums of the symmetrised weights average 1 (each row of w sums to 1).
    assert np.asarray(phi.sum(axis=1)).mean() == pytest.approx(1.0, abs=1e-9)
    # Only 3 x 3 neighbours are connected.
    rows, cols = phi.nonzero()
    assert np.all(np.abs(rows // 9 - cols // 9) <= 1) and np.all(np.abs(rows % 9 - cols % 9) <= 1)


def test_postprocess_solves_eq_6_15_exactly():
    rng = np.random.default_rng(1)
    image = rng.random((10, 12, 3)).astype(np.float32)
    smoother = Smoother(image, lam=5.0)
    z = rng.random((10, 12, 2))
    u = smoother.solve(z, rtol=1e-10)
    beta = smoother.beta
    system = sp.diags(beta + Smoother.RIDGE) + 10.0 * smoother.laplacian
    for c in range(2):
        exact = spsolve(system.tocsc(), beta * z[:, :, c].ravel())
        np.testing.assert_allclose(u[:, :, c].ravel(), exact, atol=1e-5)
    constant = smoother.solve(np.full((10, 12), 0.3))
    np.testing.assert_allclose(constant, 0.3, atol=1e-4)


def test_edge_beta_is_low_on_edges_only():
    image = np.zeros((30, 30, 1), np.float32)
    image[:, 15:] = 1.0
    beta = edge_beta(image)
    assert beta[:, 13:16].max() < 1 and beta[:, :10].min() == 1 and beta[:, 20:].min() == 1


def test_superpixels_count_and_centres_inside():
    rng = np.random.default_rng(0)
    image = rng.random((60, 80, 3)).astype(np.float32)
    segments = superpixels(image, 0.02)
    count = segments.max() + 1
    assert 0.5 * 0.02 * 4800 <= count <= 2 * 0.02 * 4800
    assert set(np.unique(segments)) == set(range(count))
    centres = superpixel_centres(segments)
    assert np.array_equal(segments.ravel()[centres], np.arange(count))


def test_instant_propagation_reproduces_strokes():
    image = np.zeros((20, 20, 3), np.float32)
    image[:, 10:] = 1.0
    labels = np.full((20, 20), -1, np.int32)
    labels[:, 2] = 0
    labels[:, 17] = 1
    index = np.flatnonzero(labels.ravel() >= 0)
    model = InstantPropagation(image).fit(index, labels.ravel()[index], 2,
                                          np.random.default_rng(0))
    probs = model(np.arange(400))
    assert np.all(model.weights >= 0)
    np.testing.assert_allclose(probs.sum(1), 1.0)
    assert np.all(np.argmax(probs, 1).reshape(20, 20)[:, :10] == 0)
    assert np.all(np.argmax(probs, 1).reshape(20, 20)[:, 10:] == 1)


def test_levin_interpolation_keeps_known_values_and_solvers_agree():
    rng = np.random.default_rng(2)
    image = rng.random((12, 14, 1)).astype(np.float32)
    smoother = Smoother(image)
    known = np.zeros((12, 14), bool)
    known[2, 3], known[9, 10], known[5, 12] = True, True, True
    values = np.zeros((12, 14, 2))
    values[known] = [[0.1, 0.9], [0.8, 0.2], [0.5, 0.5]]
    direct = smoother.interpolate(values, known)
    iterative = smoother.interpolate(values, known, direct_limit=0, rtol=1e-10)
    np.testing.assert_allclose(direct[known], values[known], atol=1e-6)
    np.testing.assert_allclose(direct, iterative, atol=1e-4)
    assert direct.min() >= 0.1 - 1e-6 and direct.max() <= 0.9 + 1e-6  # maximum principle
    np.testing.assert_allclose(smoother.interpolate(np.full((12, 14), 0.4), known), 0.4,
                               atol=1e-5)


@pytest.mark.parametrize(("fused", "tolerance"), [(True, 0.0), (False, 1e-6)])
def test_adam_steps_as_torch_optim_adam(fused, tolerance):
    # torch's fused kernel bit for bit; its unfused Adam up to float rounding.
    torch.manual_seed(0)
    ours, theirs = torch.nn.Linear(20, 3), torch.nn.Linear(20, 3)
    theirs.load_state_dict(ours.state_dict())
    ours_opt = Adam(list(ours.parameters()), 1e-2)
    theirs_opt = torch.optim.Adam(theirs.parameters(), lr=1e-2, fused=fused)
    x = torch.rand(64, 20)
    start = float((ours(x) ** 2).sum().detach())
    for _ in range(50):
        for net, optimizer in ((ours, ours_opt), (theirs, theirs_opt)):
            optimizer.zero_grad()
            (net(x) ** 2).sum().backward()
            optimizer.step()
    for p, q in zip(ours.parameters(), theirs.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=tolerance, atol=tolerance / 10)
    assert float((ours(x) ** 2).sum().detach()) < 0.5 * start


@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_label_sums_and_most_probable_labels_are_numpys(k):
    # The fusion's and predict()'s plane-by-plane forms of sum and argmax over the labels
    # give numpy's numbers exactly, ties included (argmax takes the first).
    from patina.propagation.graphcut import _label_sum
    from patina.propagation.propagator import _most_probable

    rng = np.random.default_rng(k)
    z = (rng.integers(0, 4, (60, 70, k)) / 3).astype(np.float32)  # many ties
    np.testing.assert_array_equal(_most_probable(z), np.argmax(z, axis=2))
    assert _most_probable(z).dtype == np.int32
    values = rng.random((60, 70, k)) ** 3
    np.testing.assert_array_equal(_label_sum(values), values.sum(axis=2))
    np.testing.assert_array_equal(_label_sum(values.reshape(-1, k)),
                                  values.reshape(-1, k).sum(axis=1))


@pytest.mark.parametrize(("pixels", "labels", "batch", "steps"), [
    (1024, 2, 32, 100), (2048, 2, 32, 100), (256, 2, 32, 25), (256, 3, 32, 38),
    (40, 2, 32, 4), (40, 2, 8, 5)])
def test_learning_steps_in_proportion_to_the_training_pixels(monkeypatch, pixels, labels,
                                                             batch, steps):
    # Stopping rule off (epsilon 0, patience past the cap): the step budget alone ends each
    # stage. It is 100 for |Omega'| = max_samples (1,024), times K / 2, and its share below
    # that, one epoch at least (40 pixels in mini-batches of 8: 5 steps, not 4).
    made = []
    monkeypatch.setattr(Adam, "step", lambda self: made.append(1))
    rng = np.random.default_rng(0)
    image = rng.random((48, 48, 3), dtype=np.float32)
    net = DeepPropNet(3, labels, torch.Generator().manual_seed(0))
    options = LearningOptions(epsilon=0.0, patience=1000, max_epochs=1000, batch_size=batch)
    count = min(pixels, options.max_samples)
    index = np.sort(rng.choice(48 * 48, size=count, replace=False))
    epochs = learn(net, FeatureImage(image, torch.device("cpu")), index,
                   np.arange(count) % labels, options, torch.Generator().manual_seed(0))
    assert len(epochs) == 2 and len(made) == 2 * steps
