"""Checking a raw triangle mesh and repairing what can be repaired without guessing.

See :func:`repair_mesh` for the rules, in the order they are applied; each repair is
counted in a :class:`MeshReport` and described in its ``warnings``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import openmesh as om

from voroskel.cstreams import silenced_c_output
from voroskel.errors import InputError
from voroskel.io.adapters import check_arrays, mesh_from_arrays
from voroskel.io.read import read_mesh_arrays


@dataclass
class MeshReport:
    """What :func:`repair_mesh` found and repaired, for the summary and as warnings."""

    input_vertices: int = 0
    input_faces: int = 0
    merged_duplicate_vertices: int = 0
    removed_unreferenced_vertices: int = 0
    removed_degenerate_faces: int = 0
    removed_duplicate_faces: int = 0
    removed_nonmanifold_faces: int = 0
    components: int = 0
    boundary_edges: int = 0
    nonmanifold_edges: int = 0
    flipped_faces: int = 0
    flipped_components: int = 0
    nonorientable_components: int = 0
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able copy."""
        return dict(self.__dict__)


def load_mesh(path: str | os.PathLike[str]) -> om.TriMesh:
    """Read a mesh file, repair it (:func:`repair_mesh`) and return an OpenMesh ``TriMesh``.

    Raises
    ------
    MeshReadError, InputError
        If the file cannot be read or the mesh cannot be repaired.
    """
    V, F, _ = repair_mesh(*read_mesh_arrays(path))
    return mesh_from_arrays(V, F)


def repair_mesh(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, MeshReport]:
    """Check a raw triangle mesh and repair what can be repaired without guessing.

    In order: refuse non-finite coordinates; merge vertices closer than
    :data:`MERGE_TOLERANCE` bounding-box diagonals (STL files store every triangle on
    its own, and duplicate points have no Voronoi cell of their own); drop triangles
    that repeat a vertex or have zero area (they have no normal), and triangles with
    the same three vertices as an earlier one; drop vertices no triangle uses; orient
    every component consistently (:func:`voroskel.orientation.orient_consistently`);
    drop the triangles a half-edge mesh cannot hold (a third triangle on an edge, a
    second fan at a vertex). Every repair is counted in the report and described in
    its ``warnings``.

    Returns
    -------
    V : (n, 3) float64 array
    F : (m, 3) int64 array
    report : MeshReport

    Raises
    ------
    InputError
        If the coordinates are not finite or no triangle survives.
    """
    from voroskel.orientation import orient_consistently

    V, F = check_arrays(V, F)
    report = MeshReport(input_vertices=len(V), input_faces=len(F))
    if len(F) == 0:
        raise InputError("the mesh has no triangles")
    if not np.isfinite(V).all():
        bad = int((~np.isfinite(V).all(axis=1)).sum())
        raise InputError(f"{bad} vertices have NaN or infinite coordinates")
    V, F, merged = merge_close_vertices(V, F)
    if merged:
        report.merged_duplicate_vertices = merged
        report.warnings.append(f"merged {merged} duplicate vertices")
    repeated = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    area2 = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    scale = float(np.ptp(V, axis=0).max())
    degenerate = repeated | (area2 <= (scale * 1e-12) ** 2)
    if degenerate.any():
        F = F[~degenerate]
        report.removed_degenerate_faces = int(degenerate.sum())
        report.warnings.append(f"removed {report.removed_degenerate_faces} zero-area triangles")
        if len(F) == 0:
            raise InputError("every triangle of the mesh has zero area")
    Fs = np.sort(F, axis=1)
    if len(V) < 2**21:  # one int64 key per triangle: far faster than unique rows
        _, first = np.unique((Fs[:, 0] << 42) | (Fs[:, 1] << 21) | Fs[:, 2], return_index=True)
    else:
        _, first = np.unique(Fs, axis=0, return_index=True)
    if len(first) < len(F):
        report.removed_duplicate_faces = len(F) - len(first)
        report.warnings.append(
            f"removed {report.removed_duplicate_faces} triangles that repeat another's vertices"
        )
        F = F[np.sort(first)]
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    if not used.all():
        report.removed_unreferenced_vertices = int((~used).sum())
        report.warnings.append(
            f"removed {report.removed_unreferenced_vertices} vertices that no triangle uses"
        )
        remap = np.cumsum(used) - 1
        V, F = V[used], remap[F]
    F, orient = orient_consistently(F)
    report.components = orient.components
    report.flipped_faces = orient.flipped_faces
    report.nonorientable_components = orient.nonorientable_components
    report.nonmanifold_edges = orient.nonmanifold_edges
    report.boundary_edges = orient.boundary_edges
    if orient.flipped_faces:
        report.warnings.append(
            f"flipped {orient.flipped_faces} triangles to orient their components consistently"
        )
    if orient.nonorientable_components:
        report.warnings.append(
            f"{orient.nonorientable_components} components are not orientable; their "
            "normals are unreliable"
        )
    if orient.nonmanifold_edges:
        report.warnings.append(f"{orient.nonmanifold_edges} edges are shared by more than two "
                               "triangles (non-manifold)")
    F, dropped = _halfedge_representable(V, F)
    if dropped:
        report.removed_nonmanifold_faces = dropped
        report.boundary_edges = orient_consistently(F)[1].boundary_edges
        report.warnings.append(
            f"removed {dropped} triangles at non-manifold edges or vertices (a half-edge "
            "mesh cannot hold them)"
        )
        used = np.zeros(len(V), dtype=bool)
        used[F.ravel()] = True
        if not used.all():
            report.removed_unreferenced_vertices += int((~used).sum())
            remap = np.cumsum(used) - 1
            V, F = V[used], remap[F]
    return V, F, report


