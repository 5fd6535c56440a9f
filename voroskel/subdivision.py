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

from voroskel.io.adapters import mesh_arrays, mesh_from_arrays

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


def loop_subdivide_arrays(V: np.ndarray, F: np.ndarray, rounds: int
                          ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`loop_subdivide` on ``(V, F)`` arrays; the original vertices come first."""
    if rounds > 0:
        import igl  # loaded only when a mesh is subdivided

        V, F = igl.loop(V, F, rounds)
    return np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
