"""Closest points on the triangles of a mesh, near given vertices.

A feature line's points start at mesh vertices and move by at most an edge or so
(:mod:`voroskel.lines.subedge`); they are put back on the surface by the closest point
on the triangles around their vertex (its own and its neighbours'), which keeps each
point on its own sheet of a thin part, where the closest point of the whole mesh could
lie on the other.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def closest_on_triangles(P: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Closest points of triangles ``ABC`` to points ``P``, row by row.

    The projection on the plane when it falls inside, else the closest point of the
    three sides (a degenerate triangle has only sides).

    Parameters
    ----------
    P, A, B, C : (k, 3) float arrays

    Returns
    -------
    bary : (k, 3) float array
        Barycentric coordinates of the closest points (non-negative, summing to 1).
    d2 : (k,) float array
        Squared distances.
    """
    ab, ac, ap = B - A, C - A, P - A
    d00 = np.einsum("ij,ij->i", ab, ab)
    d01 = np.einsum("ij,ij->i", ab, ac)
    d11 = np.einsum("ij,ij->i", ac, ac)
    d20 = np.einsum("ij,ij->i", ap, ab)
    d21 = np.einsum("ij,ij->i", ap, ac)
    den = d00 * d11 - d01 * d01
    ok = den > 1e-300 * np.maximum(d00 * d11, 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(ok, (d11 * d20 - d01 * d21) / den, -1.0)
        w = np.where(ok, (d00 * d21 - d01 * d20) / den, -1.0)
    u = 1.0 - v - w
    inside = ok & (u >= 0) & (v >= 0) & (w >= 0)
    bary = np.stack([u, v, w], axis=1)
    best = np.full(len(P), np.inf)
    out = np.zeros((len(P), 3))
    if inside.any():
        q = A[inside] + v[inside, None] * ab[inside] + w[inside, None] * ac[inside]
        best[inside] = np.einsum("ij,ij->i", P[inside] - q, P[inside] - q)
        out[inside] = bary[inside]
    rest = np.flatnonzero(~inside)
    if len(rest):
        corners = (A[rest], B[rest], C[rest])
        for a, b in ((0, 1), (1, 2), (2, 0)):
            s0, s1 = corners[a], corners[b]
            d = s1 - s0
            dd = np.einsum("ij,ij->i", d, d)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(dd > 0, np.einsum("ij,ij->i", P[rest] - s0, d) / dd, 0.0)
            t = np.clip(t, 0.0, 1.0)
            q = s0 + t[:, None] * d
            dist = np.einsum("ij,ij->i", P[rest] - q, P[rest] - q)
            better = dist < best[rest]
            rb = rest[better]
            best[rb] = dist[better]
            out[rb] = 0.0
            out[rb, a] = 1.0 - t[better]
            out[rb, b] = t[better]
    return out, best


def vertex_faces(F: np.ndarray, n: int) -> sp.csr_matrix:
    """(n, f) incidence of vertices and the triangles they are a corner of."""
    f = len(F)
    rows = np.asarray(F, dtype=np.int64).ravel()
    cols = np.repeat(np.arange(f), 3)
    return sp.csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n, f))


def project_near(Q: np.ndarray, vertex: np.ndarray, V: np.ndarray, F: np.ndarray,
                 ring: sp.csr_matrix, incidence: sp.csr_matrix | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest points of ``Q`` on the triangles around their vertices.

    The candidates of a point are the triangles of its vertex and of that vertex's
    neighbour nearest to the point: a point moved by at most about an edge from its
    vertex lies over one of them (and on a thin part they are the vertex's own sheet).

    Parameters
    ----------
    Q : (k, 3) float array
        Points to place.
    vertex : (k,) int array
        The mesh vertex each point belongs to.
    V, F : arrays
        The mesh.
    ring : (n, n) sparse matrix
        Vertex adjacency (any non-zero is a neighbour; the diagonal may be set).
    incidence : (n, f) sparse matrix, optional
        :func:`vertex_faces` of the mesh (built when not given).

    Returns
    -------
    faces : (k,) int array
        -1 for a point whose vertex has no triangle (it stays where it is).
    bary : (k, 3) float array
    points : (k, 3) float array
        The closest points, ``bary`` combinations of the corners of ``faces``.
    """
    k = len(Q)
    if k == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3))
    n = len(V)
    F = np.asarray(F, dtype=np.int64)
    vf = incidence if incidence is not None else vertex_faces(F, n)
    # the neighbour of each vertex nearest to its point (the vertex itself if nearer)
    rows = ring[vertex].tocsr()
    count = np.diff(rows.indptr)
    owner = np.repeat(np.arange(k), count)
    d = np.einsum("ij,ij->i", V[rows.indices] - Q[owner], V[rows.indices] - Q[owner])
    nearest = vertex.copy()
    if len(d):
        starts = rows.indptr[:-1][count > 0]
        low = np.minimum.reduceat(d, starts)
        hit = np.flatnonzero(d == np.repeat(low, count[count > 0]))
        first = hit[np.r_[True, owner[hit][1:] != owner[hit][:-1]]]
        nearest[owner[first]] = rows.indices[first]
    # and the second nearest
    second = vertex.copy()
    if len(d):
        d2n = d.copy()
        d2n[first] = np.inf
        low2 = np.minimum.reduceat(d2n, starts)
        hit2 = np.flatnonzero(d2n == np.repeat(low2, count[count > 0]))
        first2 = hit2[np.r_[True, owner[hit2][1:] != owner[hit2][:-1]]]
        ok = np.isfinite(d2n[first2])
        second[owner[first2[ok]]] = rows.indices[first2[ok]]
    pick_rows = sp.csr_matrix((np.ones(3 * k, dtype=np.int8),
                               (np.tile(np.arange(k), 3), np.r_[vertex, nearest, second])),
                              shape=(k, n))
    cand = (pick_rows @ vf).tocsr()  # rows in order, each row's triangles once
    cand.sort_indices()
    count = np.diff(cand.indptr)
    row = np.repeat(np.arange(k), count)
    face = cand.indices.astype(np.int64)
    tri = F[face]
    bary, d2 = closest_on_triangles(Q[row], V[tri[:, 0]], V[tri[:, 1]], V[tri[:, 2]])
    out_face = np.full(k, -1, dtype=np.int64)
    out_bary = np.zeros((k, 3))
    if len(d2):
        # the nearest candidate of each point (ties: the lowest triangle)
        has = count > 0
        low = np.minimum.reduceat(d2, cand.indptr[:-1][has])
        hit = np.flatnonzero(d2 <= np.repeat(low, count[has]))
        pick = hit[np.r_[True, row[hit][1:] != row[hit][:-1]]]
        out_face[row[pick]], out_bary[row[pick]] = face[pick], bary[pick]
    missing = out_face < 0
    points = np.einsum("kj,kjd->kd", out_bary, V[F[np.maximum(out_face, 0)]])
    points[missing] = Q[missing]
    return out_face, out_bary, points
