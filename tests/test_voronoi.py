"""Delaunay backends, circumcenters and hull normals."""

from __future__ import annotations

import numpy as np
import pytest

from voroskel.backends import available_backends
from voroskel.datasets.shapes import icosphere
from voroskel.errors import DegenerateInputError
from voroskel.skeleton import voronoi


def test_circumcenter_of_corner_simplex() -> None:
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2]], dtype=float)
    c, r, ok = voronoi.circumcenters(pts, np.array([[0, 1, 2, 3]]))
    np.testing.assert_allclose(c[0], [1, 1, 1], atol=1e-12)
    assert r[0] == pytest.approx(np.sqrt(3))
    assert ok[0]


def test_circumcenter_far_from_origin_keeps_precision() -> None:
    base = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    shift = np.array([1e7, -3e7, 2e7])
    c, r, _ = voronoi.circumcenters(base + shift, np.array([[0, 1, 2, 3]]))
    np.testing.assert_allclose(c[0] - shift, [0.5, 0.5, 0.5], atol=1e-7)
    assert r[0] == pytest.approx(np.sqrt(3) / 2, rel=1e-9)


def test_flat_tetrahedron_has_no_circumcenter() -> None:
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    c, r, ok = voronoi.circumcenters(pts, np.array([[0, 1, 2, 3]]))
    assert not ok[0]
    assert np.isnan(c[0]).all() and np.isnan(r[0])


def test_circumcenters_equidistant_from_all_corners() -> None:
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(300, 3))
    tet = voronoi.delaunay(pts)
    c, r, ok = voronoi.circumcenters(pts, tet.tets, chunk=97)  # several chunks
    assert ok.all()
    d = np.linalg.norm(pts[tet.tets] - c[:, None, :], axis=2)
    np.testing.assert_allclose(d, np.repeat(r[:, None], 4, axis=1), rtol=1e-8)


def test_delaunay_is_empty_sphere() -> None:
    rng = np.random.default_rng(1)
    pts = rng.uniform(size=(200, 3))
    tet = voronoi.delaunay(pts)
    c, r, _ = voronoi.circumcenters(pts, tet.tets)
    d = np.linalg.norm(pts[None, :, :] - c[:, None, :], axis=2)
    assert (d >= r[:, None] * (1 - 1e-9)).all()
    # the tetrahedra fill the convex hull: volumes add up to the hull's
    from scipy.spatial import ConvexHull

    a = pts[tet.tets]
    vol = np.abs(np.einsum("ij,ij->i", a[:, 1] - a[:, 0],
                           np.cross(a[:, 2] - a[:, 0], a[:, 3] - a[:, 0]))).sum() / 6
    assert vol == pytest.approx(ConvexHull(pts).volume, rel=1e-9)


@pytest.mark.parametrize("pts, word", [
    (np.c_[np.random.default_rng(2).uniform(size=(50, 2)), np.zeros(50)], "coplanar"),
    (np.outer(np.linspace(0, 1, 20), [1.0, 2.0, 3.0]), "collinear"),
    (np.eye(3)[:4 - 1], "too few"),
])
def test_degenerate_point_sets_are_refused(pts: np.ndarray, word: str) -> None:
    with pytest.raises(DegenerateInputError, match=word):
        voronoi.delaunay(pts)


def test_unknown_backend() -> None:
    with pytest.raises(ValueError, match="unknown Delaunay backend"):
        voronoi.delaunay(np.random.default_rng(0).normal(size=(10, 3)), "nope")


def test_duplicate_points_are_reported_missing() -> None:
    V, _ = icosphere(1)
    pts = np.vstack([V, V[:3]])
    tet = voronoi.delaunay(pts)
    assert len(tet.missing) == 3


@pytest.mark.parametrize("backend", available_backends())
def test_duplicates_leave_the_other_points_numbers_and_tetrahedra(backend: str) -> None:
    rng = np.random.default_rng(5)
    pts = rng.uniform(size=(300, 3))
    copies = np.r_[0, 17, 120, 299]
    mixed = np.vstack([pts[:150], pts[copies], pts[150:]])  # copies inside the list
    base = voronoi.delaunay(pts, backend)
    tet = voronoi.delaunay(mixed, backend)
    assert tet.n_points == len(mixed) and len(tet.missing) == len(copies)
    # one copy of each point is used, either one: compare by coordinates
    used = np.setdiff1d(np.arange(len(mixed)), tet.missing)
    assert np.array_equal(np.unique(mixed[used], axis=0), np.unique(pts, axis=0))
    assert tet.tets.max() < len(mixed)

    def corners(t: np.ndarray, P: np.ndarray) -> set[bytes]:
        return {np.sort(P[row], axis=0).tobytes() for row in t}

    assert corners(tet.tets, mixed) == corners(base.tets, pts)


def test_hull_normals_of_a_cube_with_inner_points() -> None:
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    inner = np.random.default_rng(3).uniform(0.2, 0.8, size=(30, 3))
    pts = np.vstack([corners, inner])
    tet = voronoi.delaunay(pts)
    n, on_hull = voronoi.hull_vertex_normals(pts, tet.hull_facets)
    assert on_hull[:8].all() and not on_hull[8:].any()
    # every corner normal points away from the centre, along the corner's diagonal
    outward = corners - 0.5
    cos = np.einsum("ij,ij->i", n[:8], outward / np.linalg.norm(outward, axis=1)[:, None])
    assert (cos > 0.5).all()
    np.testing.assert_allclose(np.linalg.norm(n[:8], axis=1), 1.0)
    assert (n[8:] == 0).all()


def test_hull_normals_do_not_depend_on_how_the_backend_lists_the_hull() -> None:
    pts = np.random.default_rng(4).normal(size=(400, 3))
    hull = voronoi.delaunay(pts, "qhull").hull_facets
    n, on_hull = voronoi.hull_vertex_normals(pts, hull)
    rng = np.random.default_rng(5)
    shuffled = np.roll(hull[rng.permutation(len(hull))], 1, axis=1)[:, ::-1]
    n2, on_hull2 = voronoi.hull_vertex_normals(pts, shuffled)
    np.testing.assert_array_equal(n, n2)  # bit for bit: the poles of hull vertices use it
    np.testing.assert_array_equal(on_hull, on_hull2)


def test_symmetric_input_degenerate_tetrahedra_are_flagged_not_nan_poles() -> None:
    V, _ = icosphere(3)
    tet = voronoi.delaunay(V)
    c, _r, ok = voronoi.circumcenters(V, tet.tets)
    assert np.isfinite(c[ok]).all()
    # all points are on the unit sphere: every good circumcenter is near the centre
    # or the sphere's own, so none is huge
    assert (np.linalg.norm(c[ok], axis=1) < 10).all()
