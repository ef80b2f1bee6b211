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
    cut = source_side(np.array([3, -5]), np.array([0]), np.array([1]), np.array([2]),
                      np.array([0]))
    assert cut.side.tolist() == [True, False]
    assert cut.flow.tolist() == [2]
    # With 0 -> 1 wider than the source's arc, the source's arc is the cut.
    cut = source_side(np.array([3, -5]), np.array([0]), np.array([1]), np.array([4]),
                      np.array([0]))
    assert cut.side.tolist() == [False, False]
    assert cut.flow.tolist() == [3]


def _random_graph(rng, nodes: int, arcs: int):
    """A random graph of fewer than ``nodes`` nodes and ``arcs`` arcs, some capacities zero:
    terminal capacities (source > 0 > sink), arc ends, forward and backward capacities."""
    n = int(rng.integers(2, nodes))
    first, second = rng.integers(0, n, (2, int(rng.integers(1, arcs))))
    first, second = first[first != second], second[first != second]
    forward = rng.integers(0, 10, first.size) * (rng.random(first.size) < 0.8)
    backward = rng.integers(0, 10, first.size) * (rng.random(first.size) < 0.5)
    terminal = rng.integers(-15, 16, n) * (rng.random(n) < 0.6)
    return terminal, first, second, forward, backward


@pytest.mark.parametrize("seed", range(4))
def test_random_graphs_match_scipy(seed):
    rng = np.random.default_rng(seed)
    for _ in range(150):
        terminal, first, second, forward, backward = _random_graph(rng, 80, 300)
        np.testing.assert_array_equal(
            source_side(terminal, first, second, forward, backward).side,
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
    side = source_side(terminal, first, second, weight, weight).side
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
        side = source_side(terminal, first, second, forward, backward).side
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
    side = source_side(terminal, first, second, forward, backward).side
    scale = 2 ** 22
    assert (np.abs(terminal).sum() + forward.sum() + backward.sum()) * scale > 2 ** 31
    np.testing.assert_array_equal(
        source_side(terminal * scale, first, second, forward * scale, backward * scale).side,
        side)
    np.testing.assert_array_equal(side, _scipy_source_side(terminal, first, second, forward,
                                                           backward))
    assert 0.2 < side.mean() < 0.8


def _assert_maximum(cut, terminal, first, second, forward, backward):
    """The flow certifies the cut (max-flow min-cut): it keeps to the capacities, leaves
    each node an excess of its side's sign, and saturates every edge leaving the source's side."""
    flow, side = cut.flow, cut.side
    assert np.all(flow <= forward) and np.all(-flow <= backward)
    excess = terminal - np.bincount(first, flow, terminal.size) + np.bincount(
        second, flow, terminal.size)
    assert np.all(excess[side] >= 0) and np.all(excess[~side] <= 0)
    np.testing.assert_array_equal(flow[side[first] & ~side[second]],
                                  forward[side[first] & ~side[second]])
    np.testing.assert_array_equal(-flow[~side[first] & side[second]],
                                  backward[~side[first] & side[second]])


@pytest.mark.parametrize("seed", range(3))
def test_any_starting_flow_gives_the_same_cut(seed):
    # A starting flow only reparametrises the graph: from the last cut's flow (the fusion's
    # updates), from random flows (clipped to the capacities) or from zero, the same cut
    # as scipy's, and a flow that certifies it.
    rng = np.random.default_rng(20 + seed)
    for _ in range(60):
        terminal, first, second, forward, backward = _random_graph(rng, 60, 200)
        last = source_side(terminal, first, second, forward, backward)
        _assert_maximum(last, terminal, first, second, forward, backward)
        moved = terminal + rng.integers(-6, 7, terminal.size)
        expected = _scipy_source_side(moved, first, second, forward, backward)
        for start in (last.flow, rng.integers(-12, 13, first.size)):
            cut = source_side(moved, first, second, forward, backward, flow=start)
            np.testing.assert_array_equal(cut.side, expected)
            _assert_maximum(cut, moved, first, second, forward, backward)


def test_a_grid_restarted_from_its_last_flow_gives_the_same_cut():
    # The fusion's case: a band's data terms move between two cuts, its edges stay.
    rng = np.random.default_rng(3)
    h, w = 40, 60
    first, second = _grid(h, w)
    weight = rng.integers(0, 1000, first.size)
    terminal = _disc(rng, h, w, 3000)
    last = source_side(terminal, first, second, weight, weight)
    moved = terminal + np.round(rng.normal(0, 1500, h * w)).astype(np.int64)
    cut = source_side(moved, first, second, weight, weight, flow=last.flow)
    np.testing.assert_array_equal(cut.side, source_side(moved, first, second, weight,
                                                        weight).side)
    np.testing.assert_array_equal(cut.side, _scipy_source_side(moved, first, second, weight,
                                                               weight))
    _assert_maximum(cut, moved, first, second, weight, weight)
    assert 0.1 < cut.side.mean() < 0.7
