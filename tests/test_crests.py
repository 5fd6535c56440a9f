"""Smooth crests (voroskel.robust.crests): known ridges and ravines of analytic shapes, found
and typed, with noise; nothing where there is none; masks over the given edges."""

from __future__ import annotations

import numpy as np
import pytest

from voroskel.datasets import shapes
from voroskel.datasets import truth as truths
from voroskel.datasets.metrics import Evaluator
from voroskel.mesh.adjacency import Topology
from voroskel.params import CrestParams
from voroskel.robust import crests
from voroskel.robust.noise import estimate_noise

DEFAULT = CrestParams()


def detect(V: np.ndarray, F: np.ndarray) -> tuple[crests.Crests, np.ndarray]:
    mesh = Topology.from_arrays(V, F)
    return crests.detect_crests(mesh, estimate_noise(mesh)), mesh.ev


def matched(truth, V_judge: np.ndarray, edges: np.ndarray, c: crests.Crests) -> dict:
    return Evaluator(truth, V_judge, edges, 2.0).matched_scores(c.ridge, c.ravine)


def test_the_ellipsoid_ridge_is_its_long_equator() -> None:
    V, F, truth = truths.ellipsoid_case()
    c, edges = detect(V, F)
    s = matched(truth, V, edges, c)
    assert s["f1_matched"] > 0.95  # typed, one-to-one: a band or a wrong type would fail
    assert not c.ravine.any()  # a convex shape has no ravine
    # every ridge edge lies on the section z = 0, and it closes around the ellipsoid
    mid = V[edges[c.ridge]].mean(axis=1)
    assert np.abs(mid[:, 2]).max() < 2 * truth.h
    assert np.ptp(mid[:, 0]) > 5.5 and np.ptp(mid[:, 1]) > 3.5
    assert c.rho == pytest.approx(DEFAULT.rho_min * c.h)  # clean: the smallest scale


def test_the_peanut_has_two_ridges_and_a_ravine_neck() -> None:
    V, F, truth = truths.peanut_case()
    c, edges = detect(V, F)
    s = matched(truth, V, edges, c)
    assert s["f1_matched_ridge"] > 0.95 and s["f1_matched_ravine"] > 0.95
    neck = V[edges[c.ravine]].mean(axis=1)
    assert np.abs(neck[:, 2]).max() < 2 * truth.h  # the neck is the parallel z = 0
    lobes = V[edges[c.ridge]].mean(axis=1)[:, 2]
    assert (lobes > 0).any() and (lobes < 0).any()  # one ridge on each lobe


def test_the_twin_equators_are_ridges_and_its_crease_a_ravine() -> None:
    V, F, truth = truths.twin_case()
    c, edges = detect(V, F)
    s = matched(truth, V, edges, c)
    assert s["f1_matched_ridge"] > 0.95  # the smooth equators z = ±0.4
    assert s["f1_matched_ravine"] > 0.95  # the concave crease z = 0
    z = V[edges[c.ridge]].mean(axis=1)[:, 2]
    assert np.abs(np.abs(z) - 0.4).max() < 2 * truth.h


def test_a_noisy_ellipsoid_still_shows_its_ridge() -> None:
    V, F, truth = truths.ellipsoid_case()
    diag = np.linalg.norm(np.ptp(V, axis=0))
    rng = np.random.default_rng(7)  # the comparison's first seed
    Vn = V + rng.normal(size=V.shape) * (0.0025 * diag)  # sigma = 0.25 % of the diagonal
    c, edges = detect(Vn, F)
    assert c.rho > 5 * c.h  # the scale grew with the noise
    s = matched(truth, V, edges, c)  # judged where the vertices are on the clean surface
    assert s["f1_matched"] > 0.85
    assert not c.ravine.any()


@pytest.mark.parametrize("level", [3, 4, 5])
def test_nothing_on_a_sphere(level: int) -> None:
    V, F = shapes.icosphere(level)
    c, _ = detect(V, F)
    assert not c.ridge.any() and not c.ravine.any()
    assert np.abs(c.strength).max() < DEFAULT.weak_strength / 10  # isotropic: no crest direction


def test_a_noisy_sphere_gives_at_most_a_stray_short_line() -> None:
    V, F = shapes.icosphere(4)
    diag = np.linalg.norm(np.ptp(V, axis=0))
    for seed in range(3):
        Vn = V + np.random.default_rng(seed).normal(size=V.shape) * (0.0025 * diag)
        c, edges = detect(Vn, F)
        assert (c.ridge | c.ravine).sum() < 0.01 * len(edges)


