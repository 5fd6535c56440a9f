"""The compiled kernels give exactly what the numpy code they stand in for gives."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from voroskel._native import kernels
from voroskel.datasets import shapes
from voroskel.mesh import adjacency
from voroskel.skeleton import poles, voronoi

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


def _tetrahedra(seed: int, n: int = 400) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(n, 3))
    tet = voronoi.delaunay(P, "qhull")
    c, r, ok = voronoi.circumcenters(P, tet.tets)
    return P, tet.tets, c, r, ok


@needs_kernels
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_farthest_is_the_numpy_search(seed: int) -> None:
    P, tets, c, r, ok = _tetrahedra(seed)
    rng = np.random.default_rng(seed + 10)
    r = np.where(ok & (rng.random(len(r)) > 0.1), r, -np.inf)  # some not allowed
    n = len(P)
    np.testing.assert_array_equal(kernels.farthest(n, tets, r), poles._farthest(n, tets, r))
    d = rng.normal(size=(n, 3))
    sides = poles._sides(P, tets, c, d)
    for sign in (-1, 1):
        allowed = [np.isfinite(r) & (np.sign(s) == sign) for s in sides]
        np.testing.assert_array_equal(kernels.farthest(n, tets, r, sign, c, P, d),
                                      poles._farthest(n, tets, r, allowed))


@needs_kernels
def test_farthest_breaks_ties_to_the_lowest_tetrahedron() -> None:
    tets = np.array([[0, 1, 2, 3], [0, 1, 2, 4], [3, 1, 2, 4]], dtype=np.int32)
    r = np.array([1.0, 2.0, 2.0])
    got = kernels.farthest(6, tets, r)
    np.testing.assert_array_equal(got, poles._farthest(6, tets, r))
    np.testing.assert_array_equal(got, [1, 1, 1, 2, 1, -1])  # 5 is in no tetrahedron
    # non-finite radii are never chosen
    np.testing.assert_array_equal(kernels.farthest(6, tets, np.array([1.0, np.nan, np.inf])),
                                  [0, 0, 0, 0, -1, -1])


@needs_kernels
def test_farthest_refuses_arrays_of_the_wrong_size() -> None:
    tets = np.zeros((3, 4), dtype=np.int32)
    with pytest.raises(ValueError, match="sizes"):
        kernels.farthest(2, tets, np.ones(2))


@needs_kernels
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_local_delaunay_check_is_the_numpy_one(seed: int,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(600, 3))
    tet = voronoi.delaunay(P, "qhull")
    c, r, _ = voronoi.circumcenters(P, tet.tets)
    nb = tet.neighbors.copy()
    # make some fail: radii grown past a neighbour's opposite corner, some NaN, and
    # neighbour rows that do not name the tetrahedron back (numpy's argmax takes 0)
    r = r * np.where(rng.random(len(r)) < 0.2, 1.5, 1.0)
    r[rng.random(len(r)) < 0.05] = np.nan
    broken = rng.choice(len(nb), 40, replace=False)
    nb[broken] = np.where(nb[broken] >= 0, (nb[broken] + 1) % len(nb), -1)
    chosen = np.flatnonzero(rng.random(len(r)) < 0.6)
    got = kernels.locally_delaunay(P, tet.tets, nb, c, r, chosen)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    want = poles._locally_delaunay(P, tet.tets, nb, c, r, chosen)
    assert got.dtype == want.dtype == bool
    np.testing.assert_array_equal(got, want)
    assert 0.05 < (~want).mean() < 0.95  # both outcomes are exercised
    # exactly at the margin: a radius whose shrunk value equals a distance
    t = chosen[0]
    u = tet.neighbors[t][tet.neighbors[t] >= 0][0]
    o = tet.tets[u][np.argmax(tet.neighbors[u] == t)]
    d = float(np.sqrt(((P[o] - c[t]) ** 2).sum()))
    for rt in (d / (1.0 - 1e-6), np.nextafter(d / (1.0 - 1e-6), np.inf)):
        r2 = r.copy()
        r2[t] = rt
        monkeypatch.setattr(kernels, "AVAILABLE", True)
        a = kernels.locally_delaunay(P, tet.tets, tet.neighbors, c, r2, chosen[:1])
        monkeypatch.setattr(kernels, "AVAILABLE", False)
        b = poles._locally_delaunay(P, tet.tets, tet.neighbors, c, r2, chosen[:1])
        np.testing.assert_array_equal(a, b)


@needs_kernels
def test_the_local_delaunay_check_of_a_neighbour_that_does_not_name_it_back(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # numpy's argmax over no match gives corner 0 of the neighbour: here inside the
    # sphere of tetrahedron 0 (radius 1 about the origin), where its corner 3 is not
    P = np.array([[0.5, 0, 0], [3, 0, 0], [0, 3, 0], [0, 0, 3], [5, 5, 5]], dtype=float)
    tets = np.array([[1, 2, 3, 4], [0, 1, 2, 4]], dtype=np.int32)
    nb = np.array([[1, -1, -1, -1], [-1, -1, -1, -1]], dtype=np.int32)
    c = np.zeros((2, 3))
    r = np.array([1.0, 1.0])
    got = kernels.locally_delaunay(P, tets, nb, c, r, np.array([0]))
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    want = poles._locally_delaunay(P, tets, nb, c, r, np.array([0]))
    np.testing.assert_array_equal(want, [False])
    np.testing.assert_array_equal(got, want)


@needs_kernels
def test_the_local_delaunay_check_refuses_bad_indices() -> None:
    P, tets, c, r, _ = _tetrahedra(0)
    nb = np.full_like(tets, len(tets) + 5)
    with pytest.raises(ValueError, match="indices"):
        kernels.locally_delaunay(P, tets, nb, c, r, np.arange(3))


@needs_kernels
@pytest.mark.parametrize("seed", [0, 1])
def test_components_are_scipys(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 2000
    pairs = rng.integers(-5, n, size=(1500, 2))
    keep = (pairs >= 0).all(axis=1)
    g = sp.coo_matrix((np.ones(keep.sum()), (pairs[keep, 0], pairs[keep, 1])), shape=(n, n))
    expected = connected_components(g, directed=False)[1]
    got = kernels.pair_components(pairs, n)
    assert got.dtype == expected.dtype
    np.testing.assert_array_equal(got, expected)


@needs_kernels
def test_the_twins_of_a_clean_mesh_are_the_sorted_ones() -> None:
    V, F = shapes.torus(n_major=24, n_minor=10)
    twin = kernels.halfedge_twins(F, len(V))
    tail, head = F.ravel(), F[:, [1, 2, 0]].ravel()
    assert twin is not None and (twin >= 0).all()
    np.testing.assert_array_equal(tail[twin], head)
    np.testing.assert_array_equal(twin[twin], np.arange(len(twin)))
    with pytest.raises(ValueError, match="indices"):
        kernels.halfedge_twins(F, int(F.max()))  # an index past the last vertex


_PIPELINE = """
import hashlib, json, sys
import numpy as np
import voroskel
from voroskel._native import kernels
from voroskel.mesh import adjacency
from voroskel.datasets import shapes
out = {"compiled": kernels.AVAILABLE}
for name, mesh in (("ellipsoid", shapes.ellipsoid(seed=3)), ("block", shapes.demo_shape())):
    for method in ("paper", "robust"):
        r = voroskel.extract(mesh, voroskel.Params(method=method, backend="qhull"))
        h = hashlib.sha256()
        for k in ("v:pole_inner", "v:pole_outer", "v:normal", "e:ridge", "e:ravine"):
            h.update(np.ascontiguousarray(r.array(k)).tobytes())
        for side in (r.inner, r.outer):
            for k in ("e:cos_phi", "e:kept", "v:distance"):
                h.update(np.ascontiguousarray(side.array(k)).tobytes())
        out[name + " " + method] = h.hexdigest()
