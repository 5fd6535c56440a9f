"""Clean feature curves: one edge wide, short gaps closed, short fragments dropped.

A detector marks feature *edges* of a mesh; on real data they come as bands two or
three edges wide, ladders, broken chains and specks. These functions turn such a
labelling into curves a user can draw and export. They are not part of the paper's
method (which draws the kept edges as they are) and run only where asked.

Conventions
-----------
* Inputs are the mesh arrays (``V`` (n, 3), ``F`` (f, 3), ``edges`` (m, 2) and
  ``edge_faces`` (m, 2), -1 on the boundary: :class:`voroskel.pipeline.Topology`) and a
  bool mask per edge; every function returns a new mask of the same edges.
* **Thinning** (:func:`thin`) works on the feature *vertices* (the ends of marked
  edges), after Rössl, Kobbelt and Seidel's morphological skeleton on triangle meshes
  (2000): a feature vertex on the rim of its region whose marked neighbours form one
  arc around it can go without changing the region's topology; such vertices are
  removed, weakest first (by ``strength``, else by closeness to the rim), in rounds of
  non-adjacent ones, until none is left. Curve ends (one marked neighbour) stay. The
  curve is then the mesh edges between the remaining vertices, minus the longest edge
  of every triangle whose three edges remain.
* **Gap closing** (:func:`close_gaps`): a curve end is joined to a feature vertex of
  another curve (or to the other end of its own, closing a loop) at most ``max_gap``
  local edge lengths away and ahead of it (within 60 degrees of its last edge), by a
  walk along mesh edges, each step to the neighbour nearest the target.
* **Fragments** (:func:`drop_short`): connected sets of marked edges shorter in total
  than ``min_length`` are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from voroskel.errors import InputError


@dataclass(frozen=True)
class CurveParams:
    """The fixed parameters of :func:`clean_curves`, in local edge lengths.

    Attributes
    ----------
    max_gap : float
        Largest gap to close, in mean edge lengths.
    min_length : float
        Shortest curve to keep, in mean edge lengths.
    """

    max_gap: float = 4.0
    min_length: float = 8.0


def _adjacency(edges: np.ndarray, n: int) -> sp.csr_matrix:
    a = sp.coo_matrix((np.ones(len(edges), dtype=np.int8), (edges[:, 0], edges[:, 1])),
                      shape=(n, n)).tocsr()
    return (a + a.T).tocsr()


def _marked_vertices(edges: np.ndarray, mask: np.ndarray, n: int) -> np.ndarray:
    on = np.zeros(n, dtype=bool)
    on[edges[mask].ravel()] = True
    return on


def _arc_changes(F: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray,
                 label: np.ndarray) -> np.ndarray:
    """How often the label changes going once around each vertex's ring of neighbours.

    Each triangle at ``v`` gives two consecutive ring neighbours ``(a, b)``; on the
    boundary the ring is open and the outside counts as unmarked.
    """
    n = len(label)
    change = np.zeros(n, dtype=np.int64)
    for k in range(3):  # the three corners of every triangle
        v, a, b = F[:, k], F[:, (k + 1) % 3], F[:, (k + 2) % 3]
        change += np.bincount(v, weights=label[a] != label[b], minlength=n).astype(np.int64)
    boundary = (edge_faces < 0).any(axis=1)
    be = edges[boundary]
    for i, j in ((0, 1), (1, 0)):
        change += np.bincount(be[:, i], weights=label[be[:, j]], minlength=n).astype(np.int64)
    return change


def thin(mask: np.ndarray, V: np.ndarray, F: np.ndarray, edges: np.ndarray,
         edge_faces: np.ndarray, strength: np.ndarray | None = None,
         max_rounds: int = 64) -> np.ndarray:
    """One-edge-wide curves from a band of marked edges (see the module conventions).

    Parameters
    ----------
    mask : (m,) bool array
        Marked edges.
    V, F, edges, edge_faces : arrays
        The mesh.
    strength : (n,) float array, optional
        How feature-like each vertex is; the weakest rim vertices go first, so the
        curve follows the strongest ones. By default the number of marked neighbours
        (vertices deep in a band are kept).
    max_rounds : int
        Upper bound on the removal rounds (each removes a layer of the band).

    Returns
    -------
    (m,) bool array
    """
    n = len(V)
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return mask.copy()
    adj = _adjacency(edges, n)
    label = _marked_vertices(edges, mask, n)
    if strength is None:
        strength = np.asarray(adj @ label.astype(np.float64)).ravel()
    # ties by index, so the order is total and the result deterministic
    rank = np.empty(n, dtype=np.int64)
    rank[np.lexsort((np.arange(n), strength))] = np.arange(n)
    for _ in range(max_rounds):
        marked_nb = np.asarray(adj @ label.astype(np.int64)).ravel()
        change = _arc_changes(F, edges, edge_faces, label)
        removable = label & (change == 2) & (marked_nb >= 2)
        if not removable.any():
            break
        # remove only candidates weaker than every candidate neighbour: no two
        # neighbours go in one round, so each removal keeps the topology
        cand_rank = np.where(removable, rank, n)
        nb_min = _neighbour_min(adj, cand_rank)
        go = removable & (rank < nb_min)
        label = label & ~go
    keep = label[edges[:, 0]] & label[edges[:, 1]]
    return _drop_triangle_chords(keep, V, F, edges, edge_faces)


def _neighbour_min(adj: sp.csr_matrix, value: np.ndarray) -> np.ndarray:
    """The smallest ``value`` among each vertex's neighbours (``len(value)`` if none)."""
    n = len(value)
    out = np.full(n, n, dtype=np.int64)
    rows = np.repeat(np.arange(n), np.diff(adj.indptr))
    np.minimum.at(out, rows, value[adj.indices])
    return out


