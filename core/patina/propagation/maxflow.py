"""Minimum s-t cuts of sparse graphs: Boykov and Kolmogorov's augmenting-path algorithm.

Y. Boykov and V. Kolmogorov, "An experimental comparison of min-cut/max-flow
algorithms for energy minimization in vision", IEEE TPAMI 26(9), 2004. Two
search trees grow from the terminals and are reused between augmentations, which
suits the short paths of image grids: on the fusion's pixel bands (a few tens of
thousands of nodes) it runs in a tenth of the time of scipy's Dinic
(``scipy.sparse.csgraph.maximum_flow``), which the graph cut used before. No
max-flow package fits the hosts (Debian has none for their Python), hence a numba
kernel.

The cut returned is the minimal one: the nodes reachable from the source in the
residual graph, which is the same set for every maximum flow, so any exact
solver, from any starting flow, gives the same labels on the same integer
capacities.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["Cut", "source_side"]

_NONE, _TERMINAL, _ORPHAN = -1, -2, -3  # parent markers; nodes are >= 0


class Cut(NamedTuple):
    """A minimum cut and the maximum flow that found it."""

    side: np.ndarray  #: (n,) bool: the source's side of the minimal minimum cut
    flow: np.ndarray  #: (E,) int64: each edge's net flow first -> second


def source_side(terminal: np.ndarray, first: np.ndarray, second: np.ndarray,
                forward: np.ndarray, backward: np.ndarray, *,
                flow: np.ndarray | None = None) -> Cut:
    """The source's side of the minimal minimum s-t cut.

    Parameters
    ----------
    terminal : (n,) ndarray of int
        Each node's terminal capacity: from the source where positive, to the sink
        where negative (a node with both has only their difference: the same cuts).
    first, second : (E,) ndarray of int
        The nodes of each edge.
    forward, backward : (E,) ndarray of int
        Non-negative capacities first -> second and second -> first.
    flow : (E,) ndarray of int, optional
        A flow to start from: each edge's net flow first -> second (clipped to
        [-backward, forward]), such as the flow of an earlier cut of a graph with
        the same edges and other terminal capacities. The flow's excess at each
        node joins its terminal capacity (a reparametrisation: every cut's cost
        changes by the same constant), so the cut is the same as from zero, and
        the augmenting paths left to find are those the change needs (Kohli and
        Torr's dynamic graph cuts, ICCV 2005).

    Returns
    -------
    Cut
        ``side``: True for the nodes reachable from the source in the residual
        graph of a maximum flow; ``flow``: that flow on the edges.
    """
    edges = len(first)
    return Cut(*_solve(np.ascontiguousarray(terminal, dtype=np.int64),
                       np.ascontiguousarray(first, dtype=np.int64),
                       np.ascontiguousarray(second, dtype=np.int64),
                       np.ascontiguousarray(forward, dtype=np.int64),
                       np.ascontiguousarray(backward, dtype=np.int64),
                       np.zeros(edges, np.int64) if flow is None
                       else np.ascontiguousarray(flow, dtype=np.int64)))


@njit(cache=True, nogil=True)
def _arcs(n, first, second, forward, backward):
    """Both directions of every edge, grouped by tail (a counting sort): each node's arcs
    are start[i]:start[i + 1], with their head, residual capacity and reverse arc; and
    each edge's arc first -> second."""
    edges = first.size
    start = np.zeros(n + 1, np.int64)
    for e in range(edges):
        start[first[e] + 1] += 1
        start[second[e] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    head = np.empty(2 * edges, np.int64)
    capacity = np.empty(2 * edges, np.int64)
    sister = np.empty(2 * edges, np.int64)
    at = np.empty(edges, np.int64)
    for e in range(edges):
        a, b = fill[first[e]], fill[second[e]]
        at[e] = a
        fill[first[e]] += 1
        fill[second[e]] += 1
        head[a], capacity[a], sister[a] = second[e], forward[e], b
        head[b], capacity[b], sister[b] = first[e], backward[e], a
    return start, head, capacity, sister, at


@njit(cache=True, nogil=True)
def _solve(terminal, first, second, forward, backward, flow):
    n = terminal.size
    start, head, rcap, sister, at = _arcs(n, first, second, forward, backward)
    residual = terminal.copy()
    for e in range(first.size):  # the starting flow, its excess added to the terminals
        f = min(max(flow[e], -backward[e]), forward[e])
        if f != 0:
            rcap[at[e]] -= f
            rcap[sister[at[e]]] += f
            residual[first[e]] -= f
            residual[second[e]] += f
    tree = np.zeros(n, np.int8)  # 0 free, 1 the source's tree, 2 the sink's
    # Each tree node's parent (or a marker) and the arc between them oriented as the flow
    # goes (parent -> node in the source's tree, node -> parent in the sink's): a path is
    # walked, and its residuals read, without looking arcs' ends and reverses up.
    up = np.full(n, _NONE, np.int64)
    arc = np.zeros(n, np.int64)
    active = np.zeros(n, np.bool_)
    queue = np.empty(n + 1, np.int64)  # FIFO of active nodes, each at most once
    q_head, q_tail = 0, 0
    orphans = np.empty(n, np.int64)
    # Boykov and Kolmogorov's distance heuristic: a node's distance to its terminal,
    # valid when its stamp is the current augmentation's, so that an orphan's search
    # for a parent rooted at a terminal stops early and prefers short paths.
    stamp = np.zeros(n, np.int64)
    distance = np.ones(n, np.int64)
    clock = 0
    for i in range(n):
        if residual[i] != 0:
            tree[i] = 1 if residual[i] > 0 else 2
            up[i] = _TERMINAL
            active[i] = True
            queue[q_tail] = i
            q_tail += 1
    current = -1
    while True:
        # Growth: the next active node's free neighbours join its tree, until a path.
        if current < 0 or tree[current] == 0:
            current = -1
            while q_head != q_tail:
                i = queue[q_head]
                q_head += 1
                if q_head > n:
                    q_head = 0
                active[i] = False
                if tree[i] != 0:
                    current = i
                    break
            if current < 0:
                break
        i = current
        side = tree[i]
        middle = -1
        for a in range(start[i], start[i + 1]):
            j = head[a]
            c = a if side == 1 else sister[a]  # the arc in the flow's direction
            if rcap[c] <= 0 or tree[j] == side:
                continue
            if tree[j] == 0:
                tree[j] = side
                up[j] = i
                arc[j] = c
                stamp[j] = stamp[i]
                distance[j] = distance[i] + 1
                if not active[j]:
                    active[j] = True
                    queue[q_tail] = j
                    q_tail += 1
                    if q_tail > n:
                        q_tail = 0
            else:
                middle = c
                break
        if middle < 0:
            current = -1
            continue
        # Augmentation along source -> s -> t -> sink, middle being the arc s -> t.
        s, t = (i, head[middle]) if side == 1 else (head[sister[middle]], i)
        bottleneck = rcap[middle]
        v = s
        while up[v] != _TERMINAL:
            bottleneck = min(bottleneck, rcap[arc[v]])
            v = up[v]
        bottleneck = min(bottleneck, residual[v])
        v = t
        while up[v] != _TERMINAL:
            bottleneck = min(bottleneck, rcap[arc[v]])
            v = up[v]
        bottleneck = min(bottleneck, -residual[v])
        rcap[middle] -= bottleneck
        rcap[sister[middle]] += bottleneck
        clock += 1
        count = 0
        for v, sign in ((s, 1), (t, -1)):
            while up[v] != _TERMINAL:
                a = arc[v]
                rcap[a] -= bottleneck
                rcap[sister[a]] += bottleneck
                w = up[v]
                if rcap[a] == 0:
                    up[v] = _ORPHAN
                    orphans[count] = v
                    count += 1
                v = w
            residual[v] -= sign * bottleneck
            if residual[v] == 0:
                up[v] = _ORPHAN
                orphans[count] = v
                count += 1
        # Adoption: each orphan takes a neighbour of its tree still rooted at a terminal
        # as its parent, or leaves the tree and orphans its children.
        while count > 0:
            count -= 1
            o = orphans[count]
            side = tree[o]
            best, best_arc, best_distance = -1, -1, np.int64(n + 2)
            for a in range(start[o], start[o + 1]):
                j = head[a]
                c = sister[a] if side == 1 else a
                if tree[j] != side or rcap[c] <= 0:
                    continue
                u, d = j, 0
                while True:  # up to a terminal (or an orphan), or a node stamped now
                    if stamp[u] == clock:
                        d += distance[u]
                        break
                    d += 1
                    if up[u] < 0:
                        if up[u] != _TERMINAL:
                            d = -1
                        else:
                            stamp[u], distance[u] = clock, 1
                        break
                    u = up[u]
                if d < 0:
                    continue
                if d < best_distance:
                    best, best_arc, best_distance = j, c, d
                u = j  # stamp the path with its distances
                while stamp[u] != clock:
                    stamp[u], distance[u] = clock, d
                    d -= 1
                    u = up[u]
            if best >= 0:
                up[o] = best
                arc[o] = best_arc
                stamp[o], distance[o] = clock, best_distance + 1
                continue
            for a in range(start[o], start[o + 1]):
                j = head[a]
                if tree[j] != side:
                    continue
                if rcap[sister[a] if side == 1 else a] > 0 and not active[j]:
                    active[j] = True
                    queue[q_tail] = j
                    q_tail += 1
                    if q_tail > n:
                        q_tail = 0
                if up[j] == o:
                    up[j] = _ORPHAN
                    orphans[count] = j
                    count += 1
            tree[o] = 0
            up[o] = _NONE
    out = np.empty(first.size, np.int64)
    for e in range(first.size):
        out[e] = forward[e] - rcap[at[e]]
    return tree == 1, out
