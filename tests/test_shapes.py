"""The generated shapes with exact ridges and ravines: the stepped block and the peanut."""

from __future__ import annotations

import igl
import numpy as np
import pytest

from voroskel.baselines import dihedral
from voroskel.baselines.curvature import principal_curvatures
from voroskel.datasets import shapes
from voroskel.datasets import truth as truths
from voroskel.datasets.metrics import RAVINE, RIDGE
from voroskel.mesh import repair_mesh
from voroskel.mesh.adjacency import Topology


def volume(V: np.ndarray, F: np.ndarray) -> float:
    """Signed volume (positive for an outward closed mesh)."""
    return float(np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6)


def edge_lengths(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    e = Topology.from_arrays(V, F).ev
    return np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)


@pytest.fixture(scope="module")
def blocks():
    """The even block and two uneven ones."""
    return {key: shapes.stepped_block(irregular=irr, seed=seed)
            for key, irr, seed in (("even", False, 0), ("uneven0", True, 0),
                                   ("uneven1", True, 1))}


@pytest.fixture(scope="module")
def peanuts():
    return {"grid": shapes.peanut(), "irregular": shapes.peanut(n_points=4000, seed=2)}


# --- both: closed, manifold, outward ------------------------------------------------------


def check_closed_outward(V: np.ndarray, F: np.ndarray, euler: int) -> None:
    topo = Topology.from_arrays(V, F)
    assert (topo.ef >= 0).all()  # no boundary edge
    # every directed edge once and its reverse once: manifold and consistently oriented
    d = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    assert len(np.unique(d, axis=0)) == len(d) == 2 * len(topo.ev)
    assert len(V) - len(topo.ev) + len(F) == euler
    assert volume(V, F) > 0
    V2, F2, rep = repair_mesh(V, F)
    assert (rep.boundary_edges, rep.nonmanifold_edges, rep.components) == (0, 0, 1)
    assert rep.flipped_faces == rep.removed_degenerate_faces == rep.removed_nonmanifold_faces == 0
    assert V2.shape == V.shape and F2.shape == F.shape  # vertices already shared exactly


@pytest.mark.parametrize("key", ["even", "uneven0", "uneven1"])
def test_block_is_closed_manifold_outward_watertight(blocks, key) -> None:
    V, F, _ = blocks[key]
    check_closed_outward(V, F, euler=0)  # genus 1: the through-bore
    # the exact volume minus the bores, up to the chords of the bore walls
    d = shapes.BlockDims()
    cz = d.chamfer * np.tan(np.radians(d.chamfer_deg))
    exact = d.width * (d.length * d.low + (d.length - d.step) * (d.high - d.low)
                       - d.chamfer * cz / 2) - np.pi * (
        d.bore_r**2 * (d.low - d.counterbore_depth) + d.counterbore_r**2 * d.counterbore_depth)
    assert volume(V, F) == pytest.approx(exact, rel=2e-3)


@pytest.mark.parametrize("key", ["grid", "irregular"])
def test_peanut_is_closed_manifold_outward_watertight(peanuts, key) -> None:
    V, F = peanuts[key]
    check_closed_outward(V, F, euler=2)


# --- stepped block --------------------------------------------------------------------


