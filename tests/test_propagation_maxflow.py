"""The Boykov-Kolmogorov min-cut kernel against scipy's Dinic max-flow."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, maximum_flow

from patina.propagation.maxflow import source_side


def _scipy_source_side(terminal, first, second, forward, backward):
    n = terminal.size
    source, sink = n, n + 1
    nodes = np.arange(n)
    rows = np.concatenate([first, second, np.full(n, source), nodes])
    cols = np.concatenate([second, first, nodes, np.full(n, sink)])
    caps = np.concatenate([forward, backward, np.maximum(terminal, 0),
                           np.maximum(-terminal, 0)]).astype(np.int32)
    keep = caps > 0
    graph = sp.csr_matrix((caps[keep], (rows[keep], cols[keep])), shape=(n + 2, n + 2))
    graph.sum_duplicates()
    residual = graph - maximum_flow(graph, source, sink, method="dinic").flow
    residual.data = np.maximum(residual.data, 0)
    residual.eliminate_zeros()
    side = np.zeros(n + 2, dtype=bool)
    side[breadth_first_order(residual, source, directed=True, return_predecessors=False)] = True
    return side[:n]


def test_two_nodes_cut_where_the_flow_saturates():
    # source -3-> 0 -2-> 1 -5-> sink: the edge 0 -> 1 saturates, so only node 0 stays.
    side = source_side(np.array([3, -5]), np.array([0]), np.array([1]), np.array([2]),
                       np.array([0]))
    assert side.tolist() == [True, False]
    # With 0 -> 1 wider than the source's arc, the source's arc is the cut.
    side = source_side(np.array([3, -5]), np.array([0]), np.array([1]), np.array([4]),
                       np.array([0]))
    assert side.tolist() == [False, False]


@pytest.mark.parametrize("seed", range(4))
def test_random_graphs_match_scipy(seed):
    rng = np.random.default_rng(seed)
    for _ in range(150):
        n = int(rng.integers(2, 80))
        first, second = rng.integers(0, n, (2, int(rng.integers(1, 300))))
        first, second = first[first != second], second[first != second]
        forward = rng.integers(0, 10, first.size) * (rng.random(first.size) < 0.8)
        backward = rng.integers(0, 10, first.size) * (rng.random(first.size) < 0.5)
        terminal = rng.integers(-15, 16, n) * (rng.random(n) < 0.6)
        np.testing.assert_array_equal(
            source_side(terminal, first, second, forward, backward),
            _scipy_source_side(terminal, first, second, forward, backward))


def test_noisy_grid_matches_scipy():
    # An 8-connected grid with a disc of source-leaning nodes in noise: the shape of
    # the fusion's cuts, with long augmenting paths and many orphans.
    rng = np.random.default_rng(1)
    h, w = 60, 80
    index = np.arange(h * w).reshape(h, w)
    first = np.concatenate([index[:, :-1].ravel(), index[:-1].ravel(),
                            index[:-1, :-1].ravel(), index[:-1, 1:].ravel()])
    second = np.concatenate([index[:, 1:].ravel(), index[1:].ravel(),
                             index[1:, 1:].ravel(), index[1:, :-1].ravel()])
    weight = rng.integers(0, 400, first.size)
    ys, xs = np.divmod(np.arange(h * w), w)
    terminal = np.round(300 * (np.hypot(ys - h / 2, xs - w / 2) < h / 3) - 150
                        + rng.normal(0, 200, h * w)).astype(np.int64)
    side = source_side(terminal, first, second, weight, weight)
    np.testing.assert_array_equal(side, _scipy_source_side(terminal, first, second, weight,
                                                           weight))
    assert 0.2 < side.mean() < 0.6  # the disc, roughly, survives the noise


def _grid(h, w):
    index = np.arange(h * w).reshape(h, w)
    first = np.concatenate([index[:, :-1].ravel(), index[:-1].ravel(),
                            index[:-1, :-1].ravel(), index[:-1, 1:].ravel()])
    second = np.concatenate([index[:, 1:].ravel(), index[1:].ravel(),
                             index[1:, 1:].ravel(), index[1:, :-1].ravel()])
    return first, second


def _disc(rng, h, w, weight):
    """Terminals leaning to the source in a disc and to the sink outside, in noise."""
    ys, xs = np.divmod(np.arange(h * w), w)
    inside = np.hypot(ys - h / 2, xs - w / 2) < min(h, w) / 3
    return np.round(weight * (2 * inside - 1) + rng.normal(0, weight, h * w)).astype(np.int64)


@pytest.mark.parametrize("seed", range(3))
def test_asymmetric_grids_match_scipy(seed):
    # Directed capacities (an alpha-expansion move's edges) and a terminal at every node,
    # as in the fusion's bands: long augmenting paths, adoptions through both trees.
    rng = np.random.default_rng(10 + seed)
    shares = []
    for _ in range(20):
        h, w = rng.integers(5, 40, 2)
        first, second = _grid(h, w)
        forward, backward = rng.integers(0, 1000, (2, first.size))
        terminal = _disc(rng, h, w, 3000)
        side = source_side(terminal, first, second, forward, backward)
        np.testing.assert_array_equal(
            side, _scipy_source_side(terminal, first, second, forward, backward))
        shares.append(side.mean())
    assert 0.1 < np.mean(shares) < 0.6  # cuts through the graphs, not around them


def test_capacities_beyond_32_bits_give_the_same_cut():
    # Scaling every capacity scales every cut: the same minimal cut with capacities whose
    # sum is above 2^31 (where 32-bit residuals would overflow) as unscaled and as scipy's.
    rng = np.random.default_rng(7)
    first, second = _grid(30, 40)
    forward, backward = rng.integers(0, 1000, (2, first.size))
    terminal = _disc(rng, 30, 40, 3000)
    side = source_side(terminal, first, second, forward, backward)
    scale = 2 ** 22
    assert (np.abs(terminal).sum() + forward.sum() + backward.sum()) * scale > 2 ** 31
    np.testing.assert_array_equal(
        source_side(terminal * scale, first, second, forward * scale, backward * scale), side)
    np.testing.assert_array_equal(side, _scipy_source_side(terminal, first, second, forward,
                                                           backward))
    assert 0.2 < side.mean() < 0.8
