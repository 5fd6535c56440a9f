"""cos phi, percentile thresholds and hysteresis on hand-made cases."""

from __future__ import annotations

import numpy as np
import pytest

from voroskel.errors import InputError
from voroskel.mesh import adjacency
from voroskel.skeleton import sharpness


def test_cos_phi_of_known_fold() -> None:
    # two unit normals at 120 degrees, one boundary edge
    n = np.array([[0, 0, 1.0], [0, np.sin(2 * np.pi / 3), np.cos(2 * np.pi / 3)]])
    ef = np.array([[0, 1], [0, -1]])
    c = sharpness.cos_phi(n, ef)
    assert c[0] == pytest.approx(-0.5)
    assert np.isnan(c[1])


def test_skeletal_normals_point_toward_surface() -> None:
    # surface triangle at z = 1 facing up; skeletal copies at z = 0, wound both ways
    V = np.array([[0, 0, 1], [1, 0, 1], [0, 1, 1.0]])
    F = np.array([[0, 1, 2]])
    X = V - [0, 0, 1]
    for Xw in (X, X[[0, 2, 1]]):  # the second maps the triangle mirrored (wound down)
        n_in = sharpness.skeletal_normals(Xw, V, F, np.array([True]), "inner")
        assert n_in[0] @ [0, 0, 1] == pytest.approx(1.0)
    above = V + np.array([0.0, 0.0, 1.0])
    n_out = sharpness.skeletal_normals(above, V, F, np.array([True]), "outer")
    assert n_out[0] @ [0, 0, -1] == pytest.approx(1.0)  # outer skeleton above: down


def test_zero_area_and_invalid_triangles_get_nan() -> None:
    V = np.array([[0, 0, 1], [1, 0, 1], [0, 1, 1.0], [1, 1, 1]])
    F = np.array([[0, 1, 2], [1, 3, 2]])
    X = V.copy()
    X[3] = X[1]  # second skeletal triangle collapses
    n = sharpness.skeletal_normals(X, V, F, np.array([True, True]), "inner")
    assert np.isfinite(n[0]).all() and np.isnan(n[1]).all()
    n = sharpness.skeletal_normals(V, V, F, np.array([False, True]), "inner")
    assert np.isnan(n[0]).all()


def test_percentile_thresholds_split_the_data() -> None:
    rng = np.random.default_rng(0)
    cos = rng.uniform(-1, 1, 10_000)
    cos[::17] = np.nan
    t3, t5 = sharpness.percentile_thresholds(cos, 3, 5)
    finite = cos[np.isfinite(cos)]
    assert np.mean(finite < t3) == pytest.approx(0.03, abs=0.002)
    assert np.mean(finite < t5) == pytest.approx(0.05, abs=0.002)
    assert t3 < t5
    assert np.isnan(sharpness.percentile_thresholds(np.full(5, np.nan), 3, 5)).all()


def test_hysteresis_keeps_weak_chains_holding_a_strong_edge() -> None:
    # path A: 0-1-2-3 with one strong edge; path B: 10-11-12 all weak;
    # isolated weak edge 20-21; strong edge alone 30-31
    ev = np.array([[0, 1], [1, 2], [2, 3], [10, 11], [11, 12], [20, 21], [30, 31], [3, 4]])
    strong = np.array([0, 1, 0, 0, 0, 0, 1, 0], bool)
    weak = np.array([1, 1, 1, 1, 1, 1, 1, 0], bool)
    kept = adjacency.hysteresis(ev, strong, weak, 40)
    np.testing.assert_array_equal(kept, [1, 1, 1, 0, 0, 0, 1, 0])


def test_hysteresis_chains_join_at_shared_vertices_only() -> None:
    # two weak edges touching at vertex 5 form one chain
    ev = np.array([[4, 5], [5, 6], [7, 8]])
    kept = adjacency.hysteresis(ev, np.array([1, 0, 0], bool), np.ones(3, bool), 9)
    np.testing.assert_array_equal(kept, [1, 1, 0])


def cube() -> tuple[np.ndarray, np.ndarray]:
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return V, F


def test_a_cube_has_exactly_twelve_sharp_edges() -> None:
    from voroskel.mesh import mesh_from_arrays
    from voroskel.mesh.orientation import face_normals

    V, F = cube()
    m = mesh_from_arrays(V, F)
    n = face_normals(V, F)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    ev = m.ev_indices()
    s = sharpness.sharp_edges(sharpness.cos_phi(n, m.ef_indices()), ev, 8, 0.5, 0.5,
                              percentiles=False)
    assert s.hysteresis.sum() == s.strong.sum() == 12
    # exactly the axis-parallel edges, not the face diagonals
    d = np.abs(V[ev[:, 0]] - V[ev[:, 1]]).sum(axis=1)
    np.testing.assert_array_equal(s.hysteresis, d == 1)
    # by percentiles: 12 of the 18 edges have cos = 0, so T_70% lies between 0 and 1
    p = sharpness.sharp_edges(sharpness.cos_phi(n, m.ef_indices()), ev, 8, 70, 70)
    assert 0 < p.t_strong < 1 and p.hysteresis.sum() == 12


def test_strip_with_one_strong_and_two_weak_edges() -> None:
    # a chain 0-1-2-3-4 of edges with cos phi -0.9 (strong), -0.5, -0.5 (weak), 0.9, 0.9;
    # and a separate weak edge 10-11 (-0.5) and an unknown one 20-21 (NaN)
    ev = np.array([[1, 2], [0, 1], [2, 3], [3, 4], [4, 5], [10, 11], [20, 21]])
    cos = np.array([-0.5, -0.9, -0.5, 0.9, 0.9, -0.5, np.nan])
    s = sharpness.sharp_edges(cos, ev, 30, strong=-0.8, weak=0.0, percentiles=False)
    np.testing.assert_array_equal(s.strong, [0, 1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(s.weak, [1, 1, 1, 0, 0, 1, 0])
    np.testing.assert_array_equal(s.hysteresis, [1, 1, 1, 0, 0, 0, 0])
    # the same by percentiles of the 6 finite values: T_10% and T_70%
    p = sharpness.sharp_edges(cos, ev, 30, 10, 70)
    assert p.t_strong < -0.5 < p.t_weak < 0.9
    np.testing.assert_array_equal(p.hysteresis, s.hysteresis)


def test_sharp_edges_refuses_weak_below_strong() -> None:
    with pytest.raises(InputError, match="weak"):
        sharpness.sharp_edges(np.zeros(3), np.array([[0, 1], [1, 2], [2, 3]]), 4, 5, 3)
    with pytest.raises(InputError, match="percentiles"):
        sharpness.sharp_edges(np.zeros(3), np.array([[0, 1], [1, 2], [2, 3]]), 4, 5, 300)


def test_below_is_false_on_nan() -> None:
    np.testing.assert_array_equal(sharpness.below(np.array([0.0, np.nan, 2.0]), 1.0),
                                  [True, False, False])
