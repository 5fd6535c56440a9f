"""Distance filter and polylines on hand-made edge sets."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from voroskel.mesh import adjacency
from voroskel.skeleton import features


def as_edge_set(lines: list[np.ndarray]) -> set[tuple[int, int]]:
    out = set()
    for p in lines:
        for a, b in itertools.pairwise(p):
            out.add((min(a, b), max(a, b)))
    return out


def test_path_comes_out_in_order() -> None:
    ev = np.array([[2, 3], [0, 1], [1, 2], [3, 4]])
    lines = adjacency.polylines(ev, np.ones(4, bool), 5)
    assert len(lines) == 1
    p = lines[0].tolist()
    assert p in ([0, 1, 2, 3, 4], [4, 3, 2, 1, 0])


def test_cycle_is_closed() -> None:
    ev = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    (p,) = adjacency.polylines(ev, np.ones(4, bool), 4)
    assert len(p) == 5 and p[0] == p[-1]
    assert sorted(p[:-1].tolist()) == [0, 1, 2, 3]


def test_junction_splits_into_three_polylines() -> None:
    # a Y: centre 0 with arms 0-1-2, 0-3-4, 0-5
    ev = np.array([[0, 1], [1, 2], [0, 3], [3, 4], [0, 5], [6, 7]])
    mask = np.array([1, 1, 1, 1, 1, 0], bool)
    lines = adjacency.polylines(ev, mask, 8)
    assert len(lines) == 3
    assert all(0 in (p[0], p[-1]) for p in lines)  # every arm ends at the junction
    assert as_edge_set(lines) == {(0, 1), (1, 2), (0, 3), (3, 4), (0, 5)}


def test_polylines_cover_every_edge_once_on_random_graphs() -> None:
    rng = np.random.default_rng(0)
    n = 60
    ev = np.unique(np.sort(rng.integers(0, n, size=(120, 2)), axis=1), axis=0)
    ev = ev[ev[:, 0] != ev[:, 1]]
    mask = rng.uniform(size=len(ev)) < 0.6
    lines = adjacency.polylines(ev, mask, n)
    assert sum(len(p) - 1 for p in lines) == mask.sum()
    assert as_edge_set(lines) == {tuple(e) for e in ev[mask]}
    deg = np.bincount(ev[mask].ravel(), minlength=n)
    for p in lines:  # interior vertices of a polyline have feature degree 2
        inner = p[1:-1] if p[0] != p[-1] else p[:-1]
        assert (deg[inner] == 2).all() or p[0] == p[-1]
    assert adjacency.polylines(ev, np.zeros(len(ev), bool), n) == []


def test_distance_threshold_and_filter() -> None:
    d = np.array([1.0, 2.0, 3.0, 4.0, np.nan])
    F = np.array([[0, 1, 2], [1, 2, 3], [2, 3, 4]])
    t = features.distance_threshold(d, F, np.array([True, True, False]), 50)
    assert t == pytest.approx(2.5)  # median of vertices 0..3
    ev = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    kept = features.distance_filter(ev, np.ones(4, bool), d, t)
    np.testing.assert_array_equal(kept, [True, False, False, False])


def test_polylines_run_straight_through_junctions_when_points_are_given() -> None:
    # a T at vertex 1 (0-1-2 straight, 1-3 a branch), a crossing at 10, and a sharp
    # V at 20 (a turn of 150 degrees: no through-line)
    V = np.zeros((30, 3))
    V[[0, 1, 2, 3]] = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0]]
    V[[10, 11, 12, 13, 14]] = [[10, 0, 0], [9, 0, 0], [11, 0, 0], [10, 1, 0], [10, -1, 0]]
    V[[20, 21, 22, 23]] = [[20, 0, 0], [21, 0.2, 0], [21, -0.2, 0], [19, 0, 0]]
    E = np.array([[0, 1], [1, 2], [1, 3], [10, 11], [10, 12], [10, 13], [10, 14],
                  [20, 21], [20, 22], [20, 23]])
    mask = np.ones(len(E), bool)
    split = adjacency.polylines(E, mask, len(V))
    assert len(split) == len(E)  # without points every junction ends its chains
    lines = {min(tuple(p.tolist()), tuple(p[::-1].tolist()))
             for p in adjacency.polylines(E, mask, len(V), V)}
    # at 20, 21 continues into 23 (a turn of 11 degrees); 22 would turn 157 from 21
    assert lines == {(0, 1, 2), (1, 3), (11, 10, 12), (13, 10, 14), (21, 20, 23), (20, 22)}
    # every feature edge is in exactly one polyline either way
    used = sorted(tuple(sorted(s)) for p in lines for s in itertools.pairwise(p))
    assert used == sorted(tuple(sorted(e)) for e in E.tolist())
