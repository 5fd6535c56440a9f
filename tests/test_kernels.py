"""The C kernels of 0.1 give exactly what the numpy code they stand in for gives
(the Cython kernels: tests/test_native.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from voroskel._native import kernels
from voroskel.datasets import shapes

ROOT = Path(__file__).resolve().parent.parent
needs_kernels = pytest.mark.skipif(kernels._kernels is None,
                                   reason="voroskel._kernels is not built")


@pytest.mark.skipif(not any(shutil.which(c) for c in ("cc", "gcc", "clang")),
                    reason="no C compiler here: the numpy path is the install")
def test_the_kernels_are_built_where_a_compiler_is() -> None:
    # CI installs with gcc present: a silently failed optional build would show here,
    # as would a plain install (the tests import the checkout: install it with -e)
    assert kernels._kernels is not None, (
        "voroskel._kernels is not importable from this checkout: `pip install -e .` "
        "builds it in place")
    assert kernels.AVAILABLE


def _crest_fitter(V: np.ndarray, F: np.ndarray, flip_every: int = 0) -> object:
    """The crest fitter of a mesh; with ``flip_every``, that many vertices apart have
    their normal turned over (a flipped noisy normal: the fit must follow its ball)."""
    from voroskel.mesh import topology
    from voroskel.mesh.orientation import vertex_normals
    from voroskel.robust import crests, noise

    edges = topology.edge_topology(F, len(V)).edges
    est = noise.estimate_noise(V, F, edges)
    h = crests._corrected_h(V, edges, est)
    rho = crests.fit_radius(est.sigma, h)
    N = vertex_normals(V, F)
    if flip_every:
        N[::flip_every] *= -1.0
    return crests._Fitter(V, N, rho, crests.KFIELD_RATIO * rho,
                          float(np.hypot(est.sigma, crests.ROBUST_FLOOR * h)))


def _flipped_balls(fitter: object) -> int:
    """How many centres take the majority's orientation over their own normal's."""
    from voroskel.robust import crests

    rows = np.arange(fitter.n)
    j, valid = fitter.neighbours(rows)
    D = np.take(fitter.P, j, axis=1) - fitter.P[:, None, :]
    w0 = np.maximum(1.0 - np.einsum("akc,akc->kc", D, D), 0.0) ** 2 * valid
    nrm = crests._pca(w0, D, fitter.N)
    agree = np.einsum("akc,ac->kc", np.take(fitter.N, j, axis=1), nrm) > 0
    return int((2.0 * (w0 * agree).sum(axis=0) < w0.sum(axis=0)).sum())


def _noisy(V: np.ndarray, F: np.ndarray, level: float, seed: int) -> tuple[np.ndarray, ...]:
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    return V + np.random.default_rng(seed).normal(0.0, level * diag, V.shape), F


@needs_kernels
@pytest.mark.parametrize("shape", ["torus", "block", "ellipsoid", "flipped"])
def test_the_crest_fits_are_the_numpy_fits(shape: str, monkeypatch: pytest.MonkeyPatch
                                           ) -> None:
    # noise makes the Tukey weights drop pairs and neighbours' normals disagree; the
    # block's creases leave balls across two sheets; turned-over normals make centres
    # take their ball's orientation: every branch of the fit
    flip_every = 0
    if shape in ("torus", "flipped"):
        V, F = _noisy(*shapes.torus(n_major=90, n_minor=36), 0.002, 0)
    elif shape == "block":
        V, F, _ = shapes.stepped_block(h=0.08)
        V, F = _noisy(V, F, 0.001, 1)
    else:
        V, F = shapes.ellipsoid(seed=3)
    if shape == "flipped":
        flip_every = 9
        assert _flipped_balls(_crest_fitter(V, F, flip_every)) > 100
    compiled = _crest_fitter(V, F, flip_every).run()
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    reference = _crest_fitter(V, F, flip_every).run()
    for name in ("k1", "k2", "d1", "d2", "e1", "e2", "k1ss", "k2ss"):
        got, want = getattr(compiled, name), getattr(reference, name)
        assert np.isfinite(want).all(), name
        np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64), err_msg=name)


@needs_kernels
def test_the_crest_fits_refuse_wrong_arrays() -> None:
    fitter = _crest_fitter(*shapes.ellipsoid(level=3))
    fit = {name: getattr(fitter, name) for name in ("P", "N", "k1", "k2", "d1", "d2", "foot",
                                                    "k32", "e1", "e2", "k1ss", "k2ss")}
    fit.update(indptr=fitter.indptr.astype(np.int64), indices=fitter.indices.astype(np.int32),
               keep=np.zeros(len(fitter.indices), dtype=np.uint8), cut=1.0, wd_scale=0.4,
               rho=1.0, rho2=1.0)
    rows = np.arange(fitter.n)
    with pytest.raises(ValueError, match="foot"):
        kernels.crest_fit(0, {**fit, "foot": fitter.foot.astype(np.float64)}, rows)
    with pytest.raises(ValueError, match="rows"):
        kernels.crest_fit(0, fit, np.array([fitter.n]))  # a centre past the last vertex
    bad = fit["indices"].copy()
    bad[0] = -1
    with pytest.raises(ValueError, match="balls"):
        kernels.crest_fit(0, {**fit, "indices": bad}, rows)


@needs_kernels
def test_the_ball_rows_are_scipys_bucket_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    from scipy.spatial import cKDTree

    from voroskel.robust import crests

    X = np.random.default_rng(4).uniform(0.0, 10.0, (3000, 3))
    X[7] = X[8]  # a repeated point: its pair at distance 0
    tree = cKDTree(X)
    compiled = crests._ball(tree, len(X), 0.9)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    reference = crests._ball(tree, len(X), 0.9)
    for got, want in zip(compiled, reference, strict=True):
        np.testing.assert_array_equal(got, want)
    assert compiled[0][-1] > 2 * len(X)  # the balls hold neighbours, not only themselves
    with pytest.raises(ValueError, match="indices"):
        kernels.ball_rows(np.array([[0, len(X)]]), len(X))


@needs_kernels
@pytest.mark.parametrize("k", [1, 6, 10])
def test_the_pair_sums_are_scipys_sparse_products(k: int,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from scipy.spatial import cKDTree

    from voroskel.robust import creases

    rng = np.random.default_rng(k)
    X = rng.uniform(0.0, 10.0, (4000, 3))
    X[7] = X[8]  # a repeated point: its pair at distance 0
    # values whose sums depend on the order they are added in, and signed zeros
    Q = rng.standard_normal((len(X), k)) * 10.0 ** rng.integers(-12, 12, (len(X), 1))
    Q[::13] = -0.0
    tree = cKDTree(X)
    compiled = creases.ball_sums(tree, 1.1, Q)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    reference = creases.ball_sums(tree, 1.1, Q)
    np.testing.assert_array_equal(compiled.view(np.int64), reference.view(np.int64))
    assert np.abs(compiled - Q).max() > 0  # the balls hold neighbours, not only themselves
    with pytest.raises(ValueError, match="indices"):
        kernels.pair_sums(np.array([[0, len(X)]]), Q)
    with pytest.raises(ValueError, match=r"\(n, k\)"):
        kernels.pair_sums(np.zeros((1, 2), dtype=np.int64), np.zeros(5))


@needs_kernels
def test_the_face_edge_rows_are_the_stable_sort(monkeypatch: pytest.MonkeyPatch) -> None:
    from voroskel.datasets import shapes
    from voroskel.mesh.topology import edge_topology
    from voroskel.robust import crests

    V, F = shapes.torus(1.0, 0.4, 24, 12)
    F = F[F[:, 0] != 0]  # a hole: boundary edges have one face (-1 on the other side)
    t = edge_topology(F, len(V))
    assert (t.edge_faces < 0).any()
    compiled = crests._Mesh(V, F, t.edges, t.edge_faces, None).face_edges
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    reference = crests._Mesh(V, F, t.edges, t.edge_faces, None).face_edges
    np.testing.assert_array_equal(compiled, reference)
    assert (np.diff(compiled, axis=1) > 0).all()
    lame = t.edge_faces.copy()
    lame[lame == 5] = -1  # face 5 loses its sides: no rows, the caller decides
    assert kernels.face_edge_rows(lame, len(F)) is None


@pytest.mark.parametrize("compiled", [False, True])
def test_pairs_within_a_radius_are_that_radius_query(compiled: bool,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """Filtered from a larger radius' pairs: the smaller query's pairs in its order,
    also at radii that are exactly the distance of some pair (ties)."""
    from scipy.spatial import cKDTree

    from voroskel.robust import creases

    if compiled and not kernels.AVAILABLE:
        pytest.skip("voroskel._kernels is not built")
    monkeypatch.setattr(kernels, "AVAILABLE", compiled)
    rng = np.random.default_rng(7)
    X = rng.uniform(0.0, 20.0, (6000, 3))
    X[1] = X[0] + [2.0, 0.0, 0.0]  # a pair at exactly the radius 2
    tree = cKDTree(X, balanced_tree=False, compact_nodes=False)
    dist, _ = tree.query(X[2:12], k=21)
    radii = [2.0, *dist[:, 20]]  # each the distance of a pair
    ties = 0
    for r in radii:
        r = float(r)
        for radius in (r, np.nextafter(r, 0.0), np.nextafter(r, 9.0)):
            big = tree.query_pairs(1.5 * radius, output_type="ndarray")
            got = creases.pairs_within(X, big, radius)
            want = tree.query_pairs(radius, output_type="ndarray")
            np.testing.assert_array_equal(got, want)
            d = X[got[:, 0]] - X[got[:, 1]]
            ties += int(np.sum((d[:, 0] ** 2 + d[:, 1] ** 2) + d[:, 2] ** 2 == radius**2))
    assert ties > 0  # some pairs sat exactly on the radius


@needs_kernels
@pytest.mark.parametrize("weighted", [False, True])
def test_the_quadric_sums_are_the_numpy_bincounts(weighted: bool,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from voroskel.robust import noise

    rng = np.random.default_rng(6)
    k, p = 200, 30000
    row = np.sort(rng.integers(0, k - 1, p))  # the last centre has no point
    t, s, z = (rng.uniform(-1.0, 1.0, p) * 10.0 ** rng.integers(-6, 2, p) for _ in range(3))
    w = rng.uniform(0.1, 2.0, p) if weighted else np.ones(p)
    got = kernels.quadric_sums(row, t, s, z, w, k)
    want = noise._quadric_sums(row, t, s, z, w, k)
    for a, b in zip(got, want, strict=True):
        assert a.shape == b.shape
        np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64))
    fits = noise.quadric_residuals(row, t, s, z, k, w if weighted else None)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    reference = noise.quadric_residuals(row, t, s, z, k, w if weighted else None)
    for a, b in zip(fits, reference, strict=True):
        np.testing.assert_array_equal(a, b)
    assert reference[1][-1] == 0 and (reference[0][:-1] > 0).all()
    with pytest.raises(ValueError, match="centre indices"):
        kernels.quadric_sums(np.full(p, k), t, s, z, w, k)


@needs_kernels
def test_the_wedge_sums_are_the_numpy_bincounts() -> None:
    from voroskel.robust import creases

    rng = np.random.default_rng(5)
    k, p = 300, 40000
    row = np.sort(rng.integers(0, k - 1, p))  # the last centre has no point
    t, s, z = (rng.uniform(-3.0, 3.0, p) * 10.0 ** rng.integers(-6, 2, p) for _ in range(3))
    t[:50] = np.linspace(-2.5, 2.5, 50)  # on the cell borders, and outside the scan
    w = rng.uniform(0.1, 2.0, p)
    offsets = np.linspace(-creases.OFFSET_RANGE, creases.OFFSET_RANGE,
                          round(2 * creases.OFFSET_RANGE / creases.OFFSET_STEP) + 1)
    want = creases._wedge_sums(row, t, s, z, w, k, offsets)
    got = creases._WedgeSums(**kernels.wedge_sums(row, t, s, z, w, k, len(offsets),
                                                 offsets[0], creases.OFFSET_STEP))
    for name in ("G", "bx", "w", "wzz", "g_q", "wzt2", "wt4", "wt2", "wt", "count", "cells"):
        a, b = getattr(got, name), getattr(want, name)
        assert a.shape == b.shape, name
        np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64), err_msg=name)
    assert want.count[-1] == 0  # the last cell's running sum of w is all of w:
    np.testing.assert_allclose(want.cells[0, :, -1, 0], want.w, rtol=1e-12)
    with pytest.raises(ValueError, match="centre indices"):
        kernels.wedge_sums(np.full(p, k), t, s, z, w, k, len(offsets), offsets[0], 0.125)

