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

Chain clean-up for a detector that has a *band* of plausible vertices and a cost per
edge (the robust crease detector, :mod:`voroskel.creases`); all of them are vectorized
over the chains, looping only over rounds of a walk or a search:

* **Bridging** (:func:`bridge_gaps`): the cheapest path (by the given edge costs, at
  most ``max_cost``) through the band from every chain end, and every isolated kept
  vertex, to the nearest kept vertex ahead of it (within 60 degrees of its last edge;
  for an isolated vertex, of its ``along`` direction either way) that is on another
  chain, or that is the other end of its own chain (a loop closing: then farther
  than 1.5 median edge lengths). Unlike :func:`close_gaps` it may only pass through
  the band and it follows the costs, not the straight line.
* **Triangles** (:func:`break_triangles`): the costliest edge of every triangle whose
  three edges are marked goes.
* **Short cycles** (:func:`break_short_cycles`): a minimum spanning forest of the
  marked edges (by cost) breaks every cycle; an edge it left out comes back when its
  end points are more than ``max_edges`` forest edges apart (a real closed curve).
* **Spurs** (:func:`prune_spurs`): a branch from a curve end to the first junction
  (three or more marked edges) is removed when it is at most ``max_length`` long, in
  ``rounds`` rounds (removing one spur can expose another).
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


def within(V: np.ndarray, marked: np.ndarray, radius: float) -> np.ndarray:
    """The vertices at most ``radius`` from a ``marked`` one (the marked ones included).

    Parameters
    ----------
    V : (n, 3) float array
    marked : (n,) bool array
    radius : float

    Returns
    -------
    (n,) bool array
    """
    from scipy.spatial import cKDTree

    if not marked.any():
        return np.zeros(len(V), dtype=bool)
    d, _ = cKDTree(V[marked]).query(V, distance_upper_bound=radius)
    return np.isfinite(d)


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


def _edge_graph(edges: np.ndarray, keep: np.ndarray, weight: np.ndarray, n: int
                ) -> sp.csr_matrix:
    """Symmetric (n, n) graph of the edges ``keep`` with their weights."""
    e, w = edges[keep], weight[keep]
    g = sp.coo_matrix((np.concatenate([w, w]), (np.concatenate([e[:, 0], e[:, 1]]),
                                                np.concatenate([e[:, 1], e[:, 0]]))),
                      shape=(n, n))
    return g.tocsr()


