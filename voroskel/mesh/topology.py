"""Edges, edge faces, components and manifoldness of a triangle mesh, by sorting.

OpenMesh builds the same connectivity one face at a time; here it comes from one sort
of the halfedges, so the pipeline needs no half-edge structure (a ``TriMesh`` is built
only when a user asks for one) and a clean mesh passes its checks in one sweep.

Conventions
-----------
* Halfedge ``3 f + k`` of triangle ``f`` runs from ``F[f, k]`` to ``F[f, (k + 1) % 3]``.
* **Edges are in OpenMesh's order**: a ``TriMesh`` built from ``(V, F)`` adds the edges
  of each triangle in turn, sides ``(0, 1)``, ``(1, 2)``, ``(2, 0)``, creating an edge
  when its side is first met and orienting it (``ev_indices``) as that side runs;
  ``ef_indices`` gives the face of that first side, then the face of the opposite side
  (-1 on the boundary). :func:`edge_topology` reproduces both exactly (tested against
  OpenMesh), so every ``e:`` property indexes OpenMesh's edges.
* A mesh is **clean** (:func:`check_clean`) when no directed side repeats (consistent
  orientation, at most two triangles per edge) and no vertex has a closed fan of
  triangles around it besides another fan (a pinch): what OpenMesh holds without
  dropping a triangle (it does hold several open fans at a boundary vertex).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voroskel import _native


@dataclass(frozen=True)
class EdgeTopology:
    """The edges of a clean triangle mesh and how they meet its triangles.

    Attributes
    ----------
    edges : (m, 2) int64 array
        OpenMesh's ``ev_indices``: edges in order of creation, oriented as first met.
    edge_faces : (m, 2) int64 array
        OpenMesh's ``ef_indices``: the face of the first side, then the other (-1).
    twin : (3 f,) int64 array
        The opposite halfedge of every halfedge, -1 on the boundary.
    boundary_edges : int
    components : (f,) int array or None
        The edge-connected component of every triangle, where computed
        (:func:`face_components`).
    """

    edges: np.ndarray
    edge_faces: np.ndarray
    twin: np.ndarray
    boundary_edges: int
    components: np.ndarray | None = None


def _directed_keys(F: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Tail and head of every halfedge (``3 f + k`` order)."""
    tail = F.ravel()
    head = F[:, [1, 2, 0]].ravel()
    return tail, head


def check_clean(F: np.ndarray, n_vertices: int, fans: bool = True) -> EdgeTopology | None:
    """The edge topology of ``F`` if the mesh is clean, else None (see the conventions).

    Parameters
    ----------
    F : (f, 3) int array
        Triangles without repeated vertices.
    n_vertices : int
    fans : bool
        Check the fans around the vertices too (False: only the edges).

    Returns
    -------
    EdgeTopology or None
        None when a directed side repeats (inconsistent orientation or a third
        triangle on an edge) or a vertex has a closed fan and another one.
    """
    F = np.asarray(F, dtype=np.int64)
    # indices in 32 bits where they fit: half the memory traffic of every pass
    small = n_vertices < 2**31 and 3 * len(F) < 2**31
    mod = _native.compiled("_mesh")
    if small and mod is not None:  # the same twins, found without a sort
        F32 = np.ascontiguousarray(F, dtype=np.int32)
        twin = mod.halfedge_twins(F32, n_vertices)
        if twin is None or (fans and not mod.one_fan_per_vertex(F32, twin, n_vertices)):
            return None
        edges, edge_faces = mod.edges_from_twins(np.ascontiguousarray(F), twin)
        return EdgeTopology(edges=edges, edge_faces=edge_faces, twin=twin,
                            boundary_edges=int(np.count_nonzero(twin < 0)))
    tail, head = _directed_keys(F.astype(np.int32) if small else F, n_vertices)
    # the two sides of an edge are neighbours after sorting by undirected edge (which
    # of two equal keys comes first does not matter: twins are symmetric)
    key = np.minimum(tail, head).astype(np.int64) * n_vertices
    key += np.maximum(tail, head)
    order = np.argsort(key)
    if small:
        order = order.astype(np.int32)
    key = key[order]
    same = key[1:] == key[:-1]
    del key
    if (same[1:] & same[:-1]).any():  # a third triangle on an edge
        return None
    i = np.flatnonzero(same)
    a, b = order[i], order[i + 1]
    if (tail[a] == tail[b]).any():  # two triangles wound the same way across an edge
        return None
    twin = np.full(len(tail), -1, dtype=np.int64)
    twin[a], twin[b] = b, a
    if fans and not _one_fan_per_vertex(F, twin, n_vertices):
        return None
    return _edges_from_twins(F, tail, head, twin)


