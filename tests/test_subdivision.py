"""Tests of voroskel.mesh.subdivision: Loop subdivision and the rounds it takes to be dense.

Expected counts come from counting the edges of the meshes here, and from closed
forms: an icosphere of level k has 10·4^k + 2 vertices (one Loop round of level k has
the counts of level k + 1); a closed genus-1 mesh has V' = 4V; the paper's mannequin
(689 vertices, 2043 edges, 1355 faces) has V + 3E + 3F = 10,883 vertices after two
rounds (SOURCES.md of the data folder).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import openmesh as om
import pytest

from voroskel.datasets.shapes import icosphere, torus
from voroskel.mesh import load_mesh, mesh_arrays, mesh_from_arrays
from voroskel.mesh.subdivision import loop_subdivide, rounds_needed, subdivided_counts


def undirected_edges(F: np.ndarray) -> np.ndarray:
    """Unique undirected edges of triangles, (E, 2) sorted pairs."""
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0)


def boundary_edges(F: np.ndarray) -> np.ndarray:
    """Undirected edges used by one triangle only."""
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    return uniq[count == 1]


def n_loops(edges: np.ndarray) -> int:
    """Number of closed loops formed by boundary edges in which every vertex has degree 2."""
    deg = np.bincount(edges.ravel())
    assert set(deg[deg > 0]) == {2}
    parent = {int(v): int(v) for v in np.unique(edges)}

    def find(v: int) -> int:
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for a, b in edges:
        parent[find(int(a))] = find(int(b))
    return len({find(v) for v in parent})


def grid(nx: int, ny: int, size: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A flat square [0, size]² split into nx x ny quads of two triangles."""
    xs, ys = np.meshgrid(np.linspace(0, size, nx + 1), np.linspace(0, size, ny + 1))
    V = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    idx = np.arange(V.shape[0]).reshape(ny + 1, nx + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    return V, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


MESHES = {
    "icosphere1": lambda: icosphere(1),
    "torus": lambda: torus(n_major=12, n_minor=8),
    "grid": lambda: grid(5, 4),
}


# --------------------------------------------------------------------------------------
# counts


@pytest.mark.parametrize("name", sorted(MESHES))
def test_one_round_adds_one_vertex_per_edge(name: str) -> None:
    """After a round V' = V + E and F' = 4F, counted on the actual subdivided mesh."""
    V, F = MESHES[name]()
    E = len(undirected_edges(F))
    out = loop_subdivide(mesh_from_arrays(V, F), 1)
    assert out.n_vertices() == len(V) + E
    assert out.n_faces() == 4 * len(F)
    assert subdivided_counts(len(V), E, len(F), 1) == len(V) + E


@pytest.mark.parametrize("name", sorted(MESHES))
@pytest.mark.parametrize("rounds", [1, 2, 3])
def test_counts_formula_matches_loop_subdivide(name: str, rounds: int) -> None:
    """``subdivided_counts`` predicts the vertex count of ``rounds`` actual rounds."""
    V, F = MESHES[name]()
    mesh = mesh_from_arrays(V, F)
    out = loop_subdivide(mesh, rounds)
    assert subdivided_counts(mesh.n_vertices(), mesh.n_edges(), mesh.n_faces(),
                             rounds) == out.n_vertices()
    # and round by round, V + E of the previous mesh
    cur = mesh
    for _ in range(rounds):
        nxt = loop_subdivide(cur, 1)
        assert nxt.n_vertices() == cur.n_vertices() + cur.n_edges()
        cur = nxt
    assert cur.n_vertices() == out.n_vertices()


@pytest.mark.parametrize("level", [0, 1, 2])
@pytest.mark.parametrize("rounds", [0, 1, 2])
def test_icosphere_closed_form(level: int, rounds: int) -> None:
    """k rounds of the level-l icosphere have 10·4^(l+k) + 2 vertices."""
    V, F = icosphere(level)
    out = loop_subdivide(mesh_from_arrays(V, F), rounds)
    assert out.n_vertices() == 10 * 4 ** (level + rounds) + 2
    assert out.n_faces() == 20 * 4 ** (level + rounds)
    E = 30 * 4**level
    assert subdivided_counts(len(V), E, len(F), rounds) == 10 * 4 ** (level + rounds) + 2


def test_torus_quadruples() -> None:
    """A closed genus-1 mesh (V - E + F = 0) has exactly four times the vertices per round."""
    V, F = torus(n_major=10, n_minor=6)
    out = loop_subdivide(mesh_from_arrays(V, F), 2)
    assert out.n_vertices() == 16 * len(V)


@pytest.mark.parametrize("name", sorted(MESHES))
def test_euler_characteristic_kept(name: str) -> None:
    """Subdivision changes no topology: V - E + F stays the same."""
    V, F = MESHES[name]()
    mesh = mesh_from_arrays(V, F)
    out = loop_subdivide(mesh, 2)
    chi = lambda m: m.n_vertices() - m.n_edges() + m.n_faces()  # noqa: E731
    assert chi(out) == chi(mesh) == len(V) - len(undirected_edges(F)) + len(F)


# --------------------------------------------------------------------------------------
# rounds_needed


@pytest.mark.parametrize("target", [0, 1, 12, 13, 42, 43, 162, 642, 643, 2562, 10000, 10242,
                                    10243])
def test_rounds_needed_icosahedron(target: int) -> None:
    """Fewest rounds k with 10·4^k + 2 >= target, for the icosahedron."""
    mesh = mesh_from_arrays(*icosphere(0))
    expected = next(k for k in range(20) if 10 * 4**k + 2 >= target)
    assert rounds_needed(mesh, target) == expected


def test_rounds_needed_is_capped() -> None:
    """An unreachable target gives max_rounds, not more."""
    mesh = mesh_from_arrays(*icosphere(0))
    assert rounds_needed(mesh, 10**12) == 8
    assert rounds_needed(mesh, 10**12, max_rounds=3) == 3
    assert rounds_needed(mesh, 643, max_rounds=3) == 3
    assert rounds_needed(mesh, 642, max_rounds=3) == 3


def test_rounds_needed_does_not_subdivide() -> None:
    """The mesh is not modified by the count."""
    V, F = icosphere(1)
    mesh = mesh_from_arrays(V, F)
    rounds_needed(mesh, 10_000)
    assert mesh.n_vertices() == len(V)
    np.testing.assert_array_equal(mesh.points(), V)


# --------------------------------------------------------------------------------------
# geometry and boundaries


def test_zero_rounds_returns_a_copy() -> None:
    """``rounds == 0`` gives an equal but independent mesh."""
    V, F = icosphere(1)
    mesh = mesh_from_arrays(V, F)
    out = loop_subdivide(mesh, 0)
    assert isinstance(out, om.TriMesh) and out is not mesh
    V2, F2 = mesh_arrays(out)
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)
    out.points()[:] = 0.0
    np.testing.assert_array_equal(mesh.points(), V)


