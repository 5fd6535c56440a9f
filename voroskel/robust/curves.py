"""Clean feature curves: the chain clean-up of the robust detectors.

A detector marks feature *edges* of a mesh; on real data they come as bands, broken
chains and specks. These functions turn such a labelling into curves a user can draw
and export. They are not part of the paper's method (which draws the kept edges as
they are). The crest detector thins its own bands by crest direction
(:mod:`voroskel.robust.crests`).

Conventions
-----------
* Inputs are the mesh arrays (``V`` (n, 3), ``edges`` (m, 2), ``edge_faces`` (m, 2),
  -1 on the boundary: :class:`voroskel.mesh.adjacency.Topology`) and a bool mask per edge;
  every function returns a new mask of the same edges.
* **Fragments** (:func:`drop_short`): connected sets of marked edges shorter in total
  than ``min_length`` are dropped. :func:`within` marks the vertices near marked ones.

Chain clean-up for a detector that has a *band* of plausible vertices and a cost per
edge (the robust crease detector, :mod:`voroskel.robust.creases`); all of them are vectorized
over the chains, looping only over rounds of a walk or a search:

* **Bridging** (:func:`bridge_gaps`): the cheapest path (by the given edge costs, at
  most ``max_cost``) through the band from every chain end, and every isolated kept
  vertex, to the nearest kept vertex ahead of it (within 60 degrees of its last edge;
  for an isolated vertex, of its ``along`` direction either way) that is on another
  chain, or that is the other end of its own chain (a loop closing: then farther
  than 1.5 median edge lengths). It may only pass through the band and it follows the
  costs, not the straight line.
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

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from voroskel.mesh.adjacency import edge_rows, mask_graph, weighted_graph
from voroskel.mesh.orientation import row_norms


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


def facing_pairs(points: np.ndarray, directions: np.ndarray, gap: float, gap_cos: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of curve ends to join: at most ``gap`` apart, each pointing at the other
    (its unit outward ``direction`` within ``gap_cos`` of the way to it), every end at
    most once, closest pairs first (a pair is taken when it is the closest of both its
    ends).

    Parameters
    ----------
    points : (k, 3) float array
        The ends.
    directions : (k, 3) float array
        Unit directions in which each end's curve leaves it.
    gap : float
    gap_cos : float

    Returns
    -------
    a, b : (j,) int arrays
        Indices into ``points`` of the joined ends.
    """
    from scipy.spatial import cKDTree

    none = np.zeros(0, dtype=np.int64)
    if len(points) < 2:
        return none, none.copy()
    pr = cKDTree(points).query_pairs(gap, output_type="ndarray")
    if len(pr) == 0:
        return none, none.copy()
    a, b = pr[:, 0], pr[:, 1]
    g = points[b] - points[a]
    dist = row_norms(g)
    g /= np.maximum(dist[:, None], 1e-300)
    ok = (np.einsum("ij,ij->i", directions[a], g) > gap_cos) \
        & (np.einsum("ij,ij->i", directions[b], -g) > gap_cos)
    a, b, dist = a[ok], b[ok], dist[ok]
    o = np.argsort(dist, kind="stable")
    a, b = a[o], b[o]
    k = np.arange(len(a))
    first = np.full(len(points), len(a))
    np.minimum.at(first, a, k)
    np.minimum.at(first, b, k)
    sel = (first[a] == k) & (first[b] == k)
    return a[sel].astype(np.int64), b[sel].astype(np.int64)