#: Vertices closer than this fraction of the bounding-box diagonal are one vertex.
MERGE_TOLERANCE = 1e-12


def merge_close_vertices(
    V: np.ndarray, F: np.ndarray, tolerance: float = MERGE_TOLERANCE
) -> tuple[np.ndarray, np.ndarray, int]:
    """Merge vertices closer than ``tolerance`` bounding-box diagonals.

    Exact duplicates (STL files repeat every vertex of every triangle) and near ones
    left by CAD exports would be separate Delaunay points a hair apart, with
    meaningless Voronoi cells. Each group keeps the position of its first vertex, and
    the vertex order of first occurrences is kept.

    Returns
    -------
    V, F : arrays
    merged : int
        Number of vertices removed.
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    pairs = cKDTree(V).query_pairs(tolerance * diag, output_type="ndarray")
    if len(pairs) == 0:
        return V, F, 0
    n = len(V)
    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(g, directed=False)
    first = np.full(label.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n))
    keep = np.zeros(n, dtype=bool)
    keep[first] = True
    new_index = np.cumsum(keep) - 1
    rep = new_index[first[label]]
    return V[keep], rep[F], int(n - keep.sum())


def _halfedge_representable(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, int]:
    """Triangles that OpenMesh accepts, in order, and how many it refused.

    OpenMesh refuses (with a message on stderr) a triangle that would make an edge
    or a vertex non-manifold; we drop it explicitly, and report it, rather than let
    the half-edge mesh silently differ from the arrays.
    """
    with silenced_c_output():
        mesh = om.TriMesh(np.ascontiguousarray(V), np.ascontiguousarray(F, dtype=np.int32))
    if mesh.n_faces() == len(F):
        return F, 0
    kept = mesh.fv_indices().astype(np.int64)
    row = np.dtype((np.void, F.dtype.itemsize * 3))
    ok = np.isin(np.ascontiguousarray(F).view(row).ravel(),
                 np.ascontiguousarray(kept).view(row).ravel())
    return F[ok], int(len(F) - mesh.n_faces())
