"""Tests of the Cocone reconstruction (voroskel.points.cocone)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull, Delaunay, cKDTree

from voroskel.datasets.point_shapes import box_points, ellipsoid_points, torus_points
from voroskel.points import orient_poles, point_poles
from voroskel.points.cocone import (
    CoconeError,
    CoconeParams,
    _segment_meets_cocone,
    cocone_surface,
    delaunay_faces,
    sharp_edge_triangles,
)

PCED = Path("/work/shared/data/points/pced-abc")


def sphere_points(n: int, seed: int) -> np.ndarray:
    """Uniform points of the unit sphere (normalised Gaussians)."""
    u = np.random.default_rng(seed).normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def edge_counts(F: np.ndarray) -> np.ndarray:
    """Triangles per undirected edge, counted independently of the code under test."""
    e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    return np.unique(e, axis=0, return_counts=True)[1]


def directed_sides_unique(F: np.ndarray) -> bool:
    """No directed side repeats: consistent orientation of an edge-manifold mesh."""
    d = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    return len(np.unique(d, axis=0)) == len(d)


def euler(F: np.ndarray) -> int:
    return len(np.unique(F)) - len(edge_counts(F)) + len(F)


def reconstruct(X: np.ndarray, **kw: object) -> tuple[object, np.ndarray, dict]:
    pp = point_poles(X)
    F, info = cocone_surface(pp.points, pp, orient_poles(pp).normals, **kw)
    return pp, F, info


def test_cocone_segment_test_is_exact() -> None:
    """The quadratic test agrees with a dense sampling of the segments and rays."""
    rng = np.random.default_rng(5)
    m = 1500
    p = rng.normal(size=(m, 3))
    line = rng.normal(size=(m, 3))
    line /= np.linalg.norm(line, axis=1, keepdims=True)
    A = p + rng.normal(size=(m, 3))
    d = rng.normal(size=(m, 3))
    ray = rng.uniform(size=m) < 0.3
    lo, hi = np.zeros(m), np.where(ray, np.inf, 1.0)
    s = np.sin(np.pi / 8)
    got = _segment_meets_cocone(p, line, A, d, lo, hi, s)
    # truth: the angle with the line at many points of each segment (rays to t = 1e4)
    t = np.r_[np.linspace(0, 1, 3001), np.geomspace(1, 1e4, 3000)]
    tt = np.where(ray[:, None], t[None], np.minimum(t[None], 1.0))
    Y = A[:, None] + tt[..., None] * d[:, None] - p[:, None]
    cosang = np.abs(np.einsum("mtj,mj->mt", Y, line)) / np.linalg.norm(Y, axis=2)
    truth = (cosang <= s).any(1)
    assert (got | ~truth).all()  # every sampled hit is found
    assert 0.2 < truth.mean() < 0.9  # a test of both outcomes
    # exact hits the sampling missed can only be grazing ones
    assert (got & ~truth).sum() <= 0.005 * m
    # a segment through the apex direction only (along the line) never meets it
    one = np.array([[0.0, 0, 1]])
    assert not _segment_meets_cocone(np.zeros((1, 3)), one, one, one, np.zeros(1),
                                     np.ones(1), s)[0]
    # a ray leaving the cone's axis at right angles does
    assert _segment_meets_cocone(np.zeros((1, 3)), one, one, np.array([[1.0, 0, 0]]),
                                 np.zeros(1), np.full(1, np.inf), s)[0]


def test_delaunay_faces_each_once() -> None:
    X = np.random.default_rng(1).uniform(size=(300, 3))
    tets = Delaunay(X).simplices
    faces, pair, opp = delaunay_faces(tets, len(X))
    truth: dict[tuple[int, ...], list[int]] = {}
    for k, t in enumerate(tets):
        for i in range(4):
            truth.setdefault(tuple(sorted(np.delete(t, i))), []).append(k)
    assert len(faces) == len(truth)
    assert all(sorted(truth[tuple(f)]) == sorted(q for q in pr if q >= 0)
               for f, pr in zip(faces, pair, strict=True))
    assert (pair[:, 1] < 0).sum() == len(ConvexHull(X).simplices)
    assert all(o in tets[pr[0]] and o not in f for f, pr, o in zip(faces, pair, opp,
                                                                 strict=True))


def test_sharp_edges() -> None:
    """An edge whose two triangles fold to 30 degrees is sharp, a flat one is not; an
    edge of one triangle is sharp only with ``boundary``."""
    a = np.deg2rad(30)
    X = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0],
                  [0.5, np.cos(a), np.sin(a)]], dtype=float)
    folded = np.array([[0, 1, 2], [0, 1, 4]])
    flat = np.array([[0, 1, 2], [1, 0, 3]])
    assert sharp_edge_triangles(X, folded, boundary=False).all()
    assert not sharp_edge_triangles(X, flat, boundary=False).any()
    assert sharp_edge_triangles(X, flat, boundary=True).all()  # their outer edges
    # three triangles around the edge with no gap above 270 degrees: not sharp
    three = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    assert not sharp_edge_triangles(X, three, boundary=False).any()


def test_sphere_closed_manifold_with_every_point() -> None:
    X = sphere_points(3000, seed=0)
    pp, F, info = reconstruct(X)
    counts = edge_counts(F)
    assert (counts == 2).all()
    assert directed_sides_unique(F)
    assert euler(F) == 2 and info["euler"] == 2
    assert len(np.unique(F)) == len(X) and info["points_without_triangle"] == 0
    assert info["boundary_edges"] == 0 and info["components"] == 1
    V = pp.points
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    assert (np.einsum("ij,ij->i", fn, V[F].mean(1)) > 0).all()  # outward
    assert len(F) == 2 * len(X) - 4


def test_torus_genus_one() -> None:
    shape = torus_points(3000, seed=1)
    _, F, info = reconstruct(shape.points)
    assert (edge_counts(F) == 2).all()
    assert euler(F) == 0 and info["euler"] == 0
    assert info["points_without_triangle"] == 0


def test_ellipsoid_local_and_aligned() -> None:
    """Blue-noise sampling: every edge under 3 spacings (measured 2.24; a uniform random
    sample has Delaunay edges of 3.8 spacings in the empty discs of its flat caps);
    triangle normals agree with the exact ones; centroids near the surface."""
    shape = ellipsoid_points(3000, seed=2, blue_noise=True)
    pp, F, _ = reconstruct(shape.points)
    V = pp.points
    nn = np.median(cKDTree(V).query(V, k=2)[0][:, 1])
    assert 0.5 * shape.spacing < nn < shape.spacing  # the spacing is the sample's
    e = np.linalg.norm(V[F[:, [1, 2, 0]]] - V[F], axis=2)
    assert e.max() < 3 * shape.spacing
    # a triangle across the inside would put its centroid far from the surface
    assert np.abs(shape.residual(V[F].mean(1))).max() < 0.03  # measured 0.014 (centre: 1)
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    c = V[F].mean(1) / np.array([3.0, 2.0, 1.0]) ** 2  # the exact gradient at the centroid
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    assert (np.einsum("ij,ij->i", fn, c) > 0.9).mean() >= 0.99  # measured: all, min 0.98
    assert (edge_counts(F) == 2).all() and euler(F) == 2


def test_default_normals_and_input_checks() -> None:
    X = sphere_points(500, seed=3)
    pp = point_poles(X)
    F, _ = cocone_surface(pp.points, pp)  # orients by orient_poles itself
    assert euler(F) == 2 and (edge_counts(F) == 2).all()
    with pytest.raises(CoconeError, match="poles"):
        cocone_surface(pp.points[:-1], pp)
    with pytest.raises(CoconeError, match="normals"):
        cocone_surface(pp.points, pp, np.zeros((3, 3)))


def test_box_measured() -> None:
    """Sharp creases: holes where the crease is undersampled (measured, bounded)."""
    shape = box_points(3000, seed=3)
    pp, F, info = reconstruct(shape.points)
    assert directed_sides_unique(F) and (edge_counts(F) <= 2).all()
    # the holes are at the creases: every boundary edge within 3 spacings of one
    # (measured: 86 % within 1, all within 2.3), none on the flat faces
    e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    edges, counts = np.unique(e, axis=0, return_counts=True)
    near = shape.feature_distance[pp.index] / shape.spacing
    assert (near[edges[counts == 1]].min(1) < 3).all()
    print("box", {k: v for k, v in info.items() if k != "seconds"})
    # measured: 5851 triangles, 207 boundary edges, 3 points left out
    assert info["points_without_triangle"] <= 15
    assert info["boundary_edges"] <= 400
    # the paper's rule for every round erodes the holes until nothing is left
    pp = point_poles(shape.points)
    with pytest.raises(CoconeError, match="survived"):
        cocone_surface(pp.points, pp, params=CoconeParams(boundary_rounds=10_000))


@pytest.mark.skipif(not PCED.is_dir(), reason="the PCED benchmark is not installed")
@pytest.mark.parametrize("kind, max_left, max_boundary", [("clean", 40, 2500),
                                                           ("noise4", 2000, 16000)])
def test_pced_dev_model(kind: str, max_left: int, max_boundary: int) -> None:
    """A development model of the ABC benchmark (measured, bounded)."""
    X = np.load(PCED / f"0133_{kind}.npz")["points"]
    t0 = time.perf_counter()
    _, F, info = reconstruct(X)
    seconds = time.perf_counter() - t0
    print(f"0133_{kind}", f"{seconds:.2f} s", {k: v for k, v in info.items() if k != "seconds"})
    assert directed_sides_unique(F) and (edge_counts(F) <= 2).all()
    # measured: clean 8 of 18,437 points left out, 1,483 boundary edges; noise4 1,089, 12,666
    assert info["points_without_triangle"] <= max_left
    assert info["boundary_edges"] <= max_boundary