def test_block_creases_lie_on_the_mesh_and_are_chains_of_its_edges(blocks) -> None:
    for V, F, creases in blocks.values():
        topo = Topology.from_arrays(V, F)
        assert len(creases) == 25
        for c in creases:
            assert (topo.edge_between(c.vertices[:-1], c.vertices[1:]) >= 0).all(), c.name
            # the crease's mesh vertices lie on the exact curve
            P = V[c.vertices]
            straight = len(c.points) < 100
            if straight:
                a, b = c.points[0], c.points[-1]
                t = np.clip((P - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
                assert np.linalg.norm(P - a - t[:, None] * (b - a), axis=1).max() < 1e-12
            else:
                centre = c.points[:-1].mean(0)
                R = np.linalg.norm(c.points[0] - centre)
                np.testing.assert_allclose(np.linalg.norm(P - centre, axis=1), R, atol=1e-12)
                np.testing.assert_allclose(P[:, 2], centre[2], atol=1e-12)
            # the exact curve lies on the mesh: exactly for segments, within the chords'
            # sagitta for circles
            dist = np.sqrt(igl.point_mesh_squared_distance(c.points, V, F)[0])
            if straight:
                assert dist.max() < 1e-9, c.name
            else:
                chord = np.linalg.norm(np.diff(V[c.vertices], axis=0), axis=1).max()
                assert dist.max() <= R - np.sqrt(R * R - chord * chord / 4) + 1e-9, c.name


def test_block_crease_labels_and_angles_agree_with_the_mesh_dihedrals(blocks) -> None:
    for V, F, creases in blocks.values():
        _, ang, convex = dihedral.edge_dihedral(Topology.from_arrays(V, F))
        topo = Topology.from_arrays(V, F)
        for c in creases:
            k = topo.edge_between(c.vertices[:-1], c.vertices[1:])
            assert (convex[k] == c.convex).all(), c.name
            tol = 1e-6 if len(c.points) < 100 else 8.0  # flat faces; chords on circles
            np.testing.assert_allclose(ang[k], c.angle, atol=tol, err_msg=c.name)
    V, F, creases = blocks["even"]
    assert sorted(round(c.angle) for c in creases if c.angle != 90) == [40, 50]
    assert [c.name for c in creases if not c.convex] == ["step-inner (along y)",
                                                         "counterbore floor corner"]


def test_irregular_block_has_uneven_triangles(blocks) -> None:
    p10, p90 = np.percentile(edge_lengths(*blocks["even"][:2]), [10, 90])
    assert p90 / p10 < 1.05
    for key in ("uneven0", "uneven1"):
        V, F, _ = blocks[key]
        L = edge_lengths(V, F)
        p1, p10, p90, p99 = np.percentile(L, [1, 10, 90, 99])
        assert p90 / p10 > 2.5 and p99 / p1 > 7
        assert 0.07 < L.mean() < 0.13  # the size field is centred on h = 0.1


def test_dihedral_at_30_degrees_finds_exactly_the_block_creases(blocks) -> None:
    for V, F, creases in blocks.values():
        f = dihedral.detect(V, F, angle=30.0)
        topo = Topology.from_arrays(V, F)
        want = np.zeros((2, len(f.edges)), dtype=bool)
        for c in creases:
            want[int(not c.convex), topo.edge_between(c.vertices[:-1], c.vertices[1:])] = True
        np.testing.assert_array_equal(f.ridge, want[0])
        np.testing.assert_array_equal(f.ravine, want[1])


def test_block_case_truth_and_retessellation(blocks) -> None:
    V, F, t = truths.block_case()
    assert 2500 < len(V) < 8000 and t.name == "block"
    assert t.length(RIDGE) == pytest.approx(45.928, abs=1e-3)
    assert t.length(RAVINE) == pytest.approx(2.4 + 2 * np.pi * 0.6, rel=1e-6)
    for irregular in (False, True):
        Vr, _ = truths.block_retessellated(irregular=irregular)
        assert 2500 < len(Vr) < 8000 and len(Vr) != len(V)
        # the same solid: the other mesh's vertices lie on this one (up to bore chords)
        assert np.sqrt(igl.point_mesh_squared_distance(Vr, V, F)[0]).max() < 0.01


# --- peanut -----------------------------------------------------------------------------


def test_peanut_closed_form_curvatures_against_the_parametrization() -> None:
    # principal curvatures from the first and second fundamental forms of
    # X(s, phi) = (r cos phi, r sin phi, z), s derivatives by central differences
    mer = shapes.PeanutMeridian()
    s = np.linspace(0.05, 2 * mer.S - 0.05, 37)
    eps = 1e-4
    (r0, z0), (rp, zp), (rm, zm) = mer.rz(s), mer.rz(s + eps), mer.rz(s - eps)
    Xs = np.stack([(rp - rm) / (2 * eps), 0 * s, (zp - zm) / (2 * eps)], 1)
    Xss = np.stack([(rp - 2 * r0 + rm) / eps**2, 0 * s, (zp - 2 * z0 + zm) / eps**2], 1)
    Xp = np.stack([0 * s, r0, 0 * s], 1)  # at phi = 0
    Xpp = np.stack([-r0, 0 * s, 0 * s], 1)
    Xsp = np.stack([0 * s, Xs[:, 0], 0 * s], 1)
    n = np.cross(Xs, Xp)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    assert (n[:, 0] > 0).all()  # outward (away from the axis, at phi = 0)
    np.testing.assert_allclose(np.linalg.norm(Xs, axis=1), 1.0, atol=1e-7)  # arc length
    dot = lambda a, b: (a * b).sum(1)  # noqa: E731
    first = np.stack([dot(Xs, Xs), dot(Xs, Xp), dot(Xs, Xp), dot(Xp, Xp)], 1).reshape(-1, 2, 2)
    second = np.stack([dot(Xss, n), dot(Xsp, n), dot(Xsp, n), dot(Xpp, n)], 1).reshape(-1, 2, 2)
    # curvature positive where convex: minus the shape operator for the outward normal
    k = -np.linalg.eigvals(np.linalg.solve(first, second)).real
    k.sort(axis=1)
    exact = np.sort(np.stack([mer.curvature(s), mer.parallel_curvature(s)], 1), axis=1)
    np.testing.assert_allclose(k, exact, atol=1e-5)


def test_peanut_ridge_and_ravine_conditions_in_closed_form() -> None:
    mer = shapes.PeanutMeridian()
    S, sr = mer.S, mer.ridge_s
    s = np.linspace(1e-3, S - 1e-3, 20001)
    dk = mer.curvature_derivative(s)
    # the only interior critical point of k_m on the northern half is the ridge
    flips = s[np.flatnonzero(np.sign(dk[1:]) != np.sign(dk[:-1]))]
    assert flips == pytest.approx([sr], abs=1e-3)
    assert (dk[s < sr] > 0).all() and (dk[s > sr] < 0).all()  # max at s_r, min at the neck
    km, kp = mer.curvature(np.array([0.0, sr, S])), mer.parallel_curvature(np.array([0.0, sr, S]))
    assert km[0] == pytest.approx(kp[0])  # umbilic poles
    assert km[1] > abs(kp[1])  # ridge: k_max = k_m > |k_min|
    assert km[2] < -abs(kp[2])  # ravine: k_min = k_m < -|k_max|
    (r, z) = mer.rz(np.array([0.0, sr, S, 2 * S]))
    np.testing.assert_allclose(r[[0, 3]], 0.0, atol=1e-13)  # closes on the axis
    np.testing.assert_allclose([r[1], z[1], r[2], z[2]], [1.43433, 0.84704, 0.58612, 0.0],
                               atol=1e-5)  # the numbers of voroskel.datasets.truth
    assert z[0] == pytest.approx(-z[3])


def test_peanut_numerical_kmax_peaks_at_the_ridge_parallel_and_kmin_dips_at_the_neck(
        peanuts) -> None:
    V, F = peanuts["grid"]
    mer = shapes.PeanutMeridian()
    n_rings, n_around = 63, 96
    c = principal_curvatures(V, F)
    kmax = np.median(c.k_max[1:-1].reshape(n_rings, n_around), axis=1)
    kmin = np.median(c.k_min[1:-1].reshape(n_rings, n_around), axis=1)
    s = np.arange(1, n_rings + 1) * (2 * mer.S / (n_rings + 1))
    step = s[1] - s[0]
    north = s < mer.S
    assert abs(s[north][np.argmax(kmax[north])] - mer.ridge_s) < 1.5 * step
    assert abs(s[~north][np.argmax(kmax[~north])] - (2 * mer.S - mer.ridge_s)) < 1.5 * step
    assert abs(s[np.argmin(kmin)] - mer.S) < 0.5 * step
    # and on a finer mesh, with libigl's smaller fit (its default 5-ring one exaggerates
    # the peaks by 15-25 % here), the values agree with the closed form on every ring
    n_rings, n_around = 127, 192
    V, F = shapes.peanut(n_rings, n_around)
    c = principal_curvatures(V, F, radius=2)
    s = np.arange(1, n_rings + 1) * (2 * mer.S / (n_rings + 1))
    km, kp = mer.curvature(s), mer.parallel_curvature(s)
    for est, exact in ((c.k_max, np.maximum(km, kp)), (c.k_min, np.minimum(km, kp))):
        ring = np.median(est[1:-1].reshape(n_rings, n_around), axis=1)
        # (but for the slivers of the two rings next to each pole)
        np.testing.assert_allclose(ring[2:-2], exact[2:-2], atol=0.06)


def test_peanut_vertices_lie_on_the_surface_and_the_truth_on_the_mesh(peanuts) -> None:
    from scipy.spatial import cKDTree

    mer = shapes.PeanutMeridian()
    t = np.linspace(0, 2 * mer.S, 40001)  # 1.6e-4 apart
    meridian = cKDTree(np.stack(mer.rz(t), 1))
    _, _, truth = truths.peanut_case()
    pts = truth.segments.reshape(-1, 3)
    for V, F in peanuts.values():
        d, _ = meridian.query(np.stack([np.hypot(V[:, 0], V[:, 1]), V[:, 2]], 1))
        assert d.max() < 1e-4  # on the meridian, up to the table's spacing
        dist = np.sqrt(igl.point_mesh_squared_distance(pts, V, F)[0])
        assert dist.max() < 0.01  # chordal error of triangles 0.1 across: about k h^2 / 8


def test_dihedral_at_30_degrees_finds_nothing_on_the_peanut(peanuts) -> None:
    for V, F in peanuts.values():
        f = dihedral.detect(V, F, angle=30.0)
        assert f.ridge.sum() == f.ravine.sum() == 0


def test_peanut_case_sizes() -> None:
    V, _, t = truths.peanut_case()
    assert 2500 < len(V) < 8000 and t.name == "peanut"
    mer = shapes.PeanutMeridian()
    r, _ = mer.rz(np.array([mer.ridge_s, mer.S]))
    assert t.length(RIDGE) == pytest.approx(2 * 2 * np.pi * r[0], rel=1e-6)
    assert t.length(RAVINE) == pytest.approx(2 * np.pi * r[1], rel=1e-6)
    Vr, _ = truths.peanut_retessellated()
    assert 2500 < len(Vr) < 8000
