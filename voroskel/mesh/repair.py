"""Checking a raw triangle mesh and repairing what can be repaired without guessing.

See :func:`repair_mesh` for the rules, in the order they are applied; each repair is
counted in a :class:`MeshReport` and described in its ``warnings``.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from voroskel.errors import InputError, counted
from voroskel.mesh.adapters import check_arrays, mesh_from_arrays
from voroskel.mesh.cstreams import silenced_c_output
from voroskel.mesh.read import read_mesh_arrays
from voroskel.mesh.topology import EdgeTopology, check_clean, connected_labels, face_components
from voroskel.params import Params

if TYPE_CHECKING:
    import openmesh as om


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
    boundary_loops: int = 0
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


def repair_mesh(V: np.ndarray, F: np.ndarray, return_topology: bool = False,
                merge_tolerance: float = Params.merge_tolerance) -> Any:
    """Check a raw triangle mesh and repair what can be repaired without guessing.

    In order: refuse non-finite coordinates; merge vertices closer than
    ``merge_tolerance`` bounding-box diagonals (STL files store every triangle on
    its own, and duplicate points have no Voronoi cell of their own); drop triangles
    that repeat a vertex or have zero area (they have no normal), and triangles with
    the same three vertices as an earlier one; drop vertices no triangle uses; orient
    every component consistently (:func:`voroskel.mesh.orientation.orient_consistently`);
    drop the triangles a half-edge mesh cannot hold (a third triangle on an edge, a
    second fan at a vertex). Every repair is counted in the report and described in
    its ``warnings``. A mesh that needs none of this passes in one sweep of sorts
    (:func:`voroskel.mesh.topology.check_clean`); only a mesh that fails it takes the
    orientation and half-edge repairs.

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    return_topology : bool
        Also return the repaired mesh's :class:`voroskel.mesh.topology.EdgeTopology`.

    Returns
    -------
    V : (n, 3) float64 array
    F : (m, 3) int64 array
    report : MeshReport
    topology : EdgeTopology
        Only with ``return_topology``.

    Raises
    ------
    InputError
        If the coordinates are not finite or no triangle survives.
    """
    V, F = check_arrays(V, F, copy=False)
    report = MeshReport(input_vertices=len(V), input_faces=len(F))
    if len(F) == 0:
        raise InputError("the mesh has no triangles")
    finite = np.isfinite(V).all(axis=1)
    if not finite.all():
        bad = int((~finite).sum())
        raise InputError(f"{bad} {'vertex has' if bad == 1 else 'vertices have'} NaN or "
                         "infinite coordinates")
    V, F, merged = merge_close_vertices(V, F, merge_tolerance)
    if merged:
        report.merged_duplicate_vertices = merged
        report.warnings.append(f"merged {merged} duplicate vertices")
    F = _drop_degenerate_faces(V, F, report)
    topo = _clean_without_repeats(V, F)  # the usual mesh: nothing below changes it
    if topo is None:
        F = _drop_duplicate_faces(V, F, report)
        V, F = _drop_unreferenced(V, F, report)
        topo = check_clean(F, len(V))
    if topo is None:
        V, F = _orient_and_make_representable(V, F, report)
        # OpenMesh held all that is left: its edges are consistent and manifold
        topo = check_clean(F, len(V), fans=False)
        assert topo is not None, "OpenMesh holds only consistent, edge-manifold meshes"
    report.boundary_edges = topo.boundary_edges
    if topo.boundary_edges:
        report.boundary_loops = _boundary_loops(topo, len(V))
        report.warnings.append(open_mesh_warning(report.boundary_edges,
                                                 report.boundary_loops))
    comp = face_components(topo.edge_faces, len(F))
    topo = dataclasses.replace(topo, components=comp)
    report.components = int(comp.max()) + 1
    return (V, F, report, topo) if return_topology else (V, F, report)


def _boundary_loops(topo: EdgeTopology, n: int) -> int:
    """How many loops the boundary edges form (loops sharing a vertex count as one)."""
    rim = topo.edges[topo.edge_faces[:, 1] < 0]
    labels = connected_labels(rim, n)
    return len(np.unique(labels[rim[:, 0]]))


def open_mesh_warning(edges: int, loops: int) -> str:
    """The one line that says a mesh is open and what that does to the method."""
    return (f"open mesh: {counted(edges, 'boundary edge')} in {counted(loops, 'loop')}; "
            "a Voronoi cell reaches through a hole, so near the boundary inside and "
            "outside are not told apart: poles there (the outer skeleton's most) and the "
            "lines along the rims are unreliable")


def _drop_degenerate_faces(V: np.ndarray, F: np.ndarray, report: MeshReport) -> np.ndarray:
    """Triangles without a repeated vertex and with a non-zero area."""
    from voroskel.mesh.orientation import extent, face_normals

    a, b, c = F[:, 0], F[:, 1], F[:, 2]
    repeated = (a == b) | (b == c) | (c == a)
    n = face_normals(V, F)
    scale = float(extent(V).max())
    degenerate = repeated | (np.einsum("ij,ij->i", n, n) <= (scale * 1e-12) ** 4)
    if not degenerate.any():
        return F
    report.removed_degenerate_faces = int(degenerate.sum())
    report.warnings.append(f"removed {report.removed_degenerate_faces} zero-area triangles")
    if degenerate.all():
        raise InputError("every triangle of the mesh has zero area")
    return F[~degenerate]


def _clean_without_repeats(V: np.ndarray, F: np.ndarray) -> EdgeTopology | None:
    """:func:`check_clean`'s topology if the mesh needs no further repair, else None.

    That is: every vertex is used, the mesh is clean, and no triangle repeats another's
    vertices. In a clean mesh (no directed side twice) a repeated triangle can only be
    an opposite copy, which holds the three twins of the other: so the sort of
    :func:`_drop_duplicate_faces` is needed only when this check fails.
    """
    if not _referenced(len(V), F).all():
        return None
    topo = check_clean(F, len(V))
    if topo is None:
        return None
    across = topo.twin.reshape(-1, 3) // 3  # the face beyond each side (-1: none)
    if ((across[:, 0] == across[:, 1]) & (across[:, 1] == across[:, 2])
            & (across[:, 0] >= 0)).any():
        return None
    return topo


def _drop_duplicate_faces(V: np.ndarray, F: np.ndarray, report: MeshReport) -> np.ndarray:
    """Triangles whose vertex set no earlier triangle has."""
    a, b, c = F[:, 0], F[:, 1], F[:, 2]
    lo, hi = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
    Fs = np.stack([lo, a + b + c - lo - hi, hi], axis=1)  # each row sorted
    n = len(V)
    if n < 2**21:  # one int64 key per triangle
        key = (Fs[:, 0] << 42) | (Fs[:, 1] << 21) | Fs[:, 2]
        sk = np.sort(key)
        if not (sk[1:] == sk[:-1]).any():  # the usual case: no repeated triangle
            return F
        order = np.argsort(key, kind="stable")  # equal keys keep their file order
        sk = key[order]
        same = sk[1:] == sk[:-1]
    else:
        order = np.lexsort(Fs.T[::-1])
        sk = Fs[order]
        same = (sk[1:] == sk[:-1]).all(axis=1)
    if not same.any():
        return F
    keep = np.ones(len(F), dtype=bool)
    keep[order[1:][same]] = False  # every later copy of a key
    report.removed_duplicate_faces = int((~keep).sum())
    report.warnings.append(
        f"removed {counted(report.removed_duplicate_faces, 'triangle')} that repeat another's "
        "vertices")
    return F[keep]


def _referenced(n: int, F: np.ndarray) -> np.ndarray:
    """(n,) bool: the vertices some triangle uses."""
    used = np.zeros(n, dtype=bool)
    used[F.ravel()] = True
    return used


def _drop_unreferenced(V: np.ndarray, F: np.ndarray, report: MeshReport
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The vertices some triangle uses, renumbered in order."""
    used = _referenced(len(V), F)
    if used.all():
        return V, F
    gone = int((~used).sum())
    report.removed_unreferenced_vertices += gone
    if report.removed_unreferenced_vertices == gone:
        report.warnings.append(
            f"removed {counted(gone, 'vertex', 'vertices')} that no triangle uses")
    remap = np.cumsum(used) - 1
    return V[used], remap[F]


