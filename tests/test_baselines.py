"""The baseline detectors against shapes whose curvatures and ridges are known exactly."""

from __future__ import annotations

import itertools

import igl
import numpy as np
import pytest

from voroskel.baselines import DETECTORS, crest_lines, curvature_threshold, dihedral
from voroskel.baselines.curvature import curvature_derivatives, principal_curvatures
from voroskel.datasets import shapes
from voroskel.datasets import truth as truths
from voroskel.mesh.adjacency import Topology

ABC = (3.0, 2.0, 1.0)


def ellipsoid_kmax(p: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    """Exact k_max on the ellipsoid: largest eigenvalue of the implicit shape operator."""
    d = np.array([a, b, c]) ** 2
    g = 2 * p / d
    gn = np.linalg.norm(g, axis=1)
    n = g / gn[:, None]
    P = np.eye(3) - n[:, :, None] * n[:, None, :]
    S = P @ np.diag(2 / d) @ P / gn[:, None, None]
    return np.linalg.eigvalsh(S)[:, -1]


def to_ellipsoid(p: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    """Radial projection onto the ellipsoid."""
    s = np.sqrt(((p / np.array([a, b, c])) ** 2).sum(1))
    return p / s[:, None]


@pytest.fixture(scope="module")
def ellipsoid():
    V, F = shapes.ellipsoid(*ABC, level=4, seed=3)
    return V, F


@pytest.fixture(scope="module")
def twin():
    return truths.twin_spheroids(a=1.0, c=0.8, d=0.4, n_rings=32, n_around=96)


# --- curvature ----------------------------------------------------------------------


def test_curvature_is_positive_on_a_sphere_with_outward_normals() -> None:
    V, F = shapes.icosphere(4)
    c = principal_curvatures(2.0 * V, F)
    assert not c.bad.any()
    np.testing.assert_allclose(c.k_max, 0.5, rtol=0.05)  # libigl: ~3 % bias
    np.testing.assert_allclose(c.k_min, 0.5, rtol=0.05)


def test_curvature_signs_and_values_on_a_torus() -> None:
    R, r = 2.0, 0.6
    V, F = shapes.torus(R, r, n_major=160, n_minor=64)
    c = principal_curvatures(V, F)
    rho = np.hypot(V[:, 0], V[:, 1])
    outer, inner = rho > R + r - 1e-6, rho < R - r + 1e-6
    assert outer.sum() == inner.sum() == 160
    # across the tube 1/r; along the parallels cos(v)/(R + r cos v): +1/(R+r), -1/(R-r)
    np.testing.assert_allclose(c.k_max[outer], 1 / r, rtol=0.08)
    np.testing.assert_allclose(c.k_min[outer], 1 / (R + r), rtol=0.08)
    np.testing.assert_allclose(c.k_max[inner], 1 / r, rtol=0.08)
    np.testing.assert_allclose(c.k_min[inner], -1 / (R - r), rtol=0.08)
    assert (c.k_max >= c.k_min).all()
    # k_max's direction runs around the tube: perpendicular to the parallel
    tangent_parallel = np.stack([-V[:, 1], V[:, 0], 0 * V[:, 0]], 1) / rho[:, None]
    assert np.median(np.abs((c.d_max * tangent_parallel).sum(1))) < 0.05


def test_ellipsoid_closed_form_principal_curvature() -> None:
    # the truth module's formula k_max = sqrt(ABC)/(u^1.5 v^0.5) with u, v the confocal
    # parameters, against the shape operator of the implicit surface
    from scipy.optimize import brentq

    a, b, c = ABC
    A, B, C = a * a, b * b, c * c
    p = to_ellipsoid(np.random.default_rng(1).normal(size=(20, 3)), a, b, c)
    k = ellipsoid_kmax(p, a, b, c)
    for x, kk in zip(p**2, k, strict=True):
        f = lambda lam, x=x: x[0] / (A - lam) + x[1] / (B - lam) + x[2] / (C - lam) - 1  # noqa: E731
        u = brentq(f, C * (1 + 1e-12), B * (1 - 1e-12))
        v = brentq(f, B * (1 + 1e-12), A * (1 - 1e-12))
        assert kk == pytest.approx(np.sqrt(A * B * C) / (u**1.5 * v**0.5), rel=1e-9)


def test_derivative_of_kmax_along_its_direction_matches_the_exact_one(ellipsoid) -> None:
    a, b, c = ABC
    V, F = ellipsoid
    curv = curvature_derivatives(Topology.from_arrays(V, F), principal_curvatures(V, F))
    # exact derivative: central difference of the exact k_max along the estimated d_max
    eps = 1e-4
    d = curv.d_max
    exact = (ellipsoid_kmax(to_ellipsoid(V + eps * d, a, b, c), a, b, c)
             - ellipsoid_kmax(to_ellipsoid(V - eps * d, a, b, c), a, b, c)) / (2 * eps)
    ok = np.isfinite(curv.e_max)
    assert ok.mean() > 0.99
    est = curv.e_max[ok]
    ex = exact[ok]
    assert np.corrcoef(est, ex)[0, 1] > 0.95
    big = np.abs(ex) > 0.2 * np.abs(ex).max()
    assert (np.sign(est[big]) == np.sign(ex[big])).mean() > 0.98


# --- crest lines ---------------------------------------------------------------------


def test_crest_lines_find_the_ellipsoid_ridge_and_nothing_else(ellipsoid) -> None:
    V, F = ellipsoid
    f = crest_lines.detect(V, F)
    assert f.ravine.sum() == 0 and not f.ravines  # convex: no ravine can exist
    e = f.edges[f.ridge]
    assert len(e) > 50
    # every ridge edge lies on the section z = 0 (h ~ 0.16 here): within half an edge
    assert np.abs(V[e][:, :, 2]).max() < 0.1
    # and the whole ellipse is covered
    ang = np.arctan2(V[e[:, 0], 1] / ABC[1], V[e[:, 0], 0] / ABC[0])
    assert len(np.unique(np.floor((ang + np.pi) / (2 * np.pi) * 24))) == 24
    # the sub-edge line itself is closer still, and closed
    pts = np.concatenate(f.curves["ridge"])
    assert np.abs(pts[:, 2]).max() < 0.05
    assert len(f.ridges) == 1 and f.ridges[0][0] == f.ridges[0][-1]


def test_crest_lines_on_twin_spheroids_ridges_at_equators_ravine_at_crease(twin) -> None:
    V, F, crease = twin
    f = crest_lines.detect(V, F)
    rc = np.hypot(*V[crease[0], :2])
    er, ev = f.edges[f.ridge], f.edges[f.ravine]
    pr, pv = V[er].reshape(-1, 3), V[ev].reshape(-1, 3)
    # ravine edges on the crease circle (z = 0, radius rc): the crease vertices
    assert len(ev) >= 90
    assert np.abs(pv[:, 2]).max() < 1e-9 and np.abs(np.hypot(pv[:, 0], pv[:, 1]) - rc).max() \
        < 1e-9
    # ridge edges on the two equators z = ±0.4, radius 1: within one ring spacing
    assert len(er) >= 180
    assert np.abs(np.abs(pr[:, 2]) - 0.4).max() < 0.08
    assert np.abs(np.hypot(pr[:, 0], pr[:, 1]) - 1.0).max() < 0.02


def test_ridgeness_threshold_removes_weak_lines(ellipsoid) -> None:
    V, F = ellipsoid
    det = crest_lines.crest_candidates(Topology.from_arrays(V, F))
    # the z = 0 ellipse: ∫ k_max ds, k_max = sqrt(AB)/(C sqrt(v)), about 38 here
    top = det.ridge.ridgeness.max()
    assert 25 < top < 60
    assert det.select(top * 0.99).ridge.sum() > 0
    assert det.select(top * 1.01).ridge.sum() == 0


# --- curvature thresholding ------------------------------------------------------------


def test_curvature_threshold_selects_the_exactly_most_curved_vertices(ellipsoid) -> None:
    a, b, c = ABC
    V, F = ellipsoid
    f = curvature_threshold.detect(V, F, percentile=90)
    assert f.ravine.sum() == 0  # convex
    exact = ellipsoid_kmax(V, a, b, c)
    top = exact >= np.percentile(exact, 90)
    chosen = np.zeros(len(V), bool)
    chosen[f.edges[f.ridge].ravel()] = True
    assert (chosen & top).sum() / (chosen | top).sum() > 0.75
    # nearly all chosen vertices are exactly above (or just under) the threshold
    assert np.percentile(exact[chosen], 5) > 0.85 * np.percentile(exact, 90)


def test_curvature_threshold_ravine_is_the_concave_crease(twin) -> None:
    V, F, crease = twin
    f = curvature_threshold.detect(V, F)
    pv = V[f.edges[f.ravine]].reshape(-1, 3)
    assert len(pv) > 0
    # a band of about the curvature fit's 5 rings (0.05 apart) on each side of z = 0
    assert np.abs(pv[:, 2]).max() < 0.25
    on = np.zeros(len(V), bool)
    on[crease] = True
    crease_edges = on[f.edges].all(1)
    assert f.ravine[crease_edges].all()


# --- dihedral angle ----------------------------------------------------------------------


def box(sx: float = 2.0, sy: float = 1.0, sz: float = 0.5, rounds: int = 3):
    """A box, outward, its flat faces split by midpoint subdivision."""
    V = np.array([[x, y, z] for x in (0, sx) for y in (0, sy) for z in (0, sz)], float)
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    V, F = igl.upsample(V, F, rounds)
    return np.asarray(V), np.asarray(F, dtype=np.int64)


def test_dihedral_finds_exactly_the_box_edges_as_ridges() -> None:
    V, F = box()
    f = dihedral.detect(V, F)
    # per vertex and axis: -1 / +1 on the low / high face, 0 inside; an edge runs along
    # a box edge when its two ends share two such faces
    code = np.where(np.isclose(V, V.min(0)), -1, np.where(np.isclose(V, V.max(0)), 1, 0))
    a, b = code[f.edges[:, 0]], code[f.edges[:, 1]]
    truth = ((a == b) & (a != 0)).sum(1) >= 2
    assert truth.sum() == 12 * 2**3  # twelve box edges, each cut in 8 by the subdivision
    np.testing.assert_array_equal(f.ridge, truth)
    assert f.ravine.sum() == 0
    assert len(f.ridges) == 12  # twelve box edges, chained between the eight corners


def test_dihedral_agrees_with_igl_sharp_edges_and_labels_the_concave_crease(twin) -> None:
    V, F, crease = twin
    f = dihedral.detect(V, F, angle=20.0)
    se = np.sort(np.asarray(igl.sharp_edges(V, F, np.radians(20.0))), axis=1)
    ours = np.sort(f.edges[f.ridge | f.ravine], axis=1)
    assert {tuple(e) for e in se} == {tuple(e) for e in ours}
    on = np.zeros(len(V), bool)
    on[crease] = True
    assert (on[f.edges[f.ravine]].all(1)).all() and f.ravine.sum() == len(crease)
    assert f.ridge.sum() == 0


def test_dihedral_angle_and_convexity_of_a_folded_pair() -> None:
    # two triangles sharing edge (0, 1) along x; the far vertices at ±60 degrees
    t = np.radians(60.0)
    V = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, np.cos(t), -np.sin(t)]], float)
    Fconvex = np.array([[0, 1, 2], [1, 0, 3]])  # normals: +z and outward below: convex
    mesh = Topology.from_arrays(V, Fconvex)
    e, ang, convex = dihedral.edge_dihedral(mesh)
    k = mesh.edge_between(np.array([0]), np.array([1]))[0]
    assert ang[k] == pytest.approx(180 - 60.0)
    assert convex[k]
    inverted = Topology.from_arrays(V, Fconvex[:, ::-1])  # the same pair inside out: concave
    e, ang, convex = dihedral.edge_dihedral(inverted)
    k = inverted.edge_between(np.array([0]), np.array([1]))[0]
    assert ang[k] == pytest.approx(120.0) and not convex[k]
    assert np.isnan(ang[np.arange(len(e)) != k]).all()  # boundary edges have none