def test_input_mesh_not_modified() -> None:
    """Subdividing leaves the input mesh as it was."""
    V, F = torus(n_major=10, n_minor=6)
    mesh = mesh_from_arrays(V, F)
    loop_subdivide(mesh, 2)
    assert mesh.n_vertices() == len(V)
    np.testing.assert_array_equal(mesh.points(), V)


def test_affine_invariance() -> None:
    """Loop weights sum to one: subdividing a moved mesh moves the subdivision."""
    V, F = torus(n_major=12, n_minor=8)
    A = np.array([[2.0, 0.3, 0.0], [0.0, 1.0, -0.5], [0.1, 0.0, 3.0]])
    t = np.array([10.0, -4.0, 2.5])
    a = np.array(loop_subdivide(mesh_from_arrays(V, F), 2).points())
    b = np.array(loop_subdivide(mesh_from_arrays(V @ A.T + t, F), 2).points())
    np.testing.assert_allclose(b, a @ A.T + t, atol=1e-9)


def test_orientation_kept() -> None:
    """An outward sphere stays outward (positive signed volume), and stays near radius 1."""
    V, F = icosphere(2)
    V2, F2 = mesh_arrays(loop_subdivide(mesh_from_arrays(V, F), 2))
    vol = np.einsum("ij,ij->i", V2[F2[:, 0]], np.cross(V2[F2[:, 1]], V2[F2[:, 2]])).sum() / 6
    assert 0.9 * 4 / 3 * np.pi < vol < 4 / 3 * np.pi
    r = np.linalg.norm(V2, axis=1)
    assert r.max() <= 1.0 + 1e-12 and r.min() > 0.95


