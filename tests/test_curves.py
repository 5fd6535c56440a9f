"""Clean curves on hand-made labellings of flat grids and of analytic shapes."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from tests.grids import grid
from voroskel.datasets.metrics import curve_quality
from voroskel.mesh import adjacency
from voroskel.mesh.adjacency import Topology
from voroskel.robust import curves


def edges_where(t: Topology, cond) -> np.ndarray:
    """Edges whose two end points satisfy ``cond(x, y)``."""
    ok = cond(t.V[:, 0], t.V[:, 1])
    return ok[t.ev].all(axis=1)


def quality(t: Topology, mask: np.ndarray) -> dict:
    return curve_quality(t.ev, mask, len(t.V))


def test_short_fragments_are_dropped() -> None:
    t = grid()
    line = edges_where(t, lambda x, y: (y == 10) & (x >= 5) & (x <= 35))  # 30 edges
    speck = edges_where(t, lambda x, y: (y == 3) & (x >= 20) & (x <= 22))  # 2 edges
    np.testing.assert_array_equal(curves.drop_short(line | speck, t.V, t.ev, 8.0), line)
    np.testing.assert_array_equal(curves.drop_short(line | speck, t.V, t.ev, 2.0),
                                  line | speck)
    assert not curves.drop_short(line | speck, t.V, t.ev, 31.0).any()
    assert not curves.drop_short(np.zeros(len(t.ev), bool), t.V, t.ev, 1.0).any()


def test_within_marks_the_vertices_near_marked_ones() -> None:
    t = grid()
    marked = (t.V[:, 0] == 10) & (t.V[:, 1] == 10)
    near = curves.within(t.V, marked, 1.5)
    # the vertex and its eight grid neighbours (distance 1 and sqrt 2)
    assert near.sum() == 9 and near[marked].all()
    assert np.abs(t.V[near, :2] - 10).max() == 1.0
    assert not curves.within(t.V, np.zeros(len(t.V), bool), 5.0).any()


def on_row(t: Topology, y: float, x0: float, x1: float) -> np.ndarray:
    """The axis edges of the row ``y`` between ``x0`` and ``x1``."""
    P, Q = t.V[t.ev[:, 0]], t.V[t.ev[:, 1]]
    return ((P[:, 1] == y) & (Q[:, 1] == y) & (np.minimum(P[:, 0], Q[:, 0]) >= x0)
            & (np.maximum(P[:, 0], Q[:, 0]) <= x1))


def test_spurs_go_long_branches_and_lone_pieces_stay() -> None:
    t = grid(30, 20, alternate=False)
    line = on_row(t, 10, 2, 28)
    spur = on_column(t, 15, 10, 12)  # a 2-edge branch off the middle
    branch = on_column(t, 8, 10, 18)  # an 8-edge one
    lone = on_row(t, 3, 5, 6)  # a 1-edge piece: no junction, not a spur
    out = curves.prune_spurs(line | spur | branch | lone, t.V, t.ev, 3.0, 2)
    assert np.array_equal(out, line | branch | lone)


def on_column(t: Topology, x: float, y0: float, y1: float) -> np.ndarray:
    P, Q = t.V[t.ev[:, 0]], t.V[t.ev[:, 1]]
    return ((P[:, 0] == x) & (Q[:, 0] == x) & (np.minimum(P[:, 1], Q[:, 1]) >= y0)
            & (np.maximum(P[:, 1], Q[:, 1]) <= y1))


def square(t: Topology, x0: float, y0: float, k: int) -> np.ndarray:
    return (on_row(t, y0, x0, x0 + k) | on_row(t, y0 + k, x0, x0 + k)
            | on_column(t, x0, y0, y0 + k) | on_column(t, x0 + k, y0, y0 + k))


def test_short_cycles_are_broken_at_their_costliest_edge_long_ones_stay() -> None:
    t = grid(30, 20, alternate=False)
    small = square(t, 2, 2, 2)  # 8 edges
    big = square(t, 10, 2, 8)  # 32 edges
    cost = np.ones(len(t.ev))
    costly = np.flatnonzero(small)[3]
    cost[costly] = 5.0
    out = curves.break_short_cycles(small | big, t.ev, cost, 12)
    assert np.array_equal(out, (small | big) & (np.arange(len(t.ev)) != costly))


def test_full_triangles_lose_their_costliest_edge() -> None:
    t = grid(30, 20, alternate=False)
    tri = np.isin(np.arange(len(t.ev)), np.flatnonzero(
        np.isin(t.ef, [0]).any(axis=1)))  # the three edges of face 0
    assert tri.sum() == 3
    cost = np.linalg.norm(t.V[t.ev[:, 0]] - t.V[t.ev[:, 1]], axis=1)
    out = curves.break_triangles(tri, t.face_edges, cost)
    assert out.sum() == 2 and cost[out].max() == 1.0  # the diagonal went


def test_bridges_join_chains_ahead_through_the_band_only() -> None:
    t = grid(30, 20, alternate=False)
    left, right = on_row(t, 10, 2, 12), on_row(t, 10, 14, 28)
    n = len(t.V)
    kept = np.zeros(n, dtype=bool)
    kept[t.ev[left | right].ravel()] = True
    band = np.abs(t.V[:, 1] - 10) <= 1
    cost = np.linalg.norm(t.V[t.ev[:, 0]] - t.V[t.ev[:, 1]], axis=1)
    out = curves.bridge_gaps(left | right, t.V, t.ev, kept, band, cost, 2.5, None, 0.5, 1.5)
    assert np.array_equal(out, on_row(t, 10, 2, 28))  # the straight two-edge gap
    # not through a band that does not reach across, nor beyond the cost
    assert np.array_equal(curves.bridge_gaps(left | right, t.V, t.ev, kept,
                                             band & (t.V[:, 0] != 13), cost, 2.5, None, 0.5, 1.5),
                          left | right)
    short = curves.bridge_gaps(left | right, t.V, t.ev, kept, band, cost, 1.5, None, 0.5, 1.5)
    assert np.array_equal(short, left | right)
    # a chain end does not bridge backwards onto a curve behind it
    behind = on_row(t, 10, 2, 12) | on_column(t, 16, 5, 9)
    kept2 = np.zeros(n, dtype=bool)
    kept2[t.ev[behind].ravel()] = True
    out = curves.bridge_gaps(behind, t.V, t.ev, kept2, np.ones(n, bool), cost, 20.0, None, 0.5, 1.5)
    assert not (out & ~behind & on_row(t, 10, 12, 16)).any()


def test_bounded_paths_are_dijkstras() -> None:
    rng = np.random.default_rng(5)
    t = grid(12, 9, alternate=False)
    cost = rng.uniform(0.5, 2.0, len(t.ev))
    n = len(t.V)
    g = adjacency.weighted_graph(t.ev, np.ones(len(t.ev), bool), cost, n)
    sources = np.array([0, 17, 40, 77])
    src, v, d, pred = curves._bounded_paths(g, sources, 4.0)
    D = dijkstra(g, indices=sources, limit=4.0)
    reach = np.isfinite(D)
    assert len(src) == reach.sum()
    assert np.allclose(d, D[src, v])
    # predecessors lie on cheapest paths
    step = pred >= 0
    w = sp.csr_matrix(g)[pred[step], v[step]].A1
    assert np.allclose(D[src[step], pred[step]] + w, d[step])
