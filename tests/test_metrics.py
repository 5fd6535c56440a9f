"""One-to-one matched precision/recall/F1 and curve quality on cases with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from voroskel.datasets.metrics import (
    RAVINE,
    RIDGE,
    Evaluator,
    Truth,
    curve_quality,
    greedy_match,
    sample_curves,
    sample_segments,
)
from voroskel.mesh.adjacency import Topology


def grid(nx: int, ny: int, dx: float = 1.0, dy: float = 1.0, y0: float = 0.0,
         jitter: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Flat triangulated grid: vertices ``(i dx, y0 + j dy, 0)`` and its unique edges."""
    x, y = np.meshgrid(np.arange(nx) * dx, y0 + np.arange(ny) * dy, indexing="ij")
    V = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    if jitter:
        inner = ((x > 0) & (x < x.max()) & (y > y.min()) & (y < y.max())).ravel()
        V[inner, :2] += np.random.default_rng(seed).uniform(-jitter, jitter,
                                                            (inner.sum(), 2))
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                        np.stack([a, c, d], -1).reshape(-1, 3)])
    return V, Topology.from_arrays(V, F).ev


def horizontal(V: np.ndarray, E: np.ndarray, y: float) -> np.ndarray:
    """Mask of the edges lying on the line ``y`` (both ends there)."""
    return np.isclose(V[E[:, 0], 1], y) & np.isclose(V[E[:, 1], 1], y)


def line_truth(x1: float, label: int = RIDGE, h: float = 1.0) -> Truth:
    """One true segment from the origin to ``(x1, 0, 0)``."""
    return Truth("line", np.array([[[0.0, 0, 0], [x1, 0, 0]]]), np.array([label]), h=h)


def sequential_greedy(ti, dj, len_t, len_d):
    """Reference: the pairs in order, each matching what both its samples have left."""
    left_t, left_d = np.array(len_t, float), np.array(len_d, float)
    for i, j in zip(ti, dj, strict=True):
        f = min(left_t[i], left_d[j])
        left_t[i] -= f
        left_d[j] -= f
    return len_t - left_t, len_d - left_d


@pytest.mark.parametrize("seed", range(5))
def test_greedy_rounds_equal_the_sequential_greedy_matching(seed: int) -> None:
    rng = np.random.default_rng(seed)
    nt, nd, p = 40, 60, 400
    ti, dj = rng.integers(0, nt, p), rng.integers(0, nd, p)
    d = rng.integers(0, 20, p)  # many ties, broken by (true, detected) index
    o = np.lexsort((dj, ti, d))
    # equal weights (one-to-one sample matching) and unequal ones (lengths)
    for len_t, len_d in ((np.ones(nt), np.ones(nd)),
                         (rng.uniform(0.1, 1, nt), rng.uniform(0.1, 1, nd))):
        mt, md, rounds = greedy_match(ti[o], dj[o], len_t, len_d)
        rt, rd = sequential_greedy(ti[o], dj[o], len_t, len_d)
        np.testing.assert_allclose(mt, rt, atol=1e-12)
        np.testing.assert_allclose(md, rd, atol=1e-12)
        assert mt.sum() == pytest.approx(md.sum())
        assert rounds >= 1


def test_perfect_detection_of_mesh_edges_scores_one() -> None:
    # a jittered grid (edges of many lengths); truth: a ridge row and a ravine column
    V, E = grid(12, 10, jitter=0.2)
    ridge = horizontal(V, E, 4.0) | (np.isclose(V[E[:, 0], 0], V[E[:, 1], 0])
                                     & np.isclose(V[E[:, 0], 0], 0.0))
    ravine = np.isclose(V[E[:, 0], 0], 11.0) & np.isclose(V[E[:, 1], 0], 11.0)
    labels = np.where(ridge[ridge | ravine], RIDGE, RAVINE)
    truth = Truth.from_edges("grid", V, E[ridge | ravine], labels, h=1.0)
    s = Evaluator(truth, V, E, tol=2.0).matched_scores(ridge, ravine)
    for key in ("precision_matched", "recall_matched", "f1_matched", "f1_matched_any",
                "f1_matched_ridge", "f1_matched_ravine"):
        assert s[key] == pytest.approx(1.0, abs=1e-12), key


