"""Clean curves on hand-made labellings of flat grids and of analytic shapes."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from analysis.metrics import curve_quality
from tests.grids import grid
from voroskel import curves, shapes
from voroskel.pipeline import Topology


def edges_where(t: Topology, cond) -> np.ndarray:
    """Edges whose two end points satisfy ``cond(x, y)``."""
    ok = cond(t.V[:, 0], t.V[:, 1])
    return ok[t.ev].all(axis=1)


def quality(t: Topology, mask: np.ndarray) -> dict:
    return curve_quality(t.ev, mask, len(t.V))


def clean(t: Topology, mask: np.ndarray, **kw) -> np.ndarray:
    return curves.clean_curves(mask, t.V, t.F, t.ev, t.ef, **kw)


def test_a_band_three_edges_wide_becomes_one_line() -> None:
    t = grid()
    band = edges_where(t, lambda x, y: (x >= 5) & (x <= 35) & (y >= 9) & (y <= 11))
    q0 = quality(t, band)
    assert q0["branching_share"] > 0.5
    out = clean(t, band)
    q = quality(t, out)
    assert q["polylines"] == 1 and q["branching_share"] == 0
    # it runs along the band, in its middle, nearly its whole length
    mid = t.V[t.ev[out]].mean(axis=1)
    assert np.abs(mid[:, 1] - 10).max() <= 1.0
    assert np.ptp(mid[:, 0]) > 25
    assert out.sum() <= 40  # about one edge per unit of length, not a band


def test_thinning_follows_the_strongest_vertices() -> None:
    t = grid()
    band = edges_where(t, lambda x, y: (x >= 5) & (x <= 35) & (y >= 8) & (y <= 12))
    crest = -np.abs(t.V[:, 1] - 9)  # the strongest row is y = 9, off the middle
    out = curves.thin(band, t.V, t.F, t.ev, t.ef, strength=crest)
    mid = t.V[t.ev[out]].mean(axis=1)
    assert np.median(np.abs(mid[:, 1] - 9)) < 0.5


def test_a_ladder_becomes_one_line() -> None:
    t = grid()
    rails = edges_where(t, lambda x, y: (y >= 9) & (y <= 10) & (x >= 5) & (x <= 35))
    out = clean(t, rails)
    q = quality(t, out)
    assert q["polylines"] == 1 and q["single_edge_share"] == 0
    assert out.sum() <= 40


def test_a_short_gap_is_closed_and_a_long_one_is_not() -> None:
    t = grid()
    two = edges_where(t, lambda x, y: (y == 10) & (((x >= 5) & (x <= 18))
                                                   | ((x >= 21) & (x <= 35))))
    out = clean(t, two)
    assert quality(t, out)["polylines"] == 1
    far = edges_where(t, lambda x, y: (y == 10) & (((x >= 1) & (x <= 14))
                                                   | ((x >= 27) & (x <= 39))))
    out = clean(t, far)
    assert quality(t, out)["polylines"] == 2
    np.testing.assert_array_equal(out, far)  # already clean: nothing changes


def test_gaps_are_closed_only_ahead_of_a_curve_end() -> None:
    t = grid()
    # a line ending at x = 18 and a parallel line 3 away beside it (not ahead)
    side = edges_where(t, lambda x, y: ((y == 10) & (x >= 5) & (x <= 18))
                       | ((y == 13) & (x >= 5) & (x <= 18)))
    np.testing.assert_array_equal(clean(t, side), side)


def test_short_fragments_are_dropped() -> None:
    t = grid()
    line = edges_where(t, lambda x, y: (y == 10) & (x >= 5) & (x <= 35))
    speck = edges_where(t, lambda x, y: (y == 3) & (x >= 20) & (x <= 22))
    out = clean(t, line | speck)
    np.testing.assert_array_equal(out, line)
    out = clean(t, line | speck, params=curves.CurveParams(min_length=1.0))
    np.testing.assert_array_equal(out, line | speck)


def test_a_junction_survives() -> None:
    t = grid()
    tee = edges_where(t, lambda x, y: ((y == 10) & (x >= 5) & (x <= 35))
                      | ((x == 20) & (y >= 10) & (y <= 19)))
    out = clean(t, tee)
    np.testing.assert_array_equal(out, tee)


def test_a_broken_loop_is_closed() -> None:
    V, F, crease = shapes.lens(n_rings=20, n_around=96)
    t = Topology.from_arrays(V, F)
    on = np.zeros(len(V), dtype=bool)
    on[crease] = True
    ring = on[t.ev].all(axis=1)
    broken = ring.copy()
    gap = on[t.ev].all(axis=1) & np.isin(t.ev, crease[10:12]).any(axis=1)
    broken[gap] = False
    assert quality(t, broken)["polylines"] == 1  # a path, no longer a loop
    out = clean(t, broken)
    deg = np.bincount(t.ev[out].ravel(), minlength=len(V))
    assert (deg[deg > 0] == 2).all()  # a loop again
    assert out.sum() >= ring.sum() - 1


def test_empty_and_wrong_masks() -> None:
    t = grid(5, 5)
    assert not clean(t, np.zeros(len(t.ev), bool)).any()
    from voroskel.errors import InputError

    with pytest.raises(InputError, match="edges"):
        clean(t, np.zeros(3, bool))


# --- chain clean-up (voroskel.curves) ---------------------------------------------------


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
    out = curves.prune_spurs(line | spur | branch | lone, t.V, t.ev, 3.0)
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
    out = curves.break_triangles(tri, t.ev, t.ef, cost)
    assert out.sum() == 2 and cost[out].max() == 1.0  # the diagonal went


def test_bridges_join_chains_ahead_through_the_band_only() -> None:
    t = grid(30, 20, alternate=False)
    left, right = on_row(t, 10, 2, 12), on_row(t, 10, 14, 28)
    n = len(t.V)
    kept = np.zeros(n, dtype=bool)
    kept[t.ev[left | right].ravel()] = True
    band = np.abs(t.V[:, 1] - 10) <= 1
    cost = np.linalg.norm(t.V[t.ev[:, 0]] - t.V[t.ev[:, 1]], axis=1)
    out = curves.bridge_gaps(left | right, t.V, t.ev, kept, band, cost, 2.5)
    assert np.array_equal(out, on_row(t, 10, 2, 28))  # the straight two-edge gap
    # not through a band that does not reach across, nor beyond the cost
    assert np.array_equal(curves.bridge_gaps(left | right, t.V, t.ev, kept,
                                             band & (t.V[:, 0] != 13), cost, 2.5),
                          left | right)
    assert np.array_equal(curves.bridge_gaps(left | right, t.V, t.ev, kept, band, cost, 1.5),
                          left | right)
    # a chain end does not bridge backwards onto a curve behind it
    behind = on_row(t, 10, 2, 12) | on_column(t, 16, 5, 9)
    kept2 = np.zeros(n, dtype=bool)
    kept2[t.ev[behind].ravel()] = True
    out = curves.bridge_gaps(behind, t.V, t.ev, kept2, np.ones(n, bool), cost, 20.0)
    assert not (out & ~behind & on_row(t, 10, 12, 16)).any()


def test_bounded_paths_are_dijkstras() -> None:
    rng = np.random.default_rng(5)
    t = grid(12, 9, alternate=False)
    cost = rng.uniform(0.5, 2.0, len(t.ev))
    n = len(t.V)
    g = curves._edge_graph(t.ev, np.ones(len(t.ev), bool), cost, n)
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
