"""The graph-cut fusion: exact on two labels, expansion moves on more, edges followed."""

import dataclasses
import itertools

import numpy as np
import pytest

from patina.propagation.graphcut import PixelGraph, fuse_labels, soft_masks


def _energy(labels, probabilities, graph, smoothness):
    k = probabilities.shape[2]
    cost = -np.log(np.clip(probabilities.reshape(-1, k), 1e-4, 1.0))
    flat = labels.ravel()
    data = cost[np.arange(flat.size), flat].sum()
    return data + smoothness * np.sum(graph.weight * (flat[graph.first] != flat[graph.second]))


def _best(probabilities, graph, smoothness, strokes):
    k = probabilities.shape[2]
    free = strokes.ravel() < 0
    best = np.inf
    for choice in itertools.product(range(k), repeat=int(free.sum())):
        labels = strokes.ravel().copy()
        labels[free] = choice
        best = min(best, _energy(labels, probabilities, graph, smoothness))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_two_labels_reach_the_brute_force_minimum(seed):
    rng = np.random.default_rng(seed)
    image = rng.random((3, 4, 3)).astype(np.float32)
    graph = PixelGraph.from_image(image)
    probabilities = rng.dirichlet(np.ones(2), size=(3, 4))
    strokes = np.full((3, 4), -1, np.int32)
    strokes[0, 0], strokes[2, 3] = 0, 1
    labels = fuse_labels(probabilities, strokes, graph, smoothness=1.5).labels
    assert labels[0, 0] == 0 and labels[2, 3] == 1
    assert _energy(labels, probabilities, graph, 1.5) == pytest.approx(
        _best(probabilities, graph, 1.5, strokes), abs=0.05)  # capacities are 1/100 nat


@pytest.mark.parametrize("seed", range(3))
def test_expansion_moves_are_within_twice_the_minimum(seed):
    rng = np.random.default_rng(10 + seed)
    image = rng.random((3, 3, 3)).astype(np.float32)
    graph = PixelGraph.from_image(image)
    probabilities = rng.dirichlet(np.ones(3), size=(3, 3))
    strokes = np.full((3, 3), -1, np.int32)
    strokes[1, 1] = 2
    labels = fuse_labels(probabilities, strokes, graph, smoothness=1.0).labels
    assert labels[1, 1] == 2
    best = _best(probabilities, graph, 1.0, strokes)
    energy = _energy(labels, probabilities, graph, 1.0)
    assert best - 0.05 <= energy <= 2 * best  # Boykov et al.'s bound for Potts
    # A local minimum: no single pixel change lowers the energy.
    for y, x, k in itertools.product(range(3), range(3), range(3)):
        if strokes[y, x] < 0:
            moved = labels.copy()
            moved[y, x] = k
            assert _energy(moved, probabilities, graph, 1.0) >= energy - 0.05


def test_cut_follows_the_image_edge_through_uncertain_maps():
    rng = np.random.default_rng(0)
    image = np.zeros((40, 60, 3), np.float32)
    image[:, 23:] = 0.8  # the true boundary is at x = 23
    image += rng.normal(0, 0.02, image.shape).astype(np.float32)
    # The network's maps: a blurry ramp whose 0.5 crossing sits at x = 30, plus noise.
    ramp = np.clip((np.arange(60) - 20) / 20.0, 0.02, 0.98)
    p1 = np.clip(ramp[None, :] + rng.normal(0, 0.15, (40, 60)), 0.01, 0.99)
    probabilities = np.stack([1 - p1, p1], axis=2)
    strokes = np.full((40, 60), -1, np.int32)
    strokes[5:35, 3] = 0
    strokes[5:35, 55] = 1
    graph = PixelGraph.from_image(image)
    labels = fuse_labels(probabilities, strokes, graph, smoothness=10.0).labels
    truth = np.broadcast_to(np.arange(60)[None] >= 23, (40, 60))
    assert np.mean((labels == 1) == truth) >= 0.99
    thresholded = probabilities[:, :, 1] >= 0.5
    assert np.mean(thresholded == truth) < 0.9  # the threshold alone misses the edge

    masks = soft_masks(image, labels, 2)
    np.testing.assert_allclose(masks.sum(axis=2), 1.0, atol=1e-5)
    assert masks.min() >= 0 and masks.max() <= 1
    far = np.abs(np.arange(60) - 23) > 4  # two radius-2 box filters reach 4 px
    np.testing.assert_allclose(masks[:, far, 1], (labels[:, far] == 1).astype(np.float32),
                               atol=0.02)