def test_a_doubled_line_has_half_the_matched_precision() -> None:
    # rows every half edge: a second line half an edge from the true one
    V, E = grid(11, 9, dy=0.5, y0=-2.0)
    truth = line_truth(10.0)
    det = horizontal(V, E, 0.0) | horizontal(V, E, 0.5)
    ev = Evaluator(truth, V, E, tol=2.0)
    none = np.zeros_like(det)
    s, old = ev.matched_scores(det, none), ev.scores(det, none)
    assert s["precision_matched"] == pytest.approx(0.5, abs=1e-12)
    assert s["recall_matched"] == pytest.approx(1.0, abs=1e-12)
    assert s["f1_matched"] == pytest.approx(2 / 3, abs=1e-12)
    assert old["precision"] == pytest.approx(1.0)  # the old metric cannot see it


def test_one_line_for_a_doubled_truth_has_half_the_matched_recall() -> None:
    # the converse: two true lines half an edge apart, one of them detected
    V, E = grid(11, 9, dy=0.5, y0=-2.0)
    line = np.array([[0.0, 0, 0], [10.0, 0, 0]])
    truth = Truth.from_polylines("two", [line, line + [0, 0.5, 0]], [], h=1.0)
    det = horizontal(V, E, 0.0)
    s = Evaluator(truth, V, E, tol=2.0).matched_scores(det, np.zeros_like(det))
    assert s["precision_matched"] == pytest.approx(1.0, abs=1e-12)
    assert s["recall_matched"] == pytest.approx(0.5, abs=1e-12)


def test_closest_pairs_are_matched_first() -> None:
    # true lines A (y = 0) and B (y = 2.5), detected rows y = 0.5 and y = -1.5, tol 2.
    # Closest first, y = 0.5 takes A (0.5 away) and nothing is left for y = -1.5 or B:
    # P = R = 0.5 (pairing y = 0.5 with B and y = -1.5 with A would match everything;
    # the greedy matching is not the largest one)
    V, E = grid(11, 11, dy=0.5, y0=-2.0)
    line = np.array([[0.0, 0, 0], [10.0, 0, 0]])
    truth = Truth.from_polylines("ab", [line, line + [0, 2.5, 0]], [], h=1.0)
    det = horizontal(V, E, 0.5) | horizontal(V, E, -1.5)
    s = Evaluator(truth, V, E, tol=2.0).matched_scores(det, np.zeros_like(det))
    assert s["precision_matched"] == pytest.approx(0.5, abs=1e-12)
    assert s["recall_matched"] == pytest.approx(0.5, abs=1e-12)


def test_every_edge_labelled_scores_low_matched_but_high_length_based() -> None:
    # one true line along the middle row of a 20 x 6 grid, tol 2.5; every edge labelled
    # ridge. Length-based: the edge length within 2.5 of the line (rows |y| <= 2,
    # columns and diagonals up to |y| = 2.5) over all of it, 346.4 / 435.7:
    # P 0.795, R 1, F1 0.886. Matched: R 1, P = 20 / 435.7 (the line's length), F1 0.088.
    V, E = grid(21, 7, y0=-3.0)
    truth = line_truth(20.0)
    every = np.ones(len(E), bool)
    ev = Evaluator(truth, V, E, tol=2.5)
    s, old = ev.matched_scores(every, ~every), ev.scores(every, ~every)
    total = np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1).sum()
    assert total == pytest.approx(20 * 7 + 21 * 6 + np.sqrt(2) * 20 * 6)
    assert s["recall_matched"] == pytest.approx(1.0, abs=1e-12)
    assert s["precision_matched"] == pytest.approx(20.0 / total, abs=1e-12)
    assert s["f1_matched"] == pytest.approx(0.0878, abs=0.0005)
    assert s["f1_matched"] < 0.25
    within = 5 * 20 + 21 * (4 + 2 * 0.5) + np.sqrt(2) * (4 * 20 + 2 * 20 * 0.5)
    assert old["precision"] == pytest.approx(within / total, abs=0.01)
    assert old["f1"] == pytest.approx(0.886, abs=0.01)
    # an edge labelled both: typed counts it twice, untyped once
    both = ev.matched_scores(every, every)
    assert both["precision_matched_any"] == pytest.approx(s["precision_matched"])
    assert both["precision_matched"] == pytest.approx(s["precision_matched"] / 2)
    assert both["precision_matched_ravine"] == 0.0