# --- common form -----------------------------------------------------------------------


def test_the_shared_topology_gives_each_side_its_edge_and_looks_edges_up() -> None:
    from voroskel.mesh import mesh_from_arrays

    V, F = shapes.torus(n_major=12, n_minor=8)
    topo = Topology.from_arrays(V, F)
    np.testing.assert_array_equal(mesh_from_arrays(V, F).ev_indices(), topo.ev)  # OpenMesh's
    assert (topo.ef >= 0).all()  # closed
    # every triangle side maps to the edge with those two vertices
    for s, (a, b) in enumerate(((0, 1), (1, 2), (2, 0))):
        np.testing.assert_array_equal(np.sort(F[:, [a, b]], 1),
                                      np.sort(topo.ev[topo.side_edges[:, s]], 1))
    idx = topo.edge_between(topo.ev[:, 1], topo.ev[:, 0])
    np.testing.assert_array_equal(idx, np.arange(len(topo.ev)))
    assert topo.edge_between(np.array([0]), np.array([0]))[0] == -1  # not an edge
    np.testing.assert_array_equal(np.sort(topo.side_edges, axis=1), topo.face_edges)


@pytest.mark.parametrize("name", list(DETECTORS))
def test_every_detector_returns_the_common_form(ellipsoid, name: str) -> None:
    V, F = ellipsoid
    det = DETECTORS[name]
    f = det.detect(V, F)
    assert f.method == name
    # the registry's masks at the default threshold are what select gives
    ridge, ravine = det.prepare(Topology.from_arrays(V, F)).masks(det.default)
    np.testing.assert_array_equal(ridge, f.ridge)
    np.testing.assert_array_equal(ravine, f.ravine)
    assert min(det.sweep) <= det.default <= max(det.sweep)
    assert f.ridge.dtype == bool and f.ridge.shape == (len(f.edges),)
    assert f.ravine.shape == f.ridge.shape
    # the polylines cover exactly the labelled edges
    for mask, lines in ((f.ridge, f.ridges), (f.ravine, f.ravines)):
        got = {tuple(sorted(p)) for line in lines for p in itertools.pairwise(line)}
        assert got == {tuple(sorted(e)) for e in f.edges[mask]}
    assert f.timings["total"] >= 0


def test_every_fixed_number_of_a_detector_is_in_its_record() -> None:
    """Each baseline module's upper-case numeric constants are its threshold default or
    in its record's params (recorded with the comparison's results)."""
    import importlib

    for name, det in DETECTORS.items():
        module = importlib.import_module(det.prepare.__module__)
        consts = {k: v for k, v in vars(module).items() if k.isupper()
                  and isinstance(v, (int, float)) and not isinstance(v, bool)}
        own = {k: v for k, v in consts.items() if k.startswith(("DEFAULT_", "TYPING_"))}
        assert own, name
        recorded = [det.default, *det.params.values()]
        for k, v in own.items():
            assert v in recorded, (name, k)
