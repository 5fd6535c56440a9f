"""Consistent and outward orientation of triangles, and vertex normals.

The surface normal decides which Voronoi pole of a vertex is inner and which outer
(paper, section 2), so it must point out of the solid. Two steps:

1. :func:`orient_consistently`: within each edge-connected component, flip the
   minority of triangles whose winding disagrees with their neighbours. Works on
   raw arrays, before OpenMesh sees the mesh (OpenMesh cannot even store two
   neighbours with clashing windings: it tears the mesh apart there).
2. :func:`orient_outward`: flip whole components that point inward. A closed
   component points outward when its signed volume is positive; an open one (a scan
   with holes) when its normals agree with the outward normals of the convex hull at
   the component's hull vertices. A component that is open and touches no hull
   vertex is left as it is, and reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voroskel.mesh import topology


@dataclass
class OrientationReport:
    """Counts found by :func:`orient_consistently`."""

    components: int
    flipped_faces: int
    nonorientable_components: int
    nonmanifold_edges: int
    boundary_edges: int


def extent(V: np.ndarray) -> np.ndarray:
    """``np.ptp(V, axis=0)``, the extent of points (n, 3) along each axis, column by column.

    The same values; numpy reduces the short rows of an (n, 3) array along axis 0
    several times slower than each column on its own.
    """
    V = np.asarray(V)
    if len(V) == 0:
        return np.ptp(V, axis=0)
    return np.array([np.ptp(V[:, k]) for k in range(V.shape[1])], dtype=V.dtype)


def bbox_diagonal(V: np.ndarray) -> float:
    """Length of the bounding-box diagonal of points (n, 3).

    The squares added one after another rather than by ``np.linalg.norm``, whose
    vector norm is a BLAS dot product: its processor-specific kernels round the same
    three numbers differently, and every noise level and tolerance is scaled by this.
    """
    e = extent(V)
    return float(np.sqrt(sum(float(x) * float(x) for x in e)))


def row_norms(a: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(a, axis=1)`` of an (n, k) float array, column by column.

    The same doubles for k < 8 (numpy adds the squares of a short row one after another,
    as here), five times faster: numpy reduces short rows slowly.
    """
    a = np.asarray(a)
    if a.ndim != 2 or not 0 < a.shape[1] < 8 or a.dtype.kind != "f":
        return np.linalg.norm(a, axis=1)
    s = a[:, 0] * a[:, 0]
    for c in range(1, a.shape[1]):
        s = s + a[:, c] * a[:, c]
    return np.sqrt(s)