def drop_short(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, min_length: float
               ) -> np.ndarray:
    """Marked edges whose connected set of marked edges is at least ``min_length`` long."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return mask.copy()
    n = len(V)
    e = edges[mask]
    _, label = connected_components(mask_graph(e, n), directed=False)
    length = row_norms(V[e[:, 0]] - V[e[:, 1]])
    total = np.bincount(label[e[:, 0]], weights=length, minlength=label.max() + 1)
    out = np.zeros_like(mask)
    out[np.flatnonzero(mask)[total[label[e[:, 0]]] >= min_length]] = True
    return out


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
                along: np.ndarray | None, ahead_cos: float, loop_gap: float
                ) -> np.ndarray:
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
        (they bridge only within ``ahead_cos`` of it, either way); without, any way.
    ahead_cos : float
        A bridge leaves a chain end within this cosine of the chain's last edge
        (0.5: 60 degrees).
    loop_gap : float
        A bridge closing a chain into a loop must span more than this many median
        edge lengths.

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
    graph = weighted_graph(edges[inside], np.ones(len(inside), dtype=bool), cost[inside], n)
    src, v, dist, pred = _bounded_paths(graph, ends, max_cost)
    _, comp = connected_components(mask_graph(edges[mask], n), directed=False)
    u = ends[src]
    ok = (v != u) & kept[v] & ((comp[v] != comp[u]) | (deg[v] <= 1))
    # ahead: within 60 degrees of the way the chain leaves its end
    e = edges[mask]
    out_dir = np.zeros((n, 3))
    for a, b in ((0, 1), (1, 0)):
        for c in range(3):
            out_dir[:, c] += np.bincount(e[:, a], V[e[:, a], c] - V[e[:, b], c], minlength=n)
    gap = V[v] - V[u]
    gap_len = row_norms(gap)
    chain_end = deg[u] == 1
    od = out_dir[u]
    od_len = row_norms(od)
    ahead = np.einsum("ij,ij->i", gap, od) >= ahead_cos * gap_len * od_len
    if along is not None:
        ahead = np.where(chain_end, ahead,
                         np.abs(np.einsum("ij,ij->i", gap, along[u])) >= ahead_cos * gap_len)
    else:
        ahead |= ~chain_end
    L = row_norms(V[edges[:, 0]] - V[edges[:, 1]])
    loop = comp[v] == comp[u]
    ok &= ahead & (~loop | (gap_len > loop_gap * np.median(L)))
    if not ok.any():
        return mask.copy()
    src_ok, v_ok, d_ok = src[ok], v[ok], dist[ok]
    best = np.lexsort((v_ok, d_ok, src_ok))  # per end: the cheapest, then the lowest index
    first = np.r_[True, src_ok[best][1:] != src_ok[best][:-1]]
    s_sel, t_sel = src_ok[best][first], v_ok[best][first]
    pa, pb = _trace_back(src, v, pred, n, s_sel, t_sel, ends)
    out = mask.copy()
    if len(pa):
        out[inside[edge_rows(edges[inside], n, pa, pb)]] = True
    return out


def break_triangles(mask: np.ndarray, face_edges: np.ndarray, cost: np.ndarray
                    ) -> np.ndarray:
    """Drop the costliest edge of every triangle whose three edges are marked.

    Parameters
    ----------
    mask : (m,) bool array
    face_edges : (f, 3) int array
        The edges of every triangle (:attr:`voroskel.mesh.adjacency.Topology.face_edges`).
    cost : (m,) float array
        Ties go to the triangle's lowest edge row.

    Returns
    -------
    (m,) bool array
    """
    out = np.array(mask, dtype=bool)
    full = face_edges[(face_edges >= 0).all(axis=1)]
    full = full[out[full].all(axis=1)]
    if len(full):
        out[full[np.arange(len(full)), np.argmax(cost[full], axis=1)]] = False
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
        tree = weighted_graph(np.stack([t.row, t.col], axis=1).astype(np.int64),
                           np.ones(len(t.row), dtype=bool), np.ones(len(t.row)), n)
        src, v, _, _ = _bounded_paths(tree, e[left, 0], float(max_edges))
        reached = np.searchsorted(src * n + v, np.arange(len(left)) * n + e[left, 1])
        reached = np.minimum(reached, len(src) - 1)
        near = (src[reached] == np.arange(len(left))) & (v[reached] == e[left, 1])
        out[idx[left[~near]]] = True
    return out


def prune_spurs(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, max_length: float,
                rounds: int) -> np.ndarray:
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
        L = row_norms(V[e[:, 0]] - V[e[:, 1]])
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