@pytest.mark.parametrize(("offset", "expected"), [(1.5, 1.0), (-1.5, 1.0), (2.5, 0.0)])
def test_offset_line_matches_within_the_tolerance_only(offset: float, expected: float
                                                       ) -> None:
    V, E = grid(11, 13, dy=0.5, y0=-3.0)
    det = horizontal(V, E, offset)
    s = Evaluator(line_truth(10.0), V, E, tol=2.0).matched_scores(det, np.zeros_like(det))
    for key in ("precision_matched", "recall_matched", "f1_matched", "f1_matched_any"):
        assert s[key] == pytest.approx(expected, abs=1e-12), key


def test_typed_matching_needs_the_right_label() -> None:
    V, E = grid(11, 5, y0=-2.0)
    det = horizontal(V, E, 0.0)
    none = np.zeros_like(det)
    s = Evaluator(line_truth(10.0, RIDGE), V, E, tol=2.0).matched_scores(none, det)
    assert s["f1_matched"] == 0.0
    assert s["precision_matched"] == 0.0 and s["recall_matched"] == 0.0
    assert s["f1_matched_any"] == pytest.approx(1.0, abs=1e-12)
    assert s["f1_matched_ridge"] == 0.0 and s["recall_matched_ridge"] == 0.0
    assert np.isnan(s["f1_matched_ravine"])  # no true ravine
    assert s["precision_matched_ravine"] == 0.0


def test_matching_lengths_does_not_penalise_finer_or_coarser_sampling() -> None:
    # 33 detected edges of 0.3 h (2 samples of 0.15 h each) on a true segment cut in
    # 0.25 h pieces: counting samples one-to-one would give precision 0.6. Greedy
    # matching of misaligned samples leaves a few crumbs (0.15 % here) unmatched.
    n = 33
    x = np.linspace(0.0, 10.0, n + 1)
    V = np.stack([x, np.zeros_like(x), np.zeros_like(x)], 1)
    E = np.stack([np.arange(n), np.arange(1, n + 1)], 1)
    on = np.ones(n, bool)
    ev = Evaluator(line_truth(10.0), V, E, tol=2.0)
    assert len(ev.match_p) == 40 and len(ev._det_w) == 66
    s = ev.matched_scores(on, ~on)
    assert s["precision_matched"] == pytest.approx(1.0, abs=0.003)
    assert s["recall_matched"] == pytest.approx(s["precision_matched"], abs=1e-12)
    # a densely sampled true curve (2000 tiny segments) against one detected edge per h
    t = np.linspace(0.0, 10.0, 2001)
    truth = Truth.from_polylines("dense", [np.stack([t, 0 * t, 0 * t], 1)], [], h=1.0)
    x = np.arange(11.0)
    V = np.stack([x, np.zeros_like(x), np.zeros_like(x)], 1)
    E = np.stack([np.arange(10), np.arange(1, 11)], 1)
    ev = Evaluator(truth, V, E, tol=2.0)
    assert len(ev.match_p) == 40  # about one sample per h/4, not one per segment
    s = ev.matched_scores(np.ones(10, bool), np.zeros(10, bool))
    assert s["f1_matched"] == pytest.approx(1.0, abs=0.003)


def test_sample_curves_cuts_long_segments_like_edges_and_groups_short_ones() -> None:
    V, E = grid(6, 4, jitter=0.2, seed=3)
    seg = np.stack([V[E[:, 0]], V[E[:, 1]]], 1)
    lab = np.arange(len(E)) % 2
    p, w, lb = sample_curves(seg, lab, 0.25)
    q, wq, own = sample_segments(seg[:, 0], seg[:, 1], 0.25)
    # same samples as the edges cut one by one (edges are all longer than 0.25)
    order_a, order_b = np.lexsort(p.T), np.lexsort(q.T)
    np.testing.assert_allclose(p[order_a], q[order_b], atol=1e-12)
    np.testing.assert_allclose(w[order_a], wq[order_b], atol=1e-12)
    np.testing.assert_array_equal(lb[order_a], lab[own][order_b])
    # a closed circle of 4096 tiny segments: total length kept, about 4 samples per unit
    t = np.linspace(0, 2 * np.pi, 4097)
    circle = np.stack([np.cos(t), np.sin(t), 0 * t], 1)
    truth = Truth.from_polylines("c", [circle], [circle * 2], h=1.0)
    p, w, lb = sample_curves(truth.segments, truth.labels, 0.25)
    for c, r in ((RIDGE, 1.0), (RAVINE, 2.0)):
        assert w[lb == c].sum() == pytest.approx(truth.length(c), rel=1e-12)
        assert (lb == c).sum() == pytest.approx(truth.length(c) / 0.25, abs=1.5)
        np.testing.assert_allclose(np.linalg.norm(p[lb == c], axis=1), r, atol=1e-5)
    assert w.max() < 2 * 0.25


