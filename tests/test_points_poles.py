"""Voronoi poles of point clouds and their outward orientation without given normals
(voroskel.points.poles, voroskel.points.orient), on analytic samplings whose outward
normals and medial axes are known exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull, Voronoi

from voroskel import backends
from voroskel.datasets.shapes import ellipsoid_medial_distance
from voroskel.errors import InputError
from voroskel.mesh.read import read_ply_elements
from voroskel.points import (
    PointCloudError,
    PointParams,
    orient_poles,
    orientation_signs,
    point_poles,
    write_pole_cloud,
    write_pole_clouds,
)
from voroskel.points.orient import _agreement

BACKENDS = backends.available_backends()


# --- analytic samplings (uniform by area, fixed seeds) ----------------------------------


def sphere(n: int, radius: float = 1.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Points and exact outward normals of a sphere about the origin."""
    q = np.random.default_rng(seed).normal(size=(n, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    return radius * q, q


def torus(n: int, R: float = 2.0, r: float = 0.7, seed: int = 0
          ) -> tuple[np.ndarray, np.ndarray]:
    """Torus about the z axis; the area element is proportional to R + r cos v, so v is
    drawn by rejection."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(0, 2 * np.pi, 3 * n)
    v = rng.uniform(0, 2 * np.pi, 3 * n)
    keep = rng.uniform(0, R + r, 3 * n) < R + r * np.cos(v)
    u, v = u[keep][:n], v[keep][:n]
    assert len(u) == n
    N = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], axis=1)
    core = np.stack([R * np.cos(u), R * np.sin(u), np.zeros(n)], axis=1)
    return core + r * N, N


def tube_distance(X: np.ndarray, R: float) -> np.ndarray:
    """Distance to the torus's core circle (radius R in the plane z = 0)."""
    return np.hypot(np.hypot(X[:, 0], X[:, 1]) - R, X[:, 2])


def ellipsoid(n: int, a: float = 3.0, b: float = 2.0, c: float = 1.0, seed: int = 0
              ) -> tuple[np.ndarray, np.ndarray]:
    """Ellipsoid: the unit sphere scaled, kept with probability of the area scale
    ``|(bc u1, ac u2, ab u3)|`` (at most ab)."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(4 * n, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    scale = np.linalg.norm(q * [b * c, a * c, a * b], axis=1)
    q = q[rng.uniform(0, a * b, len(q)) < scale][:n]
    assert len(q) == n
    P = q * [a, b, c]
    N = P / [a * a, b * b, c * c]
    return P, N / np.linalg.norm(N, axis=1)[:, None]


def l_prism(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """An L-shaped prism (the unit squares at (0,0), (1,0), (0,1), height 1): two of its
    faces are concave, off the hull, reached only across right-angled creases."""
    rng = np.random.default_rng(seed)
    sides = [((0, 0), (2, 0), (0, -1)), ((2, 0), (2, 1), (1, 0)), ((2, 1), (1, 1), (0, 1)),
             ((1, 1), (1, 2), (1, 0)), ((1, 2), (0, 2), (0, 1)), ((0, 2), (0, 0), (-1, 0))]
    areas = np.array([2, 1, 1, 1, 1, 2, 3, 3], dtype=float)
    face = rng.choice(8, n, p=areas / areas.sum())
    P, N = np.zeros((n, 3)), np.zeros((n, 3))
    for f, (a, b, normal) in enumerate(sides):
        m = face == f
        t = rng.uniform(size=m.sum())[:, None]
        P[m, :2] = np.array(a) + t * (np.array(b) - np.array(a))
        P[m, 2] = rng.uniform(size=m.sum())
        N[m, :2] = normal
    for f, z in ((6, 0.0), (7, 1.0)):
        m = np.flatnonzero(face == f)
        q = rng.uniform(0, 2, (4 * len(m), 2))
        P[m, :2] = q[~((q[:, 0] > 1) & (q[:, 1] > 1))][: len(m)]
        P[m, 2] = z
        N[m, 2] = 1.0 if z else -1.0
    return P, N


def _dots(normals: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", normals, truth)


# --- poles -------------------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_p_plus_is_the_farthest_voronoi_vertex(backend: str) -> None:
    # truth: scipy's Voronoi diagram, cell by cell (a different route through Qhull)
    rng = np.random.default_rng(3)
    P = rng.uniform(-1, 1, (300, 3))
    pp = point_poles(P, backend)
    vor = Voronoi(P)
    hull = np.zeros(len(P), dtype=bool)
    hull[ConvexHull(P).vertices] = True
    np.testing.assert_array_equal(pp.on_hull, hull)
    np.testing.assert_array_equal(pp.index, np.arange(len(P)))
    checked = 0
    for i, reg in enumerate(vor.point_region):
        cell = vor.regions[reg]
        if hull[i]:
            assert -1 in cell
            assert np.isnan(pp.plus[i]).all() and pp.radius_plus[i] == np.inf
            continue
        d = np.linalg.norm(vor.vertices[cell] - P[i], axis=1)
        assert pp.radius_plus[i] == pytest.approx(d.max(), rel=1e-9)
        # p-: the farthest cell vertex on the other side of the plane normal to p+ - x
        side = (vor.vertices[cell] - P[i]) @ (pp.plus[i] - P[i]) < 0
        assert pp.radius_minus[i] == pytest.approx(d[side].max(), rel=1e-9)
        checked += 1
    assert checked > 100
    inside = ~pp.on_hull
    assert pp.plus_valid[inside].all() and not pp.plus_valid[pp.on_hull].any()
    # the pole vector's direction is a unit vector along p+ - x
    np.testing.assert_allclose(np.linalg.norm(pp.direction, axis=1), 1.0, rtol=1e-12)
    u = (pp.plus - P)[inside] / pp.radius_plus[inside, None]
    np.testing.assert_allclose(pp.direction[inside], u, atol=1e-12)
    ok = pp.minus_valid
    assert (_dots(pp.minus[ok] - P[ok], pp.direction[ok]) < 0).all()
    np.testing.assert_allclose(pp.radius_minus[ok], np.linalg.norm(pp.minus[ok] - P[ok], axis=1))


def test_duplicates_are_merged_and_mapped_back() -> None:
    P, _ = sphere(500, seed=4)
    dup = np.vstack([P, P[:7], P[:3]])
    pp = point_poles(dup)
    assert pp.stats["merged_duplicates"] == 10 and pp.stats["points"] == 500
    np.testing.assert_array_equal(pp.index, np.arange(500))
    ref = point_poles(P)
    np.testing.assert_array_equal(pp.minus, ref.minus)


def test_a_flat_cloud_is_refused_before_the_delaunay() -> None:
    P = np.random.default_rng(0).uniform(size=(50, 3))
    P[:, 2] = 0.5
    with pytest.raises(PointCloudError, match="all 50 points are coplanar"):
        point_poles(P)


# --- orientation and inner/outer poles ----------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_sphere_normals_outward_inner_poles_at_the_centre(backend: str) -> None:
    P, N = sphere(2000, radius=2.0)
    op = orient_poles(point_poles(P, backend))
    d = _dots(op.normals, N[op.index])
    assert (d > 0).all(), f"{(d <= 0).sum()} normals point inward"
    assert np.median(d) > 0.999
    p = op.poles
    assert p.inner_valid.all()
    # every point is on the hull of a sphere sample: its outer pole is at infinity
    assert p.on_hull.all() and not p.outer_valid.any()
    # the sphere's medial axis is its centre; the inner radius is the sphere's radius
    # (the sample is cospherical: every Voronoi vertex inside is the centre, measured 5e-12)
    assert np.linalg.norm(p.inner, axis=1).max() < 1e-6
    np.testing.assert_allclose(p.radius_inner, 2.0, atol=1e-6)


@pytest.mark.parametrize(("r", "flips"), [(0.7, False), (1.3, True)])
def test_torus_normals_outward_inner_poles_in_the_tube(r: float, flips: bool) -> None:
    # on the thick torus the hole is narrower than the tube: there p+ lies inside the
    # tube, so the orientation must flip those pole vectors
    R = 2.0
    P, N = torus(4000, R=R, r=r, seed=1)
    op = orient_poles(point_poles(P))
    d = _dots(op.normals, N[op.index])
    assert (d > 0).all(), f"{(d <= 0).sum()} normals point inward"
    assert (op.stats["flipped"] > 100) == flips
    assert op.stats["components"] == 1
    p = op.poles
    assert p.inner_valid.all()
    assert tube_distance(p.inner, R).max() < r
    # near the core circle (measured: median 6e-5 r, largest 1.4e-3 r)
    assert np.median(tube_distance(p.inner, R)) < 1e-3 * r
    # inner and outer poles lie on opposite sides of the tangent plane
    assert (_dots(p.inner - P[op.index], N[op.index]) < 0).all()
    out = p.outer_valid
    assert out.sum() == (~p.on_hull).sum()  # the outer pole of a hull point is at infinity
    assert (tube_distance(p.outer[out], R) > r).all()
    np.testing.assert_allclose(p.radius_inner, np.linalg.norm(p.inner - P, axis=1))


def test_ellipsoid_inner_poles_on_the_exact_medial_axis() -> None:
    a, b, c = 3.0, 2.0, 1.0
    P, N = ellipsoid(8000, a, b, c, seed=2)
    op = orient_poles(point_poles(P))
    assert (_dots(op.normals, N[op.index]) > 0).all()
    p = op.poles
    assert p.inner_valid.all()
    err = ellipsoid_medial_distance(p.inner, a, b, c)
    diag = float(np.linalg.norm(P.max(axis=0) - P.min(axis=0)))
    # measured: median 8.8e-5, 90 % 2.5e-4 of the diagonal (falling as 1/n: the square
    # of the spacing)
    assert np.median(err) < 1e-3 * diag
    assert np.percentile(err, 90) < 5e-4 * diag
    # the medial radius is the distance to the surface from the pole: about the
    # distance of the pole to the sample point (the point is on the pole's sphere)
    assert np.median(np.abs(p.radius_inner - np.linalg.norm(p.inner - P, axis=1))) < 1e-12


def test_a_creased_non_convex_solid_is_oriented_across_its_creases() -> None:
    P, N = l_prism(5000)
    op = orient_poles(point_poles(P))
    d = _dots(op.normals, N[op.index])
    assert (d > 0).all(), f"{(d <= 0).sum()} normals point inward"
    assert op.stats["flipped"] > 100  # the concave faces' p+ lie inside the solid
    assert np.median(d) > 0.999
    X = op.poles.inner
    inside = ((0 < X[:, 0]) & (X[:, 0] < 2) & (0 < X[:, 1]) & (X[:, 1] < 2)
              & ~((X[:, 0] > 1) & (X[:, 1] > 1)) & (0 < X[:, 2]) & (X[:, 2] < 1))
    # poles are not guaranteed at sharp features: a few by the concave crease leave the
    # solid (143 measured)
    assert inside.mean() > 0.95


def test_the_edge_rule_reads_a_right_angled_crease() -> None:
    # a point on the top face (outward +z) and one on the side face (outward +x) of a
    # box, across their common edge: the plain dot is 0, the projected one 1/2
    pts = np.array([[-0.1, 0.0, 0.0], [0.0, 0.0, -0.1]])
    n = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    i, j = np.array([0]), np.array([1])
    assert _agreement(pts, n, i, j, "hoppe") == pytest.approx(0.0)
    assert _agreement(pts, n, i, j, "edge") == pytest.approx(0.5)
    flipped = n * [[1.0], [-1.0]]
    assert _agreement(pts, flipped, i, j, "edge") == pytest.approx(-0.5)
    # a concave crease (the outward normals face each other) is consistent too
    assert _agreement(pts, -n, i, j, "edge") == pytest.approx(0.5)
    # the facing sheets of a thin plate: the plain dot trusts the wrong sign, fully
    plate = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -0.05]])
    nz = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    assert _agreement(plate, nz, i, j, "hoppe") == pytest.approx(-1.0)
    assert _agreement(plate, nz, i, j, "edge") == pytest.approx(0.0)
    with pytest.raises(InputError, match="orientation rule must be one of edge, hoppe"):
        _agreement(pts, n, i, j, "nope")


def test_the_signs_come_from_the_hull_through_the_tree() -> None:
    # exact torus normals with random signs, right only on the hull: the tree restores all
    R, r = 2.0, 1.3
    P, N = torus(3000, R=R, r=r, seed=5)
    hull = np.zeros(len(P), dtype=bool)
    hull[ConvexHull(P).vertices] = True
    flip = np.where(np.random.default_rng(6).uniform(size=len(P)) < 0.5, -1.0, 1.0)
    flip[hull] = 1.0
    s, stats = orientation_signs(P, N * flip[:, None], hull, neighbors=10)
    np.testing.assert_array_equal(s, flip)
    assert stats == {"components": 1, "seeds": int(hull.sum())}


def test_a_component_without_hull_points_is_seeded_at_its_largest_x() -> None:
    # a small sphere far inside a large one: its own outward normals
    P1, N1 = sphere(2000, radius=3.0, seed=7)
    P2, N2 = sphere(500, radius=0.5, seed=8)
    P, N = np.vstack([P1, P2]), np.vstack([N1, N2])
    flip = np.where(np.random.default_rng(9).uniform(size=len(P)) < 0.5, -1.0, 1.0)
    hull = np.r_[np.ones(2000, bool), np.zeros(500, bool)]
    flip[hull] = 1.0
    s, stats = orientation_signs(P, N * flip[:, None], hull, neighbors=8)
    np.testing.assert_array_equal(s, flip)
    assert stats == {"components": 2, "seeds": 2001}


def test_neighbours_are_a_parameter() -> None:
    P, N = torus(2000, r=1.3, seed=10)
    pp = point_poles(P)
    for k in (6, 16):
        for rule in ("edge", "hoppe"):
            op = orient_poles(pp, PointParams(neighbors=k, orientation_rule=rule))
            assert (_dots(op.normals, N) > 0).all()
    op = orient_poles(pp, PointParams(plane_weight=1.0))
    assert (_dots(op.normals, N) > 0).all()


# --- writing ------------------------------------------------------------------------------


def test_pole_clouds_have_radius_and_index(tmp_path: Path) -> None:
    P, _ = torus(2000, seed=11)
    P = np.vstack([P[:5], P])  # five duplicates: indices refer to the input rows
    op = orient_poles(point_poles(P))
    counts = write_pole_clouds(tmp_path, op)
    p = op.poles
    assert counts == {"inner": int(p.inner_valid.sum()), "outer": int(p.outer_valid.sum())}
    for side, X, rad, ok in (("inner", p.inner, p.radius_inner, p.inner_valid),
                             ("outer", p.outer, p.radius_outer, p.outer_valid)):
        v = read_ply_elements(tmp_path / f"{side}_poles.ply")["vertex"]
        assert set(v) == {"x", "y", "z", "radius", "index"}
        got = np.stack([v["x"], v["y"], v["z"]], axis=1)
        np.testing.assert_array_equal(got, X[ok])
        np.testing.assert_array_equal(v["radius"], rad[ok])
        np.testing.assert_array_equal(v["index"], op.index[ok])
        # rows 5..9 repeat rows 0..4: merged into them, never named
        assert not np.isin(v["index"], np.arange(5, 10)).any()
        # the index names the input point the pole belongs to
        np.testing.assert_allclose(np.linalg.norm(got - P[v["index"]], axis=1), v["radius"])
    assert counts["outer"] < len(op.points)  # hull points have no outer pole


def test_write_pole_cloud_leaves_out_undefined_poles(tmp_path: Path) -> None:
    X = np.array([[0.0, 0, 0], [np.nan] * 3, [1, 2, 3]])
    n = write_pole_cloud(tmp_path / "p.ply", X, np.array([1.0, np.nan, 2.0]))
    v = read_ply_elements(tmp_path / "p.ply")["vertex"]
    assert n == 2
    np.testing.assert_array_equal(v["index"], [0, 2])
    np.testing.assert_array_equal(v["radius"], [1.0, 2.0])
