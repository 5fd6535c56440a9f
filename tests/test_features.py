"""Distance filter and polylines on hand-made edge sets."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from voroskel import features


def as_edge_set(lines: list[np.ndarray]) -> set[tuple[int, int]]:
    out = set()
    for p in lines:
        for a, b in itertools.pairwise(p):
            out.add((min(a, b), max(a, b)))
    return out


def test_path_comes_out_in_order() -> None:
    ev = np.array([[2, 3], [0, 1], [1, 2], [3, 4]])
    lines = features.polylines(ev, np.ones(4, bool), 5)
    assert len(lines) == 1
    p = lines[0].tolist()
    assert p in ([0, 1, 2, 3, 4], [4, 3, 2, 1, 0])


def test_cycle_is_closed() -> None:
    ev = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    (p,) = features.polylines(ev, np.ones(4, bool), 4)
    assert len(p) == 5 and p[0] == p[-1]
    assert sorted(p[:-1].tolist()) == [0, 1, 2, 3]


def test_junction_splits_into_three_polylines() -> None:
    # a Y: centre 0 with arms 0-1-2, 0-3-4, 0-5
    ev = np.array([[0, 1], [1, 2], [0, 3], [3, 4], [0, 5], [6, 7]])
    mask = np.array([1, 1, 1, 1, 1, 0], bool)
    lines = features.polylines(ev, mask, 8)
    assert len(lines) == 3
    assert all(0 in (p[0], p[-1]) for p in lines)  # every arm ends at the junction
    assert as_edge_set(lines) == {(0, 1), (1, 2), (0, 3), (3, 4), (0, 5)}


def test_polylines_cover_every_edge_once_on_random_graphs() -> None:
    rng = np.random.default_rng(0)
    n = 60
    ev = np.unique(np.sort(rng.integers(0, n, size=(120, 2)), axis=1), axis=0)
    ev = ev[ev[:, 0] != ev[:, 1]]
    mask = rng.uniform(size=len(ev)) < 0.6
    lines = features.polylines(ev, mask, n)
    assert sum(len(p) - 1 for p in lines) == mask.sum()
    assert as_edge_set(lines) == {tuple(e) for e in ev[mask]}
    deg = np.bincount(ev[mask].ravel(), minlength=n)
    for p in lines:  # interior vertices of a polyline have feature degree 2
        inner = p[1:-1] if p[0] != p[-1] else p[:-1]
        assert (deg[inner] == 2).all() or p[0] == p[-1]
    assert features.polylines(ev, np.zeros(len(ev), bool), n) == []


def test_distance_threshold_and_filter() -> None:
    d = np.array([1.0, 2.0, 3.0, 4.0, np.nan])
    F = np.array([[0, 1, 2], [1, 2, 3], [2, 3, 4]])
    t = features.distance_threshold(d, F, np.array([True, True, False]), 50)
    assert t == pytest.approx(2.5)  # median of vertices 0..3
    ev = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    kept = features.distance_filter(ev, np.ones(4, bool), d, t)
    np.testing.assert_array_equal(kept, [True, False, False, False])