def _edge_ids(edges: np.ndarray, n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows of ``edges`` joining ``a[k]`` and ``b[k]`` (either way; every pair an edge)."""
    key = np.minimum(edges[:, 0], edges[:, 1]) * n + np.maximum(edges[:, 0], edges[:, 1])
    order = np.argsort(key)
    want = np.minimum(a, b) * n + np.maximum(a, b)
    return order[np.searchsorted(key[order], want)]


def _bounded_paths(graph: sp.csr_matrix, sources: np.ndarray, limit: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cheapest paths of cost at most ``limit`` from each source on its own.

    Label-correcting rounds over all sources at once (a Bellman-Ford restricted to the
    reach of each source), so the work is the size of the reaches, not sources ×
    vertices as a dense Dijkstra would take.

    Returns
    -------
    src, vertex : (k,) int arrays
        Every (index into ``sources``, reached vertex) pair, sorted by ``src`` then
        ``vertex``, the sources themselves included.
    cost : (k,) float array
    pred : (k,) int array
        The vertex before ``vertex`` on the cheapest path (-1 at the source).
    """
    n = graph.shape[0]
    indptr, indices, data = graph.indptr, graph.indices, graph.data
    key = np.arange(len(sources), dtype=np.int64) * n + sources
    order = np.argsort(key)
    key, cost = key[order], np.zeros(len(key))
    pred = np.full(len(key), -1, dtype=np.int64)
    f_key, f_cost = key, cost
    while len(f_key):
        src, v = np.divmod(f_key, n)
        start, count = indptr[v], indptr[v + 1] - indptr[v]
        rep = np.repeat(np.arange(len(v)), count)
        pos = np.arange(len(rep)) - np.repeat(np.cumsum(count) - count, count) + start[rep]
        c_cost = f_cost[rep] + data[pos]
        ok = c_cost <= limit
        c_key = src[rep[ok]] * n + indices[pos[ok]]
        c_cost, c_pred = c_cost[ok], v[rep[ok]]
        o = np.lexsort((c_cost, c_key))  # the cheapest offer per (source, vertex)
        c_key, c_cost, c_pred = c_key[o], c_cost[o], c_pred[o]
        first = np.r_[True, c_key[1:] != c_key[:-1]] if len(c_key) else np.zeros(0, bool)
        c_key, c_cost, c_pred = c_key[first], c_cost[first], c_pred[first]
        at = np.searchsorted(key, c_key)
        found = at < len(key)
        found[found] = key[at[found]] == c_key[found]
        better = ~found
        better[found] = c_cost[found] < cost[at[found]]
        upd = found & better
        cost[at[upd]], pred[at[upd]] = c_cost[upd], c_pred[upd]
        new = ~found
        key = np.insert(key, at[new], c_key[new])
        cost = np.insert(cost, at[new], c_cost[new])
        pred = np.insert(pred, at[new], c_pred[new])
        f_key, f_cost = c_key[better], c_cost[better]
    src, vertex = np.divmod(key, n)
    return src, vertex, cost, pred


def _trace_back(key_src: np.ndarray, key_vertex: np.ndarray, pred: np.ndarray, n: int,
                src: np.ndarray, target: np.ndarray, source_vertex: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Vertex pairs of the paths from ``source_vertex[src]`` to ``target`` (by ``pred``)."""
    key = key_src * n + key_vertex
    cur, s = target.copy(), src.copy()
    a, b = [], []
    while len(cur):
        go = cur != source_vertex[s]
        cur, s = cur[go], s[go]
        p = pred[np.searchsorted(key, s * n + cur)]
        a.append(p)
        b.append(cur)
        cur = p
    if not a:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(a), np.concatenate(b)


def bridge_gaps(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, kept: np.ndarray,
                through: np.ndarray, cost: np.ndarray, max_cost: float,
                along: np.ndarray | None = None) -> np.ndarray:
    """Join chain ends to the nearest kept vertex ahead, through the band (see the
    module conventions).

    Parameters
    ----------
    mask : (m,) bool array
        Marked edges.
    V, edges : arrays
        The mesh.
    kept : (n,) bool array
        Vertices a bridge may start or end at: those with at most one marked edge
        start one (chain ends and isolated vertices).
    through : (n,) bool array
        Vertices a bridge may pass through (besides the kept ones).
    cost : (m,) float array
        Positive cost of every edge (infinite: never on a bridge).
    max_cost : float
        Most a bridge may cost.
    along : (n, 3) float array, optional
        Unit direction of the curve at each vertex, for the isolated kept vertices
        (they bridge only within 60 degrees of it, either way); without, any way.

    Returns
    -------
    (m,) bool array
        ``mask`` with the edges of the bridges added; every bridge is found on
        ``mask`` as given (they do not build on each other).
    """
    mask = np.asarray(mask, dtype=bool)
    n = len(V)
    deg = np.bincount(edges[mask].ravel(), minlength=n)
    ends = np.flatnonzero(kept & (deg <= 1))
    if len(ends) == 0:
        return mask.copy()
    nodes = kept | through
    inside = np.flatnonzero(nodes[edges[:, 0]] & nodes[edges[:, 1]] & np.isfinite(cost))
    graph = _edge_graph(edges[inside], np.ones(len(inside), dtype=bool), cost[inside], n)
    src, v, dist, pred = _bounded_paths(graph, ends, max_cost)
    _, comp = connected_components(_adjacency(edges[mask], n), directed=False)
    u = ends[src]
    ok = (v != u) & kept[v] & ((comp[v] != comp[u]) | (deg[v] <= 1))
    # ahead: within 60 degrees of the way the chain leaves its end
    e = edges[mask]
    out_dir = np.zeros((n, 3))
    for a, b in ((0, 1), (1, 0)):
        for c in range(3):
            out_dir[:, c] += np.bincount(e[:, a], V[e[:, a], c] - V[e[:, b], c], minlength=n)
    gap = V[v] - V[u]
    gap_len = np.linalg.norm(gap, axis=1)
    chain_end = deg[u] == 1
    od = out_dir[u]
    od_len = np.linalg.norm(od, axis=1)
    ahead = np.einsum("ij,ij->i", gap, od) >= 0.5 * gap_len * od_len
    if along is not None:
        ahead = np.where(chain_end, ahead,
                         np.abs(np.einsum("ij,ij->i", gap, along[u])) >= 0.5 * gap_len)
    else:
        ahead |= ~chain_end
    L = np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1)
    loop = comp[v] == comp[u]
    ok &= ahead & (~loop | (gap_len > 1.5 * np.median(L)))
    if not ok.any():
        return mask.copy()
    src_ok, v_ok, d_ok = src[ok], v[ok], dist[ok]
    best = np.lexsort((v_ok, d_ok, src_ok))  # per end: the cheapest, then the lowest index
    first = np.r_[True, src_ok[best][1:] != src_ok[best][:-1]]
    s_sel, t_sel = src_ok[best][first], v_ok[best][first]
    pa, pb = _trace_back(src, v, pred, n, s_sel, t_sel, ends)
    out = mask.copy()
    if len(pa):
        out[inside[_edge_ids(edges[inside], n, pa, pb)]] = True
    return out


def break_triangles(mask: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray,
                    cost: np.ndarray) -> np.ndarray:
    """Drop the costliest edge of every triangle whose three edges are marked.

    Parameters
    ----------
    mask : (m,) bool array
    edges, edge_faces : (m, 2) int arrays
        The mesh's edges and their faces (-1 on the boundary).
    cost : (m,) float array

    Returns
    -------
    (m,) bool array
    """
    mask = np.asarray(mask, dtype=bool)
    sel = np.flatnonzero(mask)
    face = edge_faces[sel].ravel()
    edge = np.repeat(sel, 2)
    edge, face = edge[face >= 0], face[face >= 0]
    if len(face) == 0:
        return mask.copy()
    o = np.argsort(face, kind="stable")
    edge, face = edge[o], face[o]
    start = np.flatnonzero(np.r_[True, face[1:] != face[:-1]])
    full = start[np.diff(np.r_[start, len(face)]) == 3]  # a triangle has three edges
    if len(full) == 0:
        return mask.copy()
    tri = edge[full[:, None] + np.arange(3)]
    out = mask.copy()
    out[tri[np.arange(len(tri)), np.argmax(cost[tri], axis=1)]] = False
    return out


def break_short_cycles(mask: np.ndarray, edges: np.ndarray, cost: np.ndarray,
                       max_edges: int) -> np.ndarray:
    """Break the cycles of at most ``max_edges + 1`` marked edges (see the module
    conventions).

    Parameters
    ----------
    mask : (m,) bool array
    edges : (m, 2) int array
    cost : (m,) float array
        The spanning forest keeps the cheapest edges; the costliest edge of a short
        cycle goes.
    max_edges : int
        An edge left out of the forest comes back when its end points are more than
        this many forest edges apart.

    Returns
    -------
    (m,) bool array
    """
    from scipy.sparse.csgraph import minimum_spanning_tree

    mask = np.asarray(mask, dtype=bool)
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return mask.copy()
    n = int(edges.max()) + 1
    e = edges[idx]
    # + tiny: a zero cost would read as a missing edge
    g = sp.coo_matrix((cost[idx] + 1e-12, (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    t = minimum_spanning_tree(g).tocoo()
    tree_key = np.sort(np.minimum(t.row, t.col).astype(np.int64) * n + np.maximum(t.row, t.col))
    ek = np.minimum(e[:, 0], e[:, 1]) * n + np.maximum(e[:, 0], e[:, 1])
    in_tree = np.zeros(len(idx), dtype=bool)
    if len(tree_key):
        at = np.minimum(np.searchsorted(tree_key, ek), len(tree_key) - 1)
        in_tree = tree_key[at] == ek
    out = np.zeros_like(mask)
    out[idx[in_tree]] = True
    left = np.flatnonzero(~in_tree)
    if len(left):
        tree = _edge_graph(np.stack([t.row, t.col], axis=1).astype(np.int64),
                           np.ones(len(t.row), dtype=bool), np.ones(len(t.row)), n)
        src, v, _, _ = _bounded_paths(tree, e[left, 0], float(max_edges))
        reached = np.searchsorted(src * n + v, np.arange(len(left)) * n + e[left, 1])
        reached = np.minimum(reached, len(src) - 1)
        near = (src[reached] == np.arange(len(left))) & (v[reached] == e[left, 1])
        out[idx[left[~near]]] = True
    return out


def prune_spurs(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, max_length: float,
                rounds: int = 2) -> np.ndarray:
    """Remove the spurs of at most ``max_length`` (see the module conventions).

    Parameters
    ----------
    mask : (m,) bool array
    V, edges : arrays
    max_length : float
        Longest spur to remove (mesh units): the length from a curve end to the first
        junction.
    rounds : int
        Pruning rounds.

    Returns
    -------
    (m,) bool array
    """
    out = np.asarray(mask, dtype=bool).copy()
    n = len(V)
    for _ in range(rounds):
        idx = np.flatnonzero(out)
        e = edges[idx]
        L = np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
        deg = np.bincount(e.ravel(), minlength=n)
        leaves = np.flatnonzero(deg == 1)
        if len(leaves) == 0:
            break
        # the (at most two, for the vertices walked through) marked edges of each vertex
        inc_v = np.concatenate([e[:, 0], e[:, 1]])
        inc_e = np.tile(np.arange(len(e)), 2)
        o = np.argsort(inc_v, kind="stable")
        inc_v, inc_e = inc_v[o], inc_e[o]
        first = np.searchsorted(inc_v, np.arange(n))
        last = np.minimum(first + 1, len(inc_e) - 1)
        cur, edge = leaves, inc_e[first[leaves]]
        walker = np.arange(len(leaves))
        length = np.zeros(len(leaves))
        steps_w, steps_e = [], []
        spur = np.zeros(len(leaves), dtype=bool)
        while len(cur):
            length[walker] += L[edge]
            steps_w.append(walker)
            steps_e.append(edge)
            nxt = np.where(e[edge, 0] == cur, e[edge, 1], e[edge, 0])
            d = deg[nxt]
            spur[walker[(d >= 3) & (length[walker] <= max_length)]] = True
            go = (d == 2) & (length[walker] < max_length)
            cur, edge, walker = nxt[go], edge[go], walker[go]
            ea, eb = inc_e[first[cur]], inc_e[last[cur]]
            edge = np.where(ea == edge, eb, ea)
        walked_w, walked_e = np.concatenate(steps_w), np.concatenate(steps_e)
        drop = walked_e[spur[walked_w]]
        if len(drop) == 0:
            break
        out[idx[drop]] = False
    return out