def _orient_and_make_representable(V: np.ndarray, F: np.ndarray, report: MeshReport
                                   ) -> tuple[np.ndarray, np.ndarray]:
    """Orient every component consistently; drop what a half-edge mesh cannot hold."""
    from voroskel.mesh.orientation import orient_consistently

    F, orient = orient_consistently(F)
    report.flipped_faces = orient.flipped_faces
    report.nonorientable_components = orient.nonorientable_components
    report.nonmanifold_edges = orient.nonmanifold_edges
    if orient.flipped_faces:
        report.warnings.append(
            f"flipped {counted(orient.flipped_faces, 'triangle')} to orient their components "
            "consistently"
        )
    if orient.nonorientable_components:
        report.warnings.append(
            f"{counted(orient.nonorientable_components, 'component')} not orientable "
            "(their normals are unreliable)"
        )
    if orient.nonmanifold_edges:
        report.warnings.append(f"{counted(orient.nonmanifold_edges, 'edge')} shared by more "
                               "than two triangles (non-manifold)")
    F, dropped = _halfedge_representable(V, F)
    if dropped:
        report.removed_nonmanifold_faces = dropped
        report.warnings.append(
            f"removed {counted(dropped, 'triangle')} at non-manifold edges or vertices (a "
            "half-edge mesh cannot hold them)"
        )
        V, F = _drop_unreferenced(V, F, report)
    return V, F


def merge_close_vertices(
    V: np.ndarray, F: np.ndarray, tolerance: float = Params.merge_tolerance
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
    from voroskel.mesh.orientation import bbox_diagonal

    diag = bbox_diagonal(V)
    radius = tolerance * diag
    n = len(V)
    # two points that close are also that close in x, and so is every point between
    # them in x order: only points in such runs can merge (usually none at all)
    idx = np.arange(n)
    for axis in range(3):  # the same holds in y among those, then in z
        order = idx[np.argsort(V[idx, axis])]
        run = np.diff(V[order, axis]) <= radius
        if not run.any():
            return V, F, 0
        cand = np.zeros(n, dtype=bool)
        cand[order[:-1][run]] = cand[order[1:][run]] = True
        idx = np.flatnonzero(cand)
    # scipy takes a quarter of a second to import: only for meshes with candidates left
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = idx[cKDTree(V[idx]).query_pairs(radius, output_type="ndarray")]
    if len(pairs) == 0:
        return V, F, 0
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
    import openmesh as om

    with silenced_c_output():
        mesh = om.TriMesh(np.ascontiguousarray(V), np.ascontiguousarray(F, dtype=np.int32))
    if mesh.n_faces() == len(F):
        return F, 0
    kept = mesh.fv_indices().astype(np.int64)
    row = np.dtype((np.void, F.dtype.itemsize * 3))
    ok = np.isin(np.ascontiguousarray(F).view(row).ravel(),
                 np.ascontiguousarray(kept).view(row).ravel())
    return F[ok], int(len(F) - mesh.n_faces())