def _halfedges(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tail, head and face of every halfedge (3 per triangle)."""
    tail = F.ravel()
    head = F[:, [1, 2, 0]].ravel()
    face = np.repeat(np.arange(len(F)), 3)
    return tail, head, face


def face_components(F: np.ndarray) -> np.ndarray:
    """Label of the edge-connected component of every triangle (m,) int."""
    n_faces = len(F)
    tail, head, face = _halfedges(F)
    key_lo, key_hi = np.minimum(tail, head), np.maximum(tail, head)
    order = np.lexsort((key_hi, key_lo))
    same = (key_lo[order][1:] == key_lo[order][:-1]) & (key_hi[order][1:] == key_hi[order][:-1])
    a, b = face[order][:-1][same], face[order][1:][same]
    return topology.connected_labels(np.stack([a, b], axis=1), n_faces)


def orient_consistently(F: np.ndarray) -> tuple[np.ndarray, OrientationReport]:
    """Flip triangles so that neighbours across every manifold edge agree.

    Parameters
    ----------
    F : (m, 3) int array

    Returns
    -------
    F : (m, 3) int array
        A copy with some rows reversed. In each component the orientation shared by
        most triangles is kept, so a consistently oriented input is returned unchanged.
    report : OrientationReport

    Notes
    -----
    The orientation problem is a connected-components problem on the "orientation
    double cover": node ``f`` means triangle f as given, node ``f + m`` means it
    flipped. Two triangles sharing an edge in opposite directions link ``f``–``g`` and
    ``f+m``–``g+m``; sharing it in the same direction links ``f``–``g+m`` and
    ``f+m``–``g``. A component whose ``f`` and ``f + m`` fall together is not
    orientable (a Möbius strip). Edges with more than two triangles link nothing.
    """
    F = np.asarray(F, dtype=np.int64)
    m = len(F)
    tail, head, face = _halfedges(F)
    key_lo, key_hi = np.minimum(tail, head), np.maximum(tail, head)
    order = np.lexsort((key_hi, key_lo))
    lo, hi = key_lo[order], key_hi[order]
    start = np.r_[True, (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])]
    group = np.cumsum(start) - 1
    count = np.bincount(group)
    boundary_edges = int((count == 1).sum())
    nonmanifold_edges = int((count > 2).sum())
    pair_first = np.flatnonzero(start & (count[group] == 2))
    h1, h2 = order[pair_first], order[pair_first + 1]
    f1, f2 = face[h1], face[h2]
    opposite = tail[h1] == head[h2]  # consistent winding
    a = f1
    b = np.where(opposite, f2, f2 + m)
    rows = np.concatenate([a, a + m])
    cols = np.concatenate([b, (b + m) % (2 * m)])
    label = topology.connected_labels(np.stack([rows, cols], axis=1), 2 * m)
    keep_label, flip_label = label[:m], label[m:]
    nonorientable = keep_label == flip_label
    n_labels = label.max() + 1
    votes = np.bincount(keep_label, minlength=n_labels)
    better = (votes[keep_label] > votes[flip_label]) | (
        (votes[keep_label] == votes[flip_label]) & (keep_label < flip_label)
    )
    flip = ~better & ~nonorientable
    out = F.copy()
    out[flip] = out[flip][:, ::-1]
    comp = face_components(F)
    n_comp = int(comp.max()) + 1 if m else 0
    bad_comps = len(np.unique(comp[nonorientable])) if nonorientable.any() else 0
    return out, OrientationReport(
        components=n_comp,
        flipped_faces=int(flip.sum()),
        nonorientable_components=bad_comps,
        nonmanifold_edges=nonmanifold_edges,
        boundary_edges=boundary_edges,
    )


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Area-weighted face normals (cross products, length twice the area), (m, 3)."""
    X, Y, Z = np.ascontiguousarray(np.asarray(V, dtype=np.float64).T)
    a, b, c = F[:, 0], F[:, 1], F[:, 2]
    ux, uy, uz = X[b] - X[a], Y[b] - Y[a], Z[b] - Z[a]
    vx, vy, vz = X[c] - X[a], Y[c] - Y[a], Z[c] - Z[a]
    out = np.empty((len(F), 3))
    # written out: np.cross on (m, 3) arrays is several times slower
    out[:, 0] = uy * vz - uz * vy
    out[:, 1] = uz * vx - ux * vz
    out[:, 2] = ux * vy - uy * vx
    return out


def vertex_normals(V: np.ndarray, F: np.ndarray,
                   face_normals_: np.ndarray | None = None) -> np.ndarray:
    """Unit area-weighted vertex normals (n, 3); follows the winding of ``F``.

    ``face_normals_`` are the area-weighted face normals (:func:`face_normals`) if
    already at hand.
    """
    fn = face_normals(V, F) if face_normals_ is None else face_normals_
    n = np.zeros((len(V), 3))
    for k in range(3):  # the three corners, not the vertices
        for c in range(3):
            n[:, c] += np.bincount(F[:, k], weights=fn[:, c], minlength=len(V))
    length = row_norms(n)
    return n / np.where(length > 0, length, 1.0)[:, None]


def orient_outward(
    V: np.ndarray,
    F: np.ndarray,
    hull_normals: np.ndarray,
    on_hull: np.ndarray,
    edge_faces: np.ndarray | None = None,
    components: np.ndarray | None = None,
    normals: np.ndarray | None = None,
) -> tuple[np.ndarray, int, int]:
    """Flip whole components so that their normals point out of the solid.

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
        Consistently oriented triangles (see :func:`orient_consistently`).
    hull_normals : (n, 3) float array
        Outward unit normal of the convex hull at hull vertices (ignored elsewhere).
    on_hull : (n,) bool array
        Vertices on the convex hull of the point set.
    edge_faces : (k, 2) int array, optional
        The two faces of every edge, -1 on the boundary (OpenMesh ``ef_indices``);
        saves finding the edges again.
    components : (m,) int array, optional
        The edge-connected component of every triangle, if known
        (:func:`voroskel.mesh.topology.face_components`).
    normals : (m, 3) float array, optional
        The area-weighted face normals (:func:`face_normals`), if at hand.

    Returns
    -------
    F : (m, 3) int array
        Reoriented copy (``F`` itself when nothing is flipped).
    flipped_components : int
    undecided_components : int
        Open components with no hull vertex: left as they were.
    """
    m = len(F)
    if edge_faces is not None:
        inner_e = (edge_faces >= 0).all(axis=1)
        if components is None:
            components = topology.face_components(edge_faces, m)
        open_face = np.zeros(m, dtype=bool)
        open_face[edge_faces[~inner_e].max(axis=1)] = True
    else:
        components = face_components(F) if components is None else components
        tail, head, face = _halfedges(F)
        lo, hi = np.minimum(tail, head), np.maximum(tail, head)
        _, inv, cnt = np.unique(lo * len(V) + hi, return_inverse=True, return_counts=True)
        open_face = np.zeros(m, dtype=bool)
        np.logical_or.at(open_face, face, cnt[inv] == 1)
    comp = components
    n_comp = int(comp.max()) + 1
    fn = face_normals(V, F) if normals is None else normals
    centroid = (V[F[:, 0]] + V[F[:, 1]] + V[F[:, 2]]) / 3.0
    # Signed volume of each component about its own centre (translation invariant
    # for closed components; for open ones only its sign is used, and only as fallback).
    ref = np.zeros((n_comp, 3))
    for c in range(3):
        ref[:, c] = np.bincount(comp, weights=centroid[:, c], minlength=n_comp)
    ref /= np.bincount(comp, minlength=n_comp)[:, None]
    volume = np.bincount(comp, weights=np.einsum("ij,ij->i", centroid - ref[comp], fn),
                         minlength=n_comp)
    # a component is open when one of its faces has a boundary edge
    is_open = np.bincount(comp, weights=open_face, minlength=n_comp) > 0
    # Hull vote: agreement of face normals with the hull's outward normal at corners
    # (only the triangles touching the hull take part)
    touch = np.flatnonzero(on_hull[F].any(axis=1))
    vote = np.zeros(n_comp)
    for k in range(3):
        v = F[touch, k]
        agree = np.einsum("ij,ij->i", fn[touch], hull_normals[v]) * on_hull[v]
        vote += np.bincount(comp[touch], weights=agree, minlength=n_comp)
    has_hull = np.bincount(comp[touch], minlength=n_comp) > 0
    flip_comp = np.where(is_open & has_hull, vote < 0, volume < 0)
    undecided = int((is_open & ~has_hull).sum())
    flip_comp &= ~(is_open & ~has_hull)
    flip = flip_comp[comp]
    if not flip.any():
        return F, 0, undecided
    out = F.copy()
    out[flip] = out[flip][:, ::-1]
    return out, int(flip_comp.sum()), undecided