def test_curve_quality_of_hand_made_masks() -> None:
    # a straight chain of 10 edges
    V, E = grid(11, 3)
    row = horizontal(V, E, 1.0)
    q = curve_quality(E, row, len(V))
    assert q == {"polylines": 1, "median_polyline_edges": 10.0, "single_edge_share": 0.0,
                 "branching_share": 0.0}
    # a ladder: two rails of 10 edges and 11 rungs; the 18 inner rail vertices have
    # three edges, the 4 corners two; chains: one of 3 edges round each end, the other
    # 16 rail edges and 9 rungs alone
    rails = horizontal(V, E, 0.0) | horizontal(V, E, 1.0)
    rungs = np.isclose(V[E[:, 0], 0], V[E[:, 1], 0]) & (V[E].max(axis=1)[:, 1] <= 1.0)
    q = curve_quality(E, rails | rungs, len(V))
    assert q["branching_share"] == pytest.approx(18 / 22)
    assert q["polylines"] == 27
    assert q["single_edge_share"] == pytest.approx(25 / 27)
    assert q["median_polyline_edges"] == 1.0
    # isolated edges: every other edge of the chain (no shared vertex)
    ids = np.flatnonzero(row)[np.argsort(V[E[row, 0], 0])]
    iso = np.zeros_like(row)
    iso[ids[::2]] = True
    q = curve_quality(E, iso, len(V))
    assert q["polylines"] == 5
    assert q["single_edge_share"] == 1.0 and q["median_polyline_edges"] == 1.0
    assert q["branching_share"] == 0.0
    # nothing labelled
    q = curve_quality(E, np.zeros_like(row), len(V))
    assert q["polylines"] == 0
    assert all(np.isnan(q[k]) for k in ("median_polyline_edges", "single_edge_share",
                                        "branching_share"))


def test_evaluate_reports_matched_scores_and_curve_quality() -> None:
    V, E = grid(11, 5, y0=-2.0)
    ridge = horizontal(V, E, 0.0)
    ravine = horizontal(V, E, 2.0)
    out = Evaluator(line_truth(10.0), V, E, tol=1.0).evaluate(ridge, ravine)
    assert out["f1_matched"] == pytest.approx(2 / 3)  # P 1/2, R 1
    assert out["recall_matched"] == pytest.approx(1.0)
    assert out["f1"] == pytest.approx(2 / 3)  # the second line is beyond tol = 1
    assert out["ridge_polylines"] == 1 and out["ravine_polylines"] == 1
    assert out["polylines"] == 2 and out["median_polyline_edges"] == 10.0
    assert out["ridge_single_edge_share"] == 0.0 and out["ravine_branching_share"] == 0.0
    assert out["f1_matched_ridge"] == pytest.approx(1.0)
    assert out["precision_matched_ravine"] == 0.0


def test_empty_truth_or_detection() -> None:
    V, E = grid(5, 3)
    none = np.zeros(len(E), bool)
    s = Evaluator(line_truth(4.0), V, E).matched_scores(none, none)
    assert np.isnan(s["precision_matched"]) and s["recall_matched"] == 0.0
    assert s["f1_matched"] == 0.0
    empty = Truth("none", np.zeros((0, 2, 3)), np.zeros(0, dtype=np.int64), h=1.0)
    s = Evaluator(empty, V, E).matched_scores(~none, none)
    assert s["precision_matched"] == 0.0 and np.isnan(s["recall_matched"])
