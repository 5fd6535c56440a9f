"""The noise level and the corrected edge length, against known Gaussian noise."""

from __future__ import annotations

import numpy as np
import pytest

from voroskel.datasets import shapes, truth
from voroskel.mesh.adjacency import Topology
from voroskel.mesh.topology import edge_topology
from voroskel.params import NoiseParams
from voroskel.robust import noise


def mean_edge(V: np.ndarray, edges: np.ndarray) -> float:
    return float(np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1).mean())


@pytest.fixture(scope="module")
def ellipsoid() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    V, F = shapes.ellipsoid(3.0, 2.0, 1.0, level=5, seed=3)
    return V, F, edge_topology(F, len(V)).edges


@pytest.mark.parametrize("level", [0.1, 0.25, 0.5])
def test_sigma_is_the_known_gaussian_sigma(ellipsoid, level: float) -> None:
    V, F, edges = ellipsoid
    h = mean_edge(V, edges)
    sigma = level * h
    Vn = V + np.random.default_rng(4).normal(scale=sigma, size=V.shape)
    est = noise.estimate_noise(Topology.from_arrays(Vn, F))
    assert est.sigma == pytest.approx(sigma, rel=0.2)


def test_sigma_is_about_zero_on_clean_meshes(ellipsoid) -> None:
    V, F, _ = ellipsoid
    est = noise.estimate_noise(Topology.from_arrays(V, F))
    assert est.sigma < 0.01 * est.h  # curvature alone: the quadric follows it
    assert est.h_c == pytest.approx(est.h, rel=1e-4)  # nothing to correct
    V, F, _ = truth.block_case()  # planar faces and creases: the 25 % skip the creases
    est = noise.estimate_noise(Topology.from_arrays(V, F))
    assert est.sigma < 1e-6 * est.h


@pytest.mark.parametrize("pct", [0.5, 1.0])
def test_corrected_length_is_the_clean_one_under_noise(pct: float) -> None:
    V, F, _ = truth.lens_case()
    edges = edge_topology(F, len(V)).edges
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    Vn = V + np.random.default_rng(7).normal(scale=pct / 100 * diag, size=V.shape)
    est = noise.estimate_noise(Topology.from_arrays(Vn, F))
    clean = mean_edge(V, edges)
    assert est.h == pytest.approx(mean_edge(Vn, edges))
    assert est.h > 1.08 * clean  # the noise lengthens the edges ...
    assert est.h_c == pytest.approx(clean, rel=0.1)  # ... the correction undoes it
    assert est.sigma == pytest.approx(pct / 100 * diag, rel=0.2)


def test_corrected_scale_formula() -> None:
    L2 = np.array([1.0, 4.0, 0.01])
    # sqrt(1 - 0.06), sqrt(4 - 0.06), and the floor L/3 for the short edge
    expected = (np.sqrt(0.94) + np.sqrt(3.94) + 0.1 / 3) / 3
    assert noise.corrected_scale(L2, 0.1) == pytest.approx(expected)


def test_units_scale_with_the_mesh_and_the_result_is_deterministic(ellipsoid) -> None:
    V, F, _ = ellipsoid
    Vn = V + np.random.default_rng(1).normal(scale=0.03, size=V.shape)
    a = noise.estimate_noise(Topology.from_arrays(Vn, F))
    b = noise.estimate_noise(Topology.from_arrays(10.0 * Vn + 5.0, F))
    assert (b.sigma, b.h, b.h_c) == pytest.approx((10 * a.sigma, 10 * a.h, 10 * a.h_c), rel=1e-9)
    assert noise.estimate_noise(Topology.from_arrays(Vn, F)) == a


def test_a_subsample_of_centres_gives_the_same_sigma(ellipsoid) -> None:
    V, F, _ = ellipsoid  # 10242 vertices
    Vn = V + np.random.default_rng(2).normal(scale=0.02, size=V.shape)
    mesh = Topology.from_arrays(Vn, F)
    full = noise.estimate_noise(mesh, NoiseParams(max_centres=len(V)))  # every vertex
    assert noise.estimate_noise(mesh).sigma == pytest.approx(full.sigma, rel=0.01)  # 10,000
    sub = noise.estimate_noise(mesh, NoiseParams(max_centres=2000))
    assert sub.sigma != full.sigma  # it did subsample
    assert sub.sigma == pytest.approx(full.sigma, rel=0.03)


def test_degenerate_inputs() -> None:
    V = np.zeros((3, 3))
    F = np.array([[0, 1, 2]])
    est = noise.estimate_noise(Topology.from_arrays(V, F))
    assert (est.sigma, est.h, est.h_c) == (0.0, 0.0, 0.0)
