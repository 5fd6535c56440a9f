"""Tests of voroskel.mesh.orientation: consistent and outward winding, vertex normals.

Meshes are the generated icosphere and torus of voroskel.datasets.shapes and small hand-made
ones (a Möbius strip and an annulus built the same way, a "book" of three pages).
Expected values come from the construction: which faces were flipped, how many
boundary edges a strip of n quads has, the radial direction on a sphere.
"""

from __future__ import annotations

import numpy as np
import pytest

from voroskel.datasets.shapes import icosphere, torus
from voroskel.mesh.orientation import (
    face_components,
    face_normals,
    orient_consistently,
    orient_outward,
    vertex_normals,
)
from voroskel.skeleton.voronoi import delaunay, hull_vertex_normals


def signed_volume(V: np.ndarray, F: np.ndarray) -> float:
    """Signed volume enclosed by triangles (divergence theorem)."""
    return float(np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6)


def directed_edges_unique(F: np.ndarray) -> bool:
    """True when no directed edge occurs twice (consistent winding)."""
    d = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    return len(np.unique(d, axis=0)) == len(d)


def flip_rows(F: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """A copy of ``F`` with the given rows reversed."""
    out = F.copy()
    out[rows] = out[rows][:, ::-1]
    return out


def strip(n: int, twist: bool) -> tuple[np.ndarray, np.ndarray]:
    """A band of ``n`` quads around a circle: a Möbius strip with ``twist``, else an annulus.

    Vertex i is the top of column i, vertex n + i its bottom. Each quad is split into
    two triangles wound the same way; with the half twist the last quad joins column
    n-1 to column 0 upside down, which makes the band non-orientable.
    """
    t = 2 * np.pi * np.arange(n) / n
    radial = np.stack([np.cos(t), np.sin(t), np.zeros(n)], axis=1)
    centre = 2.0 * radial
    half = t / 2 if twist else np.zeros(n)
    across = np.cos(half)[:, None] * radial + np.sin(half)[:, None] * [0.0, 0.0, 1.0]
    if not twist:
        across = np.tile([0.0, 0.0, 1.0], (n, 1))
    V = np.concatenate([centre + 0.5 * across, centre - 0.5 * across])
    F = []
    for i in range(n):
        top, bot = i, n + i
        if i < n - 1:
            ntop, nbot = i + 1, n + i + 1
        else:
            ntop, nbot = (n, 0) if twist else (0, n)
        F += [[top, bot, nbot], [top, nbot, ntop]]
    return V, np.array(F)


# --------------------------------------------------------------------------------------
# orient_consistently


def test_consistent_input_returned_unchanged() -> None:
    """An oriented closed mesh: nothing flipped, same faces, clean counts."""
    _, F = icosphere(3)
    out, rep = orient_consistently(F)
    np.testing.assert_array_equal(out, F)
    assert out is not F
    assert (rep.components, rep.flipped_faces, rep.nonorientable_components,
            rep.nonmanifold_edges, rep.boundary_edges) == (1, 0, 0, 0, 0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_minority_flips_fixed(seed: int) -> None:
    """Faces flipped at random (a minority) are all flipped back; the majority stays."""
    V, F = icosphere(3)
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, len(F) // 2))
    rows = rng.choice(len(F), size=k, replace=False)
    out, rep = orient_consistently(flip_rows(F, rows))
    np.testing.assert_array_equal(out, F)
    assert rep.flipped_faces == k
    assert rep.components == 1 and rep.nonorientable_components == 0
    assert signed_volume(V, out) > 0


def test_random_majority_flips_keep_majority() -> None:
    """When most faces are flipped, the flipped orientation wins: all come out reversed."""
    V, F = icosphere(3)
    rng = np.random.default_rng(4)
    k = len(F) - 300
    rows = rng.choice(len(F), size=k, replace=False)
    out, rep = orient_consistently(flip_rows(F, rows))
    np.testing.assert_array_equal(out, F[:, ::-1])
    assert rep.flipped_faces == 300
    assert directed_edges_unique(out)
    assert signed_volume(V, out) < 0  # consistent, but inward: orient_outward's job


def test_components_oriented_independently() -> None:
    """Each component keeps its own majority: a sphere and a torus, both scrambled."""
    Vs, Fs = icosphere(2)
    _, Ft = torus(n_major=20, n_minor=10)
    F = np.concatenate([Fs, Ft + len(Vs)])
    rng = np.random.default_rng(9)
    few = rng.choice(len(Fs), size=30, replace=False)  # sphere: 30 of 320 flipped
    many = len(Fs) + rng.choice(len(Ft), size=300, replace=False)  # torus: 300 of 400
    out, rep = orient_consistently(flip_rows(F, np.concatenate([few, many])))
    assert rep.components == 2
    assert rep.flipped_faces == 30 + (len(Ft) - 300)
    np.testing.assert_array_equal(out[: len(Fs)], Fs)
    np.testing.assert_array_equal(out[len(Fs) :], (Ft + len(Vs))[:, ::-1])


@pytest.mark.parametrize("n", [3, 8, 25])
def test_mobius_strip_is_not_orientable(n: int) -> None:
    """A Möbius strip is reported non-orientable; its faces are left as given."""
    _, F = strip(n, twist=True)
    out, rep = orient_consistently(F)
    assert rep.nonorientable_components == 1
    assert rep.components == 1
    assert rep.boundary_edges == 2 * n  # the top and bottom rims, one loop
    assert rep.nonmanifold_edges == 0
    assert rep.flipped_faces == 0
    np.testing.assert_array_equal(out, F)


@pytest.mark.parametrize("n", [3, 8, 25])
def test_annulus_is_orientable(n: int) -> None:
    """The same band without the twist is orientable and has the same boundary count."""
    _, F = strip(n, twist=False)
    rows = np.arange(0, len(F), 5)
    out, rep = orient_consistently(flip_rows(F, rows))
    assert rep.nonorientable_components == 0
    assert rep.boundary_edges == 2 * n
    np.testing.assert_array_equal(out, F)
    assert rep.flipped_faces == len(rows)


def test_mobius_beside_sphere() -> None:
    """One non-orientable component does not stop another from being fixed."""
    Vm, Fm = strip(10, twist=True)
    _, Fs = icosphere(1)
    F = np.concatenate([Fm, Fs + len(Vm)])
    rows = len(Fm) + np.array([0, 5, 17])
    out, rep = orient_consistently(flip_rows(F, rows))
    assert rep.components == 2 and rep.nonorientable_components == 1
    assert rep.flipped_faces == 3
    np.testing.assert_array_equal(out[len(Fm) :], Fs + len(Vm))
    assert rep.boundary_edges == 20


def test_book_of_three_pages_is_non_manifold() -> None:
    """Three triangles on one edge: one non-manifold edge and six boundary edges."""
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    _, rep = orient_consistently(F)
    assert rep.nonmanifold_edges == 1
    assert rep.boundary_edges == 6
    assert rep.components == 1


def test_two_tetrahedra_on_one_edge() -> None:
    """Two closed tetrahedra sharing an edge: one edge with four faces, no boundary."""
    tet = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    second = np.array([0, 1, 4, 5])[tet]  # vertices 0 and 1 shared
    _, rep = orient_consistently(np.concatenate([tet, second]))
    assert rep.nonmanifold_edges == 1
    assert rep.boundary_edges == 0


@pytest.mark.parametrize(("nx", "ny"), [(1, 1), (4, 3), (10, 2)])
def test_boundary_edges_of_grid(nx: int, ny: int) -> None:
    """An nx x ny grid of split quads has 2 (nx + ny) boundary edges."""
    idx = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    _, rep = orient_consistently(F)
    assert rep.boundary_edges == 2 * (nx + ny)
    assert rep.components == 1 and rep.nonmanifold_edges == 0


def test_face_components_edge_connected_only() -> None:
    """Triangles touching at a vertex only are separate components."""
    F = np.array([[0, 1, 2], [0, 3, 4], [3, 5, 4]])
    comp = face_components(F)
    assert comp[1] == comp[2] != comp[0]


# --------------------------------------------------------------------------------------
# orient_outward


def hull(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward hull normals and hull flags from the Delaunay of ``V``."""
    tet = delaunay(V)
    return hull_vertex_normals(V, tet.hull_facets)


def test_inverted_sphere_flipped_outward() -> None:
    """A fully inverted closed sphere is flipped back."""
    V, F = icosphere(3)
    hn, on = hull(V)
    out, flipped, undecided = orient_outward(V, F[:, ::-1], hn, on)
    np.testing.assert_array_equal(out, F)
    assert (flipped, undecided) == (1, 0)


def test_outward_sphere_unchanged() -> None:
    """An outward sphere is left alone."""
    V, F = icosphere(3)
    hn, on = hull(V)
    out, flipped, undecided = orient_outward(V, F, hn, on)
    np.testing.assert_array_equal(out, F)
    assert (flipped, undecided) == (0, 0)


def test_closed_components_use_volume_not_hull() -> None:
    """For closed components the signed volume decides, whatever the hull normals say."""
    V, F = torus(n_major=40, n_minor=16)
    hn, on = hull(V)
    out, flipped, _ = orient_outward(V, F[:, ::-1], -hn, on)
    np.testing.assert_array_equal(out, F)
    assert flipped == 1
    assert signed_volume(V, out) > 0


def test_each_closed_component_decided() -> None:
    """Outward sphere and an inverted sphere beside it: only the second is flipped."""
    V1, F1 = icosphere(2)
    V = np.concatenate([V1, V1 * 0.5 + [3.0, 0.0, 0.0]])
    F = np.concatenate([F1, (F1 + len(V1))[:, ::-1]])
    hn, on = hull(V)
    out, flipped, _ = orient_outward(V, F, hn, on)
    assert flipped == 1
    np.testing.assert_array_equal(out[: len(F1)], F1)
    np.testing.assert_array_equal(out[len(F1) :], F1 + len(V1))


def cap(level: int, z_min: float) -> tuple[np.ndarray, np.ndarray]:
    """The part of the unit icosphere whose triangles lie above ``z_min``, compacted."""
    V, F = icosphere(level)
    keep = (V[F][:, :, 2] > z_min).all(axis=1)
    F = F[keep]
    used = np.unique(F)
    remap = np.full(len(V), -1)
    remap[used] = np.arange(len(used))
    return V[used], remap[F]


@pytest.mark.parametrize("z_min", [0.0, -0.5, 0.6])
def test_inverted_open_cap_flipped_by_hull(z_min: float) -> None:
    """An inverted open cap (hemisphere and others) is flipped using the hull normals."""
    V, F = cap(3, z_min)
    _, rep = orient_consistently(F)
    assert rep.boundary_edges > 0  # really open
    hn, on = hull(V)
    out, flipped, undecided = orient_outward(V, F[:, ::-1], hn, on)
    np.testing.assert_array_equal(out, F)
    assert (flipped, undecided) == (1, 0)
    # and the result points away from the sphere's centre
    n = vertex_normals(V, out)
    assert (np.einsum("ij,ij->i", n, V) > 0.9).all()


def test_outward_open_cap_kept() -> None:
    """An outward cap is not flipped."""
    V, F = cap(3, 0.0)
    hn, on = hull(V)
    out, flipped, _ = orient_outward(V, F, hn, on)
    np.testing.assert_array_equal(out, F)
    assert flipped == 0


def test_open_components_follow_the_hull_normals() -> None:
    """With the hull normals reversed an outward cap is flipped: the hull decides."""
    V, F = cap(3, 0.0)
    hn, on = hull(V)
    out, flipped, _ = orient_outward(V, F, -hn, on)
    np.testing.assert_array_equal(out, F[:, ::-1])
    assert flipped == 1


def test_open_component_without_hull_vertex_undecided() -> None:
    """A small open cap inside a sphere touches no hull vertex: left as given, reported."""
    Vs, Fs = icosphere(3)
    Vc, Fc = cap(2, 0.3)
    V = np.concatenate([Vs, 0.3 * Vc])
    for inner in (Fc, Fc[:, ::-1]):
        F = np.concatenate([Fs[:, ::-1], inner + len(Vs)])
        hn, on = hull(V)
        assert not on[len(Vs) :].any()
        out, flipped, undecided = orient_outward(V, F, hn, on)
        assert (flipped, undecided) == (1, 1)
        np.testing.assert_array_equal(out[: len(Fs)], Fs)
        np.testing.assert_array_equal(out[len(Fs) :], inner + len(Vs))


# --------------------------------------------------------------------------------------
# normals


def test_vertex_normals_radial_on_sphere() -> None:
    """On the unit sphere the vertex normals are unit and radial (dot > 0.99)."""
    V, F = icosphere(3)
    n = vertex_normals(V, F)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-12)
    radial = V / np.linalg.norm(V, axis=1, keepdims=True)
    assert (np.einsum("ij,ij->i", n, radial) > 0.99).all()
    # they follow the winding
    assert (np.einsum("ij,ij->i", vertex_normals(V, F[:, ::-1]), radial) < -0.99).all()


def test_vertex_normals_radial_on_scaled_sphere() -> None:
    """Scaling and moving the sphere changes nothing in the directions."""
    V, F = icosphere(2)
    c = np.array([5.0, -2.0, 1.0])
    n = vertex_normals(V * 7.0 + c, F)
    assert (np.einsum("ij,ij->i", n, V) > 0.99).all()


def test_face_normals_are_twice_the_area() -> None:
    """Face normals are cross products: direction by winding, length twice the area."""
    V = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0], [0, 0, 4]], float)
    F = np.array([[0, 1, 2], [0, 3, 1]])
    np.testing.assert_array_equal(face_normals(V, F), [[0, 0, 6], [0, 8, 0]])


def test_vertex_normals_area_weighted() -> None:
    """At a shared vertex the normal is the area-weighted mean of the face normals."""
    V = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0], [0, 0, 4], [9, 9, 9]], float)
    F = np.array([[0, 1, 2], [0, 3, 1]])  # normals (0, 0, 6) and (0, 8, 0)
    n = vertex_normals(V, F)
    np.testing.assert_allclose(n[0], [0, 0.8, 0.6])
    np.testing.assert_allclose(n[1], [0, 0.8, 0.6])
    np.testing.assert_allclose(n[2], [0, 0, 1])
    np.testing.assert_allclose(n[3], [0, 1, 0])
    np.testing.assert_array_equal(n[4], [0, 0, 0])  # unused vertex: no normal, no NaN


def test_orient_outward_with_openmesh_edge_faces_agrees() -> None:
    """The fast path through OpenMesh's edge-face table decides exactly as the array path."""
    import openmesh as om

    from voroskel.datasets import shapes
    from voroskel.mesh.orientation import orient_outward
    from voroskel.skeleton import voronoi

    V1, F1 = shapes.torus(n_major=40, n_minor=16, jitter=0.2)
    keep = (V1[F1][:, :, 2] > 0.1).all(axis=1)  # an open cap, inverted, plus a closed torus
    V = np.vstack([V1, V1 + [6.0, 0, 0]])
    F = np.vstack([F1[keep][:, ::-1], F1[:, ::-1] + len(V1)])
    tet = voronoi.delaunay(V)
    hn, on_hull = voronoi.hull_vertex_normals(V, tet.hull_facets)
    ef = om.TriMesh(V, F.astype(np.int32)).ef_indices()
    a = orient_outward(V, F, hn, on_hull)
    b = orient_outward(V, F, hn, on_hull, ef)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1:] == b[1:] == (2, 0)


@pytest.mark.parametrize("k", [1, 2, 3, 7, 8])
def test_row_norms_are_numpys_bit_for_bit(k: int) -> None:
    """Every magnitude (squares that overflow or underflow), NaN, infinity, signed zero."""
    from voroskel.mesh.orientation import row_norms

    rng = np.random.default_rng(k)
    a = rng.standard_normal((20000, k)) * 10.0 ** rng.integers(-170, 170, (20000, 1))
    a[::17, 0] = np.nan
    a[::19, -1] = np.inf
    a[::23] = -0.0
    with np.errstate(all="ignore"):  # squares beyond the range are meant
        np.testing.assert_array_equal(row_norms(a), np.linalg.norm(a, axis=1))
        b = a.astype(np.float32)
        assert row_norms(b).dtype == np.float32
        np.testing.assert_array_equal(row_norms(b), np.linalg.norm(b, axis=1))
    assert row_norms(np.zeros((0, k))).shape == (0,)