print(json.dumps(out))
"""


@needs_kernels
@pytest.mark.slow
def test_the_pipeline_gives_the_same_bits_without_the_kernels() -> None:
    def run(flag: str) -> dict[str, object]:
        env = {**__import__("os").environ, "VOROSKEL_KERNELS": flag}
        done = subprocess.run([sys.executable, "-c", _PIPELINE], capture_output=True,
                              text=True, cwd=ROOT, env=env, timeout=600, check=True)
        return json.loads(done.stdout)

    with_k, without = run("1"), run("0")
    assert with_k.pop("compiled") is True and without.pop("compiled") is False
    assert with_k == without


@needs_kernels
@pytest.mark.parametrize("step", [0.5, 1.0, 0.3])
def test_uniform_smoothing_is_the_sparse_products(step: float,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from voroskel.mesh import topology
    from voroskel.skeleton import smoothing

    V, F = shapes.torus(n_major=30, n_minor=12)
    top = topology.edge_topology(F, len(V))
    rng = np.random.default_rng(7)
    X = V + rng.normal(scale=0.05, size=V.shape)
    X[rng.random(len(V)) < 0.05] = np.nan  # undefined poles
    valid = np.isfinite(X[F]).all(axis=(1, 2)) & (rng.random(len(F)) > 0.1)

    def run() -> np.ndarray:
        return smoothing.laplacian_smooth(X, F, valid, 7, step, "uniform", top.edges,
                                          top.edge_faces)

    compiled = run()
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    np.testing.assert_array_equal(compiled, run())  # NaN where NaN, the same bits elsewhere


@needs_kernels
def test_face_normals_are_the_numpy_cross_products(monkeypatch: pytest.MonkeyPatch) -> None:
    from voroskel.mesh import orientation

    V, F = shapes.torus(n_major=20, n_minor=9, jitter=0.3)
    V = V * 1e3 + 7.0  # far from the origin: any reordered rounding would show
    compiled = orientation.face_normals(V, F)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    np.testing.assert_array_equal(compiled, orientation.face_normals(V, F))
    with pytest.raises(ValueError, match="indices"):
        kernels.face_normals(V, F + len(V))


@needs_kernels
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("with_points", [False, True])
def test_polylines_are_the_graph_search_chains(seed: int, with_points: bool,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    from voroskel.mesh import topology

    V, F = shapes.torus(n_major=40, n_minor=16)
    ev = topology.edge_topology(F, len(V)).edges
    rng = np.random.default_rng(seed)
    # random edges (junctions, ends) plus two whole rings (cycles through one vertex)
    mask = rng.random(len(ev)) < 0.3
    ring = np.isclose(np.arctan2(V[ev, 1], V[ev, 0]), 0.0).all(axis=1)
    mask |= ring
    points = V if with_points else None
    compiled = adjacency.polylines(ev, mask, len(V), points)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    searched = adjacency.polylines(ev, mask, len(V), points)
    assert len(compiled) == len(searched) > 10
    for p, q in zip(compiled, searched, strict=True):
        np.testing.assert_array_equal(p, q)


@needs_kernels
def test_vertex_normals_are_the_numpy_sums(monkeypatch: pytest.MonkeyPatch) -> None:
    from voroskel.mesh import orientation

    V, F = shapes.torus(n_major=20, n_minor=9, jitter=0.3)
    compiled = orientation.vertex_normals(V, F)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    np.testing.assert_array_equal(compiled, orientation.vertex_normals(V, F))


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


def _decimal_tokens(rng: np.random.Generator, n: int) -> list[str]:
    """Decimal numbers of every shape the parser takes: signs, leading zeros, no integer
    or no fraction part, exponents, 1-25 significant digits, tiny and huge values."""
    out = []
    for _ in range(n):
        digits = "".join(rng.choice(list("0123456789"), size=int(rng.integers(1, 26))))
        cut = int(rng.integers(0, len(digits) + 1))
        body = digits[:cut] + ("." + digits[cut:] if rng.random() < 0.8 else digits[cut:])
        if body.startswith("."):
            body = ("0" if rng.random() < 0.5 else "") + body
        if rng.random() < 0.4:
            body += rng.choice(["e", "E"]) + rng.choice(["", "+", "-"]) + str(
                int(rng.choice([rng.integers(0, 25), rng.integers(0, 330)])))
        out.append(rng.choice(["", "-", "+"]) + body)
    return out


@needs_kernels
@pytest.mark.parametrize("seed", [0, 1])
def test_text_rows_read_the_doubles_numpy_reads(seed: int) -> None:
    import io

    rng = np.random.default_rng(seed)
    tokens = _decimal_tokens(rng, 30000) + ["0", "-0.0", "9007199254740993", "1e22",
                                            "1e23", "123456789012345678901234", "4.9e-324"]
    tokens += ["1"] * (-len(tokens) % 3)
    lines = [" ".join(tokens[i:i + 3]) + ("\t extra" if i % 7 == 0 else "")
             for i in range(0, len(tokens), 3)]
    text = ("\r\n".join(lines) + "\n\n").encode()
    got = kernels.text_rows(text, 3, False)
    want = np.loadtxt(io.BytesIO(text), usecols=(0, 1, 2), ndmin=2)
    assert got is not None and got.shape == want.shape
    np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))


@needs_kernels
def test_text_rows_read_integers_and_leave_the_unusual_to_numpy() -> None:
    got = kernels.text_rows(b"3 0 1 2\n\n 3 2 1 -0\n3 +7 8 9\n", 0, True)
    assert got is not None and got.dtype == np.int64
    np.testing.assert_array_equal(got, [[3, 0, 1, 2], [3, 2, 1, 0], [3, 7, 8, 9]])
    for block, ncols, integer in [
        (b"3 0 1 2\n4 0 1 2 3\n", 0, True),  # ragged
        (b"1.5 2 3\n", 0, True),  # a float among integers
        (b"1 2\n", 3, False),  # short
        (b"1 2 nan\n", 3, False), (b"1 2 inf\n", 3, False), (b"0x1p3 2 3\n", 3, False),
        (b"1 2 3 # a comment\n", 3, False), (b"1 2 3\xc2\xa0\n", 3, False),
        (b"1 2 3e\n", 3, False), (b"1 2 .\n", 3, False), (b"\n \n", 3, False),
        (b"1234567890123456789 0 0\n", 0, True),  # past 18 digits
    ]:
        assert kernels.text_rows(block, ncols, integer) is None, block


@needs_kernels
def test_the_touching_tetrahedra_are_the_flagged_corners() -> None:
    rng = np.random.default_rng(5)
    tets = rng.integers(0, 500, (4000, 4)).astype(np.int32)
    flags = rng.random(500) < 0.01
    want = np.unique(np.flatnonzero(flags[tets.ravel()]) // 4)
    got = kernels.touching(tets, flags)
    assert len(want) > 10
    np.testing.assert_array_equal(got, want)
    assert len(kernels.touching(tets, np.zeros(500, dtype=bool))) == 0
    with pytest.raises(ValueError, match="indices"):
        kernels.touching(tets, flags[:100])  # corners past the last flag