def _one_fan_per_vertex(F: np.ndarray, twin: np.ndarray, n: int) -> bool:
    """True when no vertex has a closed fan of triangles and another fan.

    Corner ``c = 3 f + k`` (vertex ``F[f, k]``) is joined to the next corner around its
    vertex: the corner of the same vertex in the triangle across the side entering it
    (the twin of halfedge ``3 f + (k + 2) % 3`` starts at the vertex). Fans are the
    chains of this map, cycles or (at a boundary) paths; each vertex must have one.
    Pointer doubling labels them in a few passes: a path by the corner it ends at, a
    cycle by its smallest corner.
    """
    m3 = 3 * len(F)
    c = np.arange(m3, dtype=np.int32)
    entering = (c // 3) * 3 + (c + 2) % 3
    nxt = twin[entering].astype(np.int32)
    f = np.where(nxt >= 0, nxt, c)  # a path's last corner points to itself
    vertex = F.ravel()
    corners = np.bincount(vertex, minlength=n)
    low = c.copy()
    # after k passes, f jumps 2^k corners ahead and low is the minimum over them: three
    # passes settle fans of up to 8 corners, the few longer ones go on alone
    for _ in range(3):
        low = np.minimum(low, low[f])
        f = f[f]
    long_fan = corners[vertex] > 8
    if long_fan.any():
        idx = np.flatnonzero(long_fan)
        local = np.full(m3, -1, dtype=np.int32)
        local[idx] = np.arange(len(idx), dtype=np.int32)
        fl, lo_ = local[f[idx]], low[idx]
        for _ in range(int(np.ceil(np.log2(int(corners.max())))) - 2):
            lo_ = np.minimum(lo_, lo_[fl])
            fl = fl[fl]
        low[idx] = lo_
        f[idx] = idx[fl]
    end = nxt < 0
    # one corner stands for each chain: a path's last corner (the jumps of a path end
    # there; a cycle has none), a cycle's smallest corner
    cycles = np.bincount(vertex[~end[f] & (low == c)], minlength=n)
    paths = np.bincount(vertex[end], minlength=n)
    # OpenMesh holds several open fans at a vertex, never a closed one with another
    return bool(((cycles == 0) | (cycles + paths == 1))[corners > 0].all())


def _edges_from_twins(F: np.ndarray, tail: np.ndarray, head: np.ndarray,
                      twin: np.ndarray) -> EdgeTopology:
    """Edges in OpenMesh's order from the halfedges and their twins."""
    h = np.arange(len(tail), dtype=np.int32 if len(tail) < 2**31 else np.int64)
    # an edge is created by the first of its two halfedges in halfedge order
    creates = (twin < 0) | (h < twin)
    h0 = h[creates]
    h1 = twin[creates]
    edges = np.empty((len(h0), 2), dtype=np.int64)
    edges[:, 0], edges[:, 1] = tail[h0], head[h0]
    edge_faces = np.empty((len(h0), 2), dtype=np.int64)
    edge_faces[:, 0] = h0 // 3
    edge_faces[:, 1] = np.where(h1 >= 0, h1 // 3, -1)
    return EdgeTopology(edges=edges, edge_faces=edge_faces, twin=twin,
                        boundary_edges=int((twin < 0).sum()))


def edge_topology(F: np.ndarray, n_vertices: int, fans: bool = True) -> EdgeTopology:
    """The edges of a clean mesh in OpenMesh's order (see the conventions).

    ``fans=False`` skips the check of the fans around the vertices, for meshes that are
    manifold by construction (a Loop subdivision of a clean mesh).

    Raises
    ------
    ValueError
        If the mesh is not clean (:func:`check_clean`); repair it first
        (:func:`voroskel.mesh.repair_mesh`).
    """
    topo = check_clean(F, n_vertices, fans)
    if topo is None:
        raise ValueError("the mesh is not clean: repair it first (voroskel.mesh.repair_mesh)")
    return topo


def connected_labels(pairs: np.ndarray, n: int) -> np.ndarray:
    """Component label of each of ``n`` nodes joined by ``pairs`` (k, 2), (n,) int32.

    Labels are numbered in the order of each component's smallest node (scipy's
    numbering); pairs with a negative end join nothing.
    """
    mod = _native.compiled("_mesh")
    if mod is not None:  # union-find, without building a sparse matrix
        return mod.pair_components(np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2), n)
    # scipy costs a quarter of a second to import: only the numpy path needs it
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    pairs = np.asarray(pairs).reshape(-1, 2)
    pairs = pairs[(pairs >= 0).all(axis=1)]
    g = sp.coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])),
                      shape=(n, n))
    return connected_components(g, directed=False)[1]


def face_components(edge_faces: np.ndarray, n_faces: int) -> np.ndarray:
    """Label of the edge-connected component of every triangle, (f,) int."""
    return connected_labels(edge_faces, n_faces)
