"""cos phi, percentile thresholds and hysteresis on hand-made cases."""

from __future__ import annotations

import numpy as np
import pytest

from voroskel import sharpness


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
    kept = sharpness.hysteresis(ev, strong, weak, 40)
    np.testing.assert_array_equal(kept, [1, 1, 1, 0, 0, 0, 1, 0])


def test_hysteresis_chains_join_at_shared_vertices_only() -> None:
    # two weak edges touching at vertex 5 form one chain
    ev = np.array([[4, 5], [5, 6], [7, 8]])
    kept = sharpness.hysteresis(ev, np.array([1, 0, 0], bool), np.ones(3, bool), 9)
    np.testing.assert_array_equal(kept, [1, 1, 0])
