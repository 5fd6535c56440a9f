"""Voronoi poles against exact medial axes, and their defining properties."""

from __future__ import annotations

import igl
import numpy as np
import pytest
from scipy.spatial import cKDTree

from voroskel.datasets import shapes
from voroskel.mesh import orientation, read_mesh_arrays
from voroskel.params import Params
from voroskel.pipeline import compute_poles, prepare_surface
from voroskel.skeleton import voronoi
from voroskel.skeleton.poles import classify_poles, voronoi_poles


def poles_of(V: np.ndarray, F: np.ndarray):
    surface, report, _ = prepare_surface((V, F), Params(subdivide=0))
    surface, poles, stats = compute_poles(surface, Params(subdivide=0), report)
    return surface, poles, stats


def diag(V: np.ndarray) -> float:
    return float(np.linalg.norm(np.ptp(V, axis=0)))


@pytest.mark.parametrize("seed", [None, 3])
def test_ellipsoid_inner_poles_on_exact_medial_axis(seed: int | None) -> None:
    # semi-axes (3, 2, 1): medial axis = z = 0 inside the ellipse (8/3, 3/2)
    V, F = shapes.ellipsoid(3, 2, 1, level=5, seed=seed)
    assert len(V) >= 10_000
    _, poles, _ = poles_of(V, F)
    assert poles.inner_valid.all()
    d = shapes.ellipsoid_medial_distance(poles.inner) / diag(V)
    assert d.max() < 0.01
    assert np.median(d) < 0.001
    # the ellipsoid is convex: every vertex is on the hull, no outer pole exists
    assert poles.on_hull.all() and not poles.outer_valid.any()
    assert np.isnan(poles.outer).all() and np.isnan(poles.radius_outer).all()


def test_ellipsoid_medial_distance_function() -> None:
    # independent check of the reference: points on the axis region give zero,
    # a point above the plane gives its height, one beyond the rim its gap
    p = np.array([[0, 0, 0], [2.0, 0, 0.5], [3.0, 0, 0], [0, 2.5, 0]])
    np.testing.assert_allclose(shapes.ellipsoid_medial_distance(p), [0, 0.5, 1 / 3, 1.0])


def test_torus_inner_poles_near_core_outer_near_axis() -> None:
    R, r = 2.0, 0.6
    V, F = shapes.torus(R, r, jitter=0.3)
    _, poles, _ = poles_of(V, F)
    assert poles.inner_valid.all()
    core = shapes.torus_core_distance(poles.inner, R)
    assert core.max() < 0.01 * r
    rho = np.hypot(V[:, 0], V[:, 1])
    # the hole side is off the convex hull and has outer poles, the outside has none
    assert poles.outer_valid[rho < R - 0.05].all()
    assert not poles.outer_valid[rho > R + 0.05].any()
    axis = shapes.torus_axis_distance(poles.outer[poles.outer_valid])
    assert np.median(axis) < 0.01 * r
    # where the normal leans toward the axis the medial ball is small and the pole exact
    lean = poles.outer_valid & (rho < R - 2 * r / 3)
    assert shapes.torus_axis_distance(poles.outer[lean]).max() < 0.2 * r


def test_sphere_inner_poles_at_centre_radius_one() -> None:
    V, F = shapes.icosphere(4)
    _, poles, _ = poles_of(V, F)
    np.testing.assert_allclose(poles.radius_inner, 1.0, atol=0.02)
    assert np.linalg.norm(poles.inner, axis=1).max() < 0.02


def test_poles_opposite_sides_and_empty_balls() -> None:
    V, F = shapes.torus(jitter=0.3, n_major=80, n_minor=32)
    _surface, poles, _ = poles_of(V, F)
    both = poles.inner_valid & poles.outer_valid
    dot = np.einsum("ij,ij->i", poles.inner[both] - V[both], poles.outer[both] - V[both])
    assert (dot < 0).all()
    n = poles.normals
    iv, ov = poles.inner_valid, poles.outer_valid
    assert (np.einsum("ij,ij->i", poles.inner[iv] - V[iv], n[iv]) < 0).all()
    assert (np.einsum("ij,ij->i", poles.outer[ov] - V[ov], n[ov]) > 0).all()
    tree = cKDTree(V)
    sides = ((poles.inner, poles.radius_inner, iv), (poles.outer, poles.radius_outer, ov))
    for P, rad, ok in sides:
        nearest, _ = tree.query(P[ok])
        # no vertex strictly inside the ball through its own vertex
        assert (nearest >= rad[ok] * (1 - 1e-7)).all()
        np.testing.assert_allclose(np.linalg.norm(P[ok] - V[ok], axis=1), rad[ok])


def test_inverted_input_gives_same_inner_poles() -> None:
    V, F = shapes.torus(n_major=60, n_minor=24, jitter=0.2)
    _, p1, _ = poles_of(V, F)
    _, p2, _ = poles_of(V, F[:, ::-1])  # fully inverted: oriented outward again
    np.testing.assert_allclose(p1.inner, p2.inner)
    np.testing.assert_array_equal(p1.outer_valid, p2.outer_valid)


def test_fallback_fixes_poles_on_wrong_side() -> None:
    # hand-made: normals that disagree with p+ for some vertices must not yield an
    # "inner" pole on the outer side
    V, F = shapes.torus(n_major=60, n_minor=24, jitter=0.2)
    tet = voronoi.delaunay(V)
    c, r, ok = voronoi.circumcenters(V, tet.tets)
    hn, on_hull = voronoi.hull_vertex_normals(V, tet.hull_facets)
    plus, pdir, minus, usable, _ = voronoi_poles(V, tet.tets, c, r, ok, hn, on_hull,
                                                 tet.neighbors)
    N = orientation.vertex_normals(V, F)
    rng = np.random.default_rng(0)
    tilted = N.copy()
    pick = rng.choice(len(V), 300, replace=False)
    tangent = np.cross(N[pick], rng.normal(size=(300, 3)))
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    tilted[pick] = tangent + 0.05 * N[pick]  # nearly tangent: poles fall on one side
    tilted /= np.linalg.norm(tilted, axis=1)[:, None]
    poles, n_fb = classify_poles(V, tilted, plus, pdir, minus, on_hull, tet.tets, c, r, usable)
    assert n_fb > 0
    iv = poles.inner_valid
    assert (np.einsum("ij,ij->i", poles.inner[iv] - V[iv], tilted[iv]) < 0).all()
    ov = poles.outer_valid
    assert (np.einsum("ij,ij->i", poles.outer[ov] - V[ov], tilted[ov]) > 0).all()


@pytest.mark.data
def test_bunny_every_interior_vertex_has_both_poles_on_the_right_side(data_dir) -> None:
    V, F = read_mesh_arrays(data_dir / "bunny_hoppe_closed.off")
    surface, poles, _stats = poles_of(V, F)
    assert len(surface.V) == 34_817
    interior = ~poles.on_hull
    assert (poles.inner_valid & poles.outer_valid)[interior].all()
    assert poles.inner_valid.all()
    Vs, Fs = surface.V, surface.F
    rng = np.random.default_rng(0)
    sample = rng.choice(np.flatnonzero(interior), 4000, replace=False)
    w_in = igl.fast_winding_number(Vs, Fs, poles.inner[sample])
    w_out = igl.fast_winding_number(Vs, Fs, poles.outer[sample])
    assert (w_in > 0.5).mean() > 0.998
    assert (w_out < 0.5).mean() > 0.998
    # the medial balls of inner poles are smaller than the model
    assert np.nanmax(poles.radius_inner) < 0.5 * diag(Vs)