def _drop_triangle_chords(keep: np.ndarray, V: np.ndarray, F: np.ndarray, edges: np.ndarray,
                          edge_faces: np.ndarray) -> np.ndarray:
    """Remove the longest edge of every triangle whose three edges are all kept."""
    n = len(V)
    key = np.minimum(edges[:, 0], edges[:, 1]) * n + np.maximum(edges[:, 0], edges[:, 1])
    order = np.argsort(key)
    side = np.stack([F, np.roll(F, -1, axis=1)], axis=2)  # (f, 3, 2) sides
    sk = (side.min(axis=2) * n + side.max(axis=2)).ravel()
    face_edge = order[np.searchsorted(key[order], sk)].reshape(-1, 3)
    full = keep[face_edge].all(axis=1)
    if not full.any():
        return keep
    fe = face_edge[full]
    length = np.linalg.norm(V[edges[fe, 0]] - V[edges[fe, 1]], axis=2)
    out = keep.copy()
    out[fe[np.arange(len(fe)), np.argmax(length, axis=1)]] = False
    return out


def drop_short(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, min_length: float
               ) -> np.ndarray:
    """Marked edges whose connected set of marked edges is at least ``min_length`` long."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return mask.copy()
    n = len(V)
    e = edges[mask]
    _, label = connected_components(_adjacency(e, n), directed=False)
    length = np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
    total = np.bincount(label[e[:, 0]], weights=length, minlength=label.max() + 1)
    out = np.zeros_like(mask)
    out[np.flatnonzero(mask)[total[label[e[:, 0]]] >= min_length]] = True
    return out


def close_gaps(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, max_gap: float,
               max_steps: int | None = None) -> np.ndarray:
    """Join curve ends to the curves ahead of them (see the module conventions).

    Parameters
    ----------
    mask : (m,) bool array
    V, edges : arrays
    max_gap : float
        Largest straight-line gap to close (mesh units).
    max_steps : int, optional
        Longest walk along mesh edges (default: ``2 max_gap / h`` + 2, ``h`` the mean
        edge length).

    Returns
    -------
    (m,) bool array
        ``mask`` with the edges of the closing walks added.
    """
    from scipy.spatial import cKDTree

    mask = np.asarray(mask, dtype=bool)
    n = len(V)
    if not mask.any():
        return mask.copy()
    e = edges[mask]
    deg = np.bincount(e.ravel(), minlength=n)
    ends = np.flatnonzero(deg == 1)
    if len(ends) == 0:
        return mask.copy()
    h = float(np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1).mean())
    steps = max_steps if max_steps is not None else int(np.ceil(2 * max_gap / h)) + 2
    _, comp = connected_components(_adjacency(e, n), directed=False)
    comp_edges = np.bincount(comp[e[:, 0]], minlength=comp.max() + 1)
    # the last edge of each end gives the direction it points in
    inc = np.concatenate([e, e[:, ::-1]])
    inc = inc[deg[inc[:, 0]] == 1]
    prev = np.zeros(n, dtype=np.int64)
    prev[inc[:, 0]] = inc[:, 1]
    feature = np.flatnonzero(deg > 0)
    pairs = cKDTree(V[ends]).sparse_distance_matrix(cKDTree(V[feature]), max_gap,
                                                    output_type="ndarray")
    a, b, dist = ends[pairs["i"]], feature[pairs["j"]], pairs["v"]
    ahead = V[a] - V[prev[a]]
    gap = V[b] - V[a]
    cos = np.einsum("ij,ij->i", ahead, gap) / np.maximum(
        np.linalg.norm(ahead, axis=1) * np.linalg.norm(gap, axis=1), 1e-300)
    other = comp[a] != comp[b]
    own_loop = (comp[a] == comp[b]) & (deg[b] == 1) & (comp_edges[comp[a]] >= 2 * steps)
    ok = (dist > 0) & (cos > 0.5) & (other | own_loop) & (b != prev[a])
    if not ok.any():
        return mask.copy()
    a, b, dist = a[ok], b[ok], dist[ok]
    best = np.lexsort((b, dist, a))  # per end the nearest target
    first = np.r_[True, a[best][1:] != a[best][:-1]]
    a, b = a[best][first], b[best][first]
    return mask | _walk_edges(a, b, V, edges, steps)


def _walk_edges(a: np.ndarray, b: np.ndarray, V: np.ndarray, edges: np.ndarray,
                steps: int) -> np.ndarray:
    """Edges of greedy walks from ``a`` to ``b`` (each step: the neighbour nearest the
    target); walks that do not arrive within ``steps`` add nothing."""
    n = len(V)
    adj = _adjacency(edges, n)
    deg = np.diff(adj.indptr)
    width = int(deg.max())
    # neighbours padded to a rectangle (pad: the vertex itself)
    nb = np.repeat(np.arange(n)[:, None], width, axis=1)
    col = np.arange(len(adj.indices)) - np.repeat(adj.indptr[:-1], deg)
    nb[np.repeat(np.arange(n), deg), col] = adj.indices
    cur = a.copy()
    path_a, path_b = [], []
    for _ in range(steps):
        cand = nb[cur]  # (k, width)
        d = np.linalg.norm(V[cand] - V[b][:, None, :], axis=2)
        nxt = cand[np.arange(len(cur)), np.argmin(d, axis=1)]
        moving = cur != b
        path_a.append(np.where(moving, cur, -1))
        path_b.append(np.where(moving, nxt, -1))
        cur = np.where(moving, nxt, cur)
    arrived = cur == b
    pa = np.stack(path_a, axis=1)[arrived].ravel()
    pb = np.stack(path_b, axis=1)[arrived].ravel()
    step = (pa >= 0) & (pa != pb)
    key = np.minimum(edges[:, 0], edges[:, 1]) * n + np.maximum(edges[:, 0], edges[:, 1])
    order = np.argsort(key)
    want = np.minimum(pa[step], pb[step]) * n + np.maximum(pa[step], pb[step])
    out = np.zeros(len(edges), dtype=bool)
    if len(want):
        out[order[np.searchsorted(key[order], want)]] = True
    return out


def clean_curves(mask: np.ndarray, V: np.ndarray, F: np.ndarray, edges: np.ndarray,
                 edge_faces: np.ndarray, strength: np.ndarray | None = None,
                 params: CurveParams | None = None) -> np.ndarray:
    """Thin, close gaps, thin again and drop short fragments: clean one-edge curves.

    Parameters
    ----------
    mask : (m,) bool array
    V, F, edges, edge_faces : arrays
        The mesh.
    strength : (n,) float array, optional
        See :func:`thin`.
    params : CurveParams, optional

    Returns
    -------
    (m,) bool array

    Raises
    ------
    InputError
        If the mask does not have one value per edge.
    """
    p = params or CurveParams()
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != (len(edges),):
        raise InputError(f"mask: {mask.shape[0] if mask.ndim else 0} values for "
                         f"{len(edges)} edges")
    h = float(np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1).mean())
    out = thin(mask, V, F, edges, edge_faces, strength)
    out = close_gaps(out, V, edges, p.max_gap * h)
    out = thin(out, V, F, edges, edge_faces, strength)
    return drop_short(out, V, edges, p.min_length * h)