@pytest.mark.parametrize("rounds", [1, 2])
def test_open_mesh_stays_open(rounds: int) -> None:
    """A flat open grid: boundary edges double per round, still one loop, still flat."""
    V, F = grid(5, 4)
    B = len(boundary_edges(F))
    assert B == 2 * (5 + 4)
    V2, F2 = mesh_arrays(loop_subdivide(mesh_from_arrays(V, F), rounds))
    b2 = boundary_edges(F2)
    assert len(b2) == B * 2**rounds
    assert n_loops(b2) == 1
    np.testing.assert_allclose(V2[:, 2], 0.0, atol=1e-15)


def test_boundary_follows_boundary_rules() -> None:
    """New boundary vertices stay on the square's sides; only the four corners move in.

    Loop's boundary rules use boundary neighbours only (midpoints, and 1/8, 6/8, 1/8
    for old vertices), so on a straight side every point stays on it; a corner goes to
    (6 c + its two side neighbours) / 8, off both sides. With the interior rules the
    side vertices would be pulled into the square.
    """
    size, n = 1.0, 4
    V, F = grid(n, n, size)
    V2, F2 = mesh_arrays(loop_subdivide(mesh_from_arrays(V, F), 1))
    on_rim = np.unique(boundary_edges(F2))
    P = V2[on_rim]
    on_side = np.isclose(P[:, 0], 0) | np.isclose(P[:, 0], size) | \
        np.isclose(P[:, 1], 0) | np.isclose(P[:, 1], size)
    assert (~on_side).sum() == 4
    h = size / n
    corners = np.array([[h / 8, h / 8], [size - h / 8, h / 8], [h / 8, size - h / 8],
                        [size - h / 8, size - h / 8]])
    moved = P[~on_side][:, :2]
    for c in corners:
        assert np.isclose(moved, c).all(axis=1).any()


# --------------------------------------------------------------------------------------
# the paper's mannequin


@pytest.mark.data
def test_mannequin_two_rounds_paper_count(data_dir: Path) -> None:
    """689-vertex open mannequin: two rounds give the paper's 10,883 vertices."""
    mesh = load_mesh(data_dir / "mannequin_hoppe_open.off")
    assert (mesh.n_vertices(), mesh.n_edges(), mesh.n_faces()) == (689, 2043, 1355)
    assert 689 + 3 * 2043 + 3 * 1355 == 10_883
    assert rounds_needed(mesh, 10_000) == 2
    out = loop_subdivide(mesh, 2)
    assert out.n_vertices() == 10_883
    assert out.n_faces() == 16 * 1355
    # the neck hole stays open: its 21 edges double twice
    _, F = mesh_arrays(mesh)
    assert len(boundary_edges(F)) == 21
    _, F2 = mesh_arrays(out)
    b2 = boundary_edges(F2)
    assert len(b2) == 84
    assert n_loops(b2) == 1


@pytest.mark.data
def test_mannequin_closed_two_rounds(data_dir: Path) -> None:
    """The closed mannequin (690 vertices, 1376 faces) gives 11,010 after two rounds."""
    mesh = load_mesh(data_dir / "mannequin_hoppe_closed.off")
    assert (mesh.n_vertices(), mesh.n_faces()) == (690, 1376)
    E = 3 * 1376 // 2
    assert 690 + 3 * E + 3 * 1376 == 11_010
    assert rounds_needed(mesh, 10_000) == 2
    out = loop_subdivide(mesh, 2)
    assert out.n_vertices() == 11_010
    _, F2 = mesh_arrays(out)
    assert len(boundary_edges(F2)) == 0


def test_levels_one_round_at_a_time_equal_all_rounds_at_once() -> None:
    # the paper's method subdivides in one call, the robust one keeps every level:
    # both must give the very same surface
    from voroskel.datasets import shapes
    from voroskel.mesh.subdivision import loop_levels, loop_subdivide_arrays

    V, F = shapes.torus(n_major=24, n_minor=10, jitter=0.2)
    at_once = loop_subdivide_arrays(V, F, 2)
    levels = loop_levels(V, F, 2)
    np.testing.assert_array_equal(at_once[0], levels[-1][0])
    np.testing.assert_array_equal(at_once[1], levels[-1][1])
