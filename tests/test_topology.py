"""Edges by sorting, in OpenMesh's order, and the one-sweep clean-mesh check."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import openmesh as om
import pytest

from voroskel import _native
from voroskel.datasets import shapes
from voroskel.mesh import topology


@pytest.fixture(autouse=True, params=["compiled", "numpy"])
def path(request: pytest.FixtureRequest) -> Iterator[str]:
    """Every test runs on the compiled kernels and on the numpy code they stand in for."""
    if request.param == "compiled" and not _native.built("_mesh"):
        pytest.skip("voroskel._native._mesh is not built")
    with _native.use_compiled(request.param == "compiled"):
        yield request.param


def openmesh_edges(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    m = om.TriMesh(np.ascontiguousarray(V, dtype=np.float64), F.astype(np.int32))
    return m.ev_indices(), m.ef_indices(), m.n_faces()


def cut_open(V: np.ndarray, F: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    F = F[keep]
    used = np.unique(F)
    remap = np.full(len(V), -1)
    remap[used] = np.arange(len(used))
    return V[used], remap[F]


def meshes() -> list[tuple[str, np.ndarray, np.ndarray]]:
    out = []
    V, F = shapes.torus(n_major=30, n_minor=12)
    out.append(("torus", V, F))
    out.append(("torus, shuffled faces", V, F[np.random.default_rng(0).permutation(len(F))]))
    out.append(("torus, rotated corners", V, np.roll(F, 1, axis=1)))
    out.append(("icosphere", *shapes.icosphere(3)))
    out.append(("open torus", *cut_open(V, F, (V[F][:, :, 2] > 0.05).all(axis=1))))
    # a strip with holes: boundary paths through vertices with two boundary gaps apart
    W, G = shapes.torus(n_major=40, n_minor=10)
    out.append(("torus with holes", *cut_open(W, G, np.arange(len(G)) % 7 != 0)))
    # two components
    A, B = shapes.icosphere(2)
    out.append(("two spheres", np.vstack([A, A + [3, 0, 0]]), np.vstack([B, B + len(A)])))
    out.append(("lens", *shapes.lens()[:2]))
    return out


@pytest.mark.parametrize(("name", "V", "F"), meshes(), ids=[m[0] for m in meshes()])
def test_edges_are_openmesh_edges(name: str, V: np.ndarray, F: np.ndarray) -> None:
    t = topology.edge_topology(F, len(V))
    ev, ef, nf = openmesh_edges(V, F)
    assert nf == len(F)
    np.testing.assert_array_equal(t.edges, ev)
    np.testing.assert_array_equal(t.edge_faces, ef)
    assert t.boundary_edges == int((ef < 0).any(axis=1).sum())
    # twins: opposite halfedges run the other way
    h = np.flatnonzero(t.twin >= 0)
    tail, head = F.ravel(), F[:, [1, 2, 0]].ravel()
    np.testing.assert_array_equal(tail[h], head[t.twin[h]])
    np.testing.assert_array_equal(t.twin[t.twin[h]], h)


def test_components() -> None:
    A, B = shapes.icosphere(2)
    F = np.vstack([B, B + len(A), B + 2 * len(A)])
    V = np.vstack([A, A + 3, A + 6])
    t = topology.edge_topology(F, len(V))
    labels = topology.face_components(t.edge_faces, len(F))
    assert labels.max() + 1 == 3
    assert len(set(labels[: len(B)])) == 1 and labels[0] != labels[len(B)]


def test_an_inconsistently_wound_triangle_is_not_clean() -> None:
    V, F = shapes.icosphere(2)
    F = F.copy()
    F[5] = F[5, ::-1]
    assert topology.check_clean(F, len(V)) is None


def test_a_third_triangle_on_an_edge_is_not_clean() -> None:
    V, F = shapes.icosphere(2)
    a, b = F[0, 0], F[0, 1]
    fin = np.vstack([F, [[b, a, len(V)]]])  # a fin on edge (a, b), wound to match
    assert topology.check_clean(fin, len(V) + 1) is None


def test_two_closed_fans_at_a_vertex_are_not_clean() -> None:
    # two spheres glued at one vertex: every edge is fine, the vertex is pinched
    V, F = shapes.icosphere(2)
    n = len(V)
    G = np.vstack([F, F + n])
    G[G == n] = 0
    assert topology.check_clean(G, 2 * n) is None
    # and the unglued pair is clean
    assert topology.check_clean(np.vstack([F, F + n]), 2 * n) is not None


def test_open_fans_at_a_vertex_are_clean_a_closed_one_beside_another_is_not() -> None:
    # two open caps touching at one boundary vertex: OpenMesh holds it, so do we
    V, F = shapes.icosphere(2)
    W, G = cut_open(V, F, (V[F][:, :, 2] > 0.3).all(axis=1))
    n = len(W)
    inner = np.unique(G[(W[G][:, :, 2] > 0.5).all(axis=1)])
    rim = np.setdiff1d(np.arange(n), inner)
    H = np.vstack([G, G + n])
    H[H == n + rim[0]] = rim[0]
    t = topology.check_clean(H, 2 * n)
    assert t is not None
    ev, ef, nf = openmesh_edges(np.vstack([W, W]), H)
    assert nf == len(H)
    np.testing.assert_array_equal(t.edges, ev)
    np.testing.assert_array_equal(t.edge_faces, ef)
    # a closed sphere touching the cap at a rim vertex: a pinch
    P = np.vstack([G, F + n])
    P[P == n] = rim[0]
    assert topology.check_clean(P, n + len(V)) is None


def test_edge_topology_refuses_a_mesh_that_is_not_clean() -> None:
    V, F = shapes.icosphere(1)
    F = F.copy()
    F[0] = F[0, ::-1]
    with pytest.raises(ValueError, match="repair"):
        topology.edge_topology(F, len(V))