def test_curvature_signs_follow_the_orientation() -> None:
    V, F = shapes.icosphere(4)  # unit sphere, outward
    c, _ = detect(V, F)
    assert np.allclose(c.k1, 1.0, atol=0.03) and np.allclose(c.k2, 1.0, atol=0.03)
    assert (c.k1 >= c.k2).all()
    c_in, _ = detect(V, F[:, ::-1])  # inward: the same sphere is concave
    assert np.allclose(c_in.k1, -1.0, atol=0.03) and np.allclose(c_in.k2, -1.0, atol=0.03)


def test_masks_are_over_the_given_edges_in_openmesh_order() -> None:
    openmesh = pytest.importorskip("openmesh")
    V, F, _ = truths.ellipsoid_case()
    om_mesh = openmesh.TriMesh(V, F)
    ev, ef = om_mesh.ev_indices().astype(np.int64), om_mesh.ef_indices().astype(np.int64)
    mesh = Topology.from_arrays(V, F)
    assert np.array_equal(mesh.ev, ev) and np.array_equal(mesh.ef, ef)
    noise = estimate_noise(mesh)
    c = crests.detect_crests(mesh, noise)
    assert c.ridge.shape == (len(ev),) and c.ravine.shape == (len(ev),)
    assert c.strength.shape == (len(V),)
    assert np.abs(V[ev[c.ridge]][:, :, 2]).max() < 0.15  # OpenMesh's edges k lie on z = 0
    # any other order of the same edges gives the same edges, permuted with them
    perm = np.random.default_rng(1).permutation(len(ev))
    flip = np.random.default_rng(2).random(len(ev)) < 0.5
    ev2 = np.where(flip[:, None], ev[perm][:, ::-1], ev[perm])
    c2 = crests.detect_crests(Topology(V=V, F=F, ev=ev2, ef=ef[perm],
                                       face_normals=mesh.face_normals), noise)
    key = np.sort(ev, axis=1) @ np.array([len(V), 1])
    key2 = np.sort(ev2, axis=1) @ np.array([len(V), 1])
    assert set(key[c.ridge]) == set(key2[c2.ridge])
    assert set(key[c.ravine]) == set(key2[c2.ravine])


def test_the_fit_radius_follows_the_noise() -> None:
    h, p = 0.5, DEFAULT
    assert crests.fit_radius(0.0, h, p) == pytest.approx(p.rho_min * h)
    assert crests.fit_radius(10.0 * h, h, p) == pytest.approx(p.rho_max * h)
    s = 0.1 * h  # in the middle: rho_coef (sigma/h)^(1/4)
    assert crests.fit_radius(s, h, p) == pytest.approx(p.rho_coef * 0.1**0.25 * h)
    # every number of the rule is a parameter
    q = CrestParams(rho_coef=12.0, rho_power=0.5, rho_min=2.0, rho_max=20.0)
    assert crests.fit_radius(s, h, q) == pytest.approx(12.0 * 0.1**0.5 * h)


def test_degenerate_inputs_give_no_crest() -> None:
    V, F = shapes.icosphere(3)
    far = np.vstack([V, [[100.0, 0.0, 0.0]], V[F[0]] + [0.0, 0.0, 50.0]])  # lone pieces
    F2 = np.vstack([F, [[len(V) + 1, len(V) + 2, len(V) + 3]]])
    c, _ = detect(far, F2)
    assert np.isfinite(c.strength).all() and np.isfinite(c.k1).all()
    assert not c.ridge.any() and not c.ravine.any()


def test_principal_curvatures_of_a_known_quadric() -> None:
    # z = (a u^2 + 2 b u v + d v^2) / 2 at the origin of a tilted frame: the shape
    # operator is minus the Hessian there, its eigenvalues the principal curvatures
    rng = np.random.default_rng(4)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    frame = np.repeat(Q.T[:, :, None], 200, axis=2)  # rows t1, t2, n
    c = np.zeros((6, 200))
    c[3:] = rng.normal(size=(3, 200))
    k1, k2, d1, d2 = crests.principal(c, frame)
    H = np.stack([np.stack([c[3], c[4]]), np.stack([c[4], c[5]])])  # (2, 2, c)
    want = np.linalg.eigvalsh(-H.transpose(2, 0, 1))
    np.testing.assert_allclose(np.c_[k2, k1], want, atol=1e-12)
    # d1 is the eigenvector of k1 in the tangent plane, d2 completes the frame
    u1 = np.einsum("ia,ai->i", d1, frame[0]), np.einsum("ia,ai->i", d1, frame[1])
    r = -np.einsum("abi,bi->ai", H, np.stack(u1)) - k1 * np.stack(u1)
    assert np.abs(r).max() < 1e-10
    assert np.allclose(np.cross(frame[2].T, d1), d2)
