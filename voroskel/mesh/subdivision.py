"""Loop subdivision to a target sampling density (paper, section 3 and Fig. 10).

The Voronoi poles approximate the skeleton only when the surface is densely
sampled, so the paper Loop-subdivides sparse meshes first: its 689-vertex
mannequin becomes 10,883 vertices after two rounds. One round adds one vertex per
edge, so ``V' = V + E``, ``E' = 2E + 3F`` and ``F' = 4F``; :func:`rounds_needed`
uses these counts to pick the number of rounds without subdividing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from voroskel.mesh.adapters import mesh_arrays, mesh_from_arrays

if TYPE_CHECKING:
    import openmesh as om


def subdivided_counts(n_vertices: int, n_edges: int, n_faces: int, rounds: int) -> int:
    """Vertex count after ``rounds`` Loop rounds of a mesh with the given counts."""
    v, e, f = n_vertices, n_edges, n_faces
    for _ in range(rounds):
        v, e, f = v + e, 2 * e + 3 * f, 4 * f
    return v


def rounds_needed(mesh: om.TriMesh, min_vertices: int, max_rounds: int = 8) -> int:
    """Fewest Loop rounds after which ``mesh`` has at least ``min_vertices`` vertices.

    Parameters
    ----------
    mesh : openmesh.TriMesh
    min_vertices : int
    max_rounds : int
        Upper bound (each round multiplies the size by about four).

    Returns
    -------
    int
        0 if the mesh is already dense enough.
    """
    return rounds_for_counts(mesh.n_vertices(), mesh.n_edges(), mesh.n_faces(),
                             min_vertices, max_rounds)


def rounds_for_counts(n_vertices: int, n_edges: int, n_faces: int, min_vertices: int,
                      max_rounds: int = 8) -> int:
    """:func:`rounds_needed` from the element counts alone."""
    for k in range(max_rounds + 1):
        if subdivided_counts(n_vertices, n_edges, n_faces, k) >= min_vertices:
            return k
    return max_rounds


def loop_subdivide(mesh: om.TriMesh, rounds: int) -> om.TriMesh:
    """Loop-subdivide ``mesh`` ``rounds`` times (libigl's ``loop``).

    Boundary edges follow the boundary rules of Loop's scheme, so open meshes stay
    open. Returns a new mesh; ``rounds == 0`` returns a copy.
    """
    return mesh_from_arrays(*loop_subdivide_arrays(*mesh_arrays(mesh), rounds))


def loop_levels(V: np.ndarray, F: np.ndarray, rounds: int
                ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every level of ``rounds`` Loop rounds, ``[(V1, F1), ..., (Vk, Fk)]``.

    One round at a time gives exactly what ``rounds`` rounds at once give (libigl
    iterates the same step), and keeps the levels for :func:`refine_edge_mask`.
    """
    out = []
    for _ in range(rounds):
        V, F = loop_subdivide_arrays(V, F, 1)
        out.append((V, F))
    return out


def refine_vertex_values(n_coarse: int, fine_edges: np.ndarray, values: np.ndarray
                         ) -> np.ndarray:
    """Per-vertex values after one Loop round: the old vertices keep theirs, each new
    (edge) vertex takes the mean of its edge's two ends, its only old neighbours.

    Parameters
    ----------
    n_coarse : int
    fine_edges : (k, 2) int array
        The edges of the subdivided mesh.
    values : (n_coarse,) float array

    Returns
    -------
    (n_fine,) float array
    """
    new, parents = _edge_vertex_parents(n_coarse, fine_edges)
    out = np.empty(int(fine_edges.max()) + 1 if len(fine_edges) else n_coarse)
    out[:n_coarse] = values
    out[new] = 0.5 * (values[parents[:, 0]] + values[parents[:, 1]])
    return out


def _edge_vertex_parents(n_coarse: int, fine_edges: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The new vertices of a Loop round, ascending, and the two old vertices each joins."""
    a, b = fine_edges[:, 0], fine_edges[:, 1]
    half = (a < n_coarse) != (b < n_coarse)  # one old vertex, one new one
    old = np.where(a < n_coarse, a, b)[half]
    new = np.where(a < n_coarse, b, a)[half]
    order = np.argsort(new, kind="stable")
    return new[order][::2], old[order].reshape(-1, 2)


def refine_edge_mask(coarse_edges: np.ndarray, n_coarse: int, fine_edges: np.ndarray,
                     mask: np.ndarray) -> np.ndarray:
    """The fine edges that halve the marked coarse edges, after one Loop round.

    A Loop round keeps the ``n_coarse`` old vertices first and adds one vertex per
    coarse edge ``(a, b)``, joined to ``a`` and ``b``: the only two old vertices among
    its neighbours. A marked coarse edge becomes its two halves.

    Parameters
    ----------
    coarse_edges : (m, 2) int array
    n_coarse : int
    fine_edges : (k, 2) int array
        The edges of the subdivided mesh.
    mask : (m,) bool array
        Marked coarse edges.

    Returns
    -------
    (k,) bool array
    """
    a, b = fine_edges[:, 0], fine_edges[:, 1]
    half = (a < n_coarse) != (b < n_coarse)  # one old vertex, one new one
    new = np.where(a < n_coarse, b, a)[half]
    new_sorted, parents = _edge_vertex_parents(n_coarse, fine_edges)
    lo, hi = parents.min(axis=1), parents.max(axis=1)
    ck = np.minimum(coarse_edges[:, 0], coarse_edges[:, 1]) * n_coarse + \
        np.maximum(coarse_edges[:, 0], coarse_edges[:, 1])
    co = np.argsort(ck)
    parent_edge = co[np.searchsorted(ck[co], lo * n_coarse + hi)]
    marked_new = np.zeros(int(fine_edges.max()) + 1, dtype=bool)
    marked_new[new_sorted] = mask[parent_edge]
    out = np.zeros(len(fine_edges), dtype=bool)
    out[np.flatnonzero(half)] = marked_new[new]
    return out


def loop_subdivide_arrays(V: np.ndarray, F: np.ndarray, rounds: int
                          ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`loop_subdivide` on ``(V, F)`` arrays; the original vertices come first."""
    if rounds > 0:
        import igl  # loaded only when a mesh is subdivided

        V, F = igl.loop(V, F, rounds)
    return np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