def _edge_scene(seed=0):
    rng = np.random.default_rng(seed)
    image = np.zeros((60, 90, 3), np.float32)
    image[:, 37:] = 0.8  # the true boundary is at x = 37
    image += rng.normal(0, 0.02, image.shape).astype(np.float32)
    ramp = np.clip((np.arange(90) - 25) / 30.0, 0.02, 0.98)
    p1 = np.clip(ramp[None, :] + rng.normal(0, 0.15, (60, 90)), 0.01, 0.99)
    strokes = np.full((60, 90), -1, np.int32)
    strokes[5:55, 4] = 0
    strokes[5:55, 85] = 1
    return image, np.stack([1 - p1, p1], axis=2), strokes


def test_superpixel_cut_and_band_reach_the_pixel_grids_minimum():
    from patina.propagation.estimate import superpixels

    image, probabilities, strokes = _edge_scene()
    segments = superpixels(image, 0.02)
    # The network's maps are constant on superpixels (§6.3.1).
    count = np.bincount(segments.ravel())
    probabilities = np.stack([np.bincount(segments.ravel(), probabilities[:, :, k].ravel())
                              / count for k in range(2)], axis=1)[segments]
    graph = PixelGraph.from_image(image)
    full = fuse_labels(probabilities, strokes, graph, smoothness=10.0)
    banded = fuse_labels(probabilities, strokes, graph, smoothness=10.0, segments=segments)
    truth = np.broadcast_to(np.arange(90)[None] >= 37, (60, 90))
    assert np.mean((banded.labels == 1) == truth) >= 0.99
    assert np.all(banded.labels[strokes >= 0] == strokes[strokes >= 0])
    assert _energy(banded.labels, probabilities, graph, 10.0) <= \
        _energy(full.labels, probabilities, graph, 10.0) * 1.001 + 0.05
    # Coarse labels constant on superpixels, then moved only inside the band.
    coarse = banded.coarse[segments]
    assert np.mean(coarse == banded.labels) >= 0.9


def test_fusion_reuses_its_last_result_away_from_an_edit():
    from patina.propagation.estimate import superpixels

    image, probabilities, strokes = _edge_scene(1)
    segments = superpixels(image, 0.02)
    graph = PixelGraph.from_image(image)
    first = fuse_labels(probabilities, strokes, graph, smoothness=10.0, segments=segments)
    again = fuse_labels(probabilities, strokes, graph, smoothness=10.0, segments=segments,
                        previous=first)
    np.testing.assert_array_equal(again.labels, first.labels)
    # A stroke of label 0 drawn inside the right region: the cut changes near it only.
    edited = strokes.copy()
    edited[28:32, 60:75] = 0
    fresh = fuse_labels(probabilities, edited, graph, smoothness=10.0, segments=segments)
    reused = fuse_labels(probabilities, edited, graph, smoothness=10.0, segments=segments,
                         previous=first)
    assert np.all(reused.labels[edited >= 0] == edited[edited >= 0])
    assert np.mean(reused.labels == fresh.labels) >= 0.995
    far = np.ones((60, 90), bool)
    far[10:50, 45:90] = False
    np.testing.assert_array_equal(reused.labels[far], first.labels[far])
    # The band's max-flow started from the first cut's flow: the labels of a start from zero.
    assert first.flow is not None and np.any(first.flow != 0)
    cold = fuse_labels(probabilities, edited, graph, smoothness=10.0, segments=segments,
                       previous=dataclasses.replace(first, flow=None))
    np.testing.assert_array_equal(reused.labels, cold.labels)
