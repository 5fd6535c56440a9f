"""Laplacian smoothing flow: the update rule, noise reduction, invalid parts."""

from __future__ import annotations

import numpy as np
import pytest

from voroskel.skeleton.smoothing import laplacian_smooth


def grid(n: int = 20) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    V = np.c_[x.ravel(), y.ravel(), np.zeros(n * n)]
    idx = np.arange(n * n).reshape(n, n)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return V, np.r_[np.c_[a, b, c], np.c_[a, c, d]]


def test_one_uniform_step_matches_the_formula() -> None:
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1.0]])
    F = np.array([[0, 1, 2], [1, 3, 2]])
    X = laplacian_smooth(V, F, np.ones(2, bool), iterations=1, step=0.5)
    # vertex 0 has neighbours 1, 2; vertex 1 has 0, 2, 3
    np.testing.assert_allclose(X[0], 0.5 * V[0] + 0.5 * (V[1] + V[2]) / 2)
    np.testing.assert_allclose(X[1], 0.5 * V[1] + 0.5 * (V[0] + V[2] + V[3]) / 3)


@pytest.mark.parametrize("weights", ["uniform", "cotangent"])
def test_noise_on_a_plane_is_reduced(weights: str) -> None:
    V, F = grid()
    rng = np.random.default_rng(0)
    V[:, 2] = rng.normal(scale=0.1, size=len(V))
    X = laplacian_smooth(V, F, np.ones(len(F), bool), iterations=10, step=0.5, weights=weights)
    assert np.std(X[:, 2]) < 0.4 * np.std(V[:, 2])


def test_flat_plane_interior_stays_in_plane() -> None:
    V, F = grid()
    X = laplacian_smooth(V, F, np.ones(len(F), bool), iterations=5, step=1.0)
    assert np.abs(X[:, 2]).max() == 0.0


def test_invalid_vertices_stay_nan_and_do_not_pull() -> None:
    V, F = grid(6)
    V[7] = np.nan
    valid_f = ~np.isnan(V[F]).any(axis=(1, 2))
    X = laplacian_smooth(V, F, valid_f, iterations=3)
    assert np.isnan(X[7]).all()
    assert np.isfinite(np.delete(X, 7, axis=0)).all()


def test_zero_iterations_is_identity() -> None:
    V, F = grid(4)
    np.testing.assert_array_equal(laplacian_smooth(V, F, np.ones(len(F), bool), 0), V)


def test_edge_based_weights_equal_face_based() -> None:
    import openmesh as om

    V, F = grid(8)
    V[:, 2] = np.random.default_rng(1).normal(scale=0.1, size=len(V))
    valid = np.random.default_rng(2).uniform(size=len(F)) < 0.8
    m = om.TriMesh(V, F.astype(np.int32))
    a = laplacian_smooth(V, F, valid, iterations=4)
    b = laplacian_smooth(V, F, valid, iterations=4, edges=m.ev_indices(),
                         edge_faces=m.ef_indices())
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
