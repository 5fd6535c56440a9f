"""The mesh as every stage shares it, and graphs of marked edges.

One adjacency toolkit, built once per mesh and shared: :class:`Topology` holds the
vertices, triangles, edges (OpenMesh's order, :mod:`voroskel.mesh.topology`), edge
faces and face normals, and builds on first use what the detectors ask of it (the
edges of every face, a lookup of the edge between two vertices, edge lengths); the
functions below work on a *mask* of marked edges (feature edges, sharp skeletal
edges): their graph, connected sets, hysteresis, and the polylines they form.

Conventions
-----------
* ``edges`` (m, 2) int arrays index the vertices; a mask is an (m,) bool array over
  the same rows. Functions return new arrays, never change their inputs.
* A polyline is a maximal chain of marked edges through vertices where exactly two
  marked edges meet; chains end at endpoints and junctions. A closed loop repeats
  its first vertex at the end.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from voroskel import _native
from voroskel.mesh import orientation
from voroskel.mesh.orientation import row_norms
from voroskel.mesh.topology import EdgeTopology, connected_labels, edge_topology
from voroskel.params import RobustParams

if TYPE_CHECKING:  # a TriMesh is only an optional input: OpenMesh loads when one is given
    import openmesh as om


@dataclass
class Topology:
    """The surface as the stages share it: vertices, triangles, edges, face normals.

    The edges are in OpenMesh's order (:mod:`voroskel.mesh.topology`), so every ``e:``
    property indexes the edges of the ``TriMesh`` built from ``V`` and ``F``; the
    pipeline itself never needs that half-edge structure.

    Attributes
    ----------
    V : (n, 3) float array
    F : (f, 3) int64 array
    ev : (m, 2) int64 array
        Edge vertices (OpenMesh edge order).
    ef : (m, 2) int array
        Edge faces, -1 on the boundary.
    face_normals : (f, 3) float array
        Area-weighted face normals.
    components : (f,) int array or None
        The edge-connected component of every triangle, where known.
    coarser : tuple of Topology
        The meshes this one was Loop-subdivided from, the repaired input first
        (empty when it was not subdivided).
    """

    V: np.ndarray
    F: np.ndarray
    ev: np.ndarray
    ef: np.ndarray
    face_normals: np.ndarray
    components: np.ndarray | None = None
    coarser: tuple[Topology, ...] = ()

    @classmethod
    def of(cls, mesh: om.TriMesh) -> Topology:
        """The arrays of an OpenMesh ``TriMesh``."""
        V = np.array(mesh.points(), dtype=np.float64)
        F = mesh.fv_indices().astype(np.int64)
        return cls(V=V, F=F, ev=mesh.ev_indices().astype(np.int64), ef=mesh.ef_indices(),
                   face_normals=orientation.face_normals(V, F))

    @classmethod
    def from_arrays(cls, V: np.ndarray, F: np.ndarray,
                    edges: EdgeTopology | None = None, manifold: bool = False
                    ) -> Topology:
        """The arrays of a clean mesh ``(V, F)`` (its edges found unless given;
        ``manifold``: known to be, as a Loop subdivision of a clean mesh is, so the
        vertex fans are not checked)."""
        e = edges if edges is not None else edge_topology(F, len(V), fans=not manifold)
        return cls(V=V, F=F, ev=e.edges, ef=e.edge_faces,
                   face_normals=orientation.face_normals(V, F), components=e.components)

    # What the detectors ask of the mesh, built on first use and then shared (a mesh
    # that changes is a new Topology: these are never invalidated).

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """(n, 3) unit area-weighted vertex normals (zero where a vertex has no face)."""
        return orientation.vertex_normals(self.V, self.F, self.face_normals)

    @cached_property
    def vertex_areas(self) -> np.ndarray:
        """(n,) barycentric vertex areas: a third of the area of each incident face."""
        third = row_norms(self.face_normals) / 6.0
        return sum(np.bincount(self.F[:, k], third, minlength=len(self.V)) for k in range(3))

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """(m,) lengths of the edges."""
        return row_norms(self.V[self.ev[:, 1]] - self.V[self.ev[:, 0]])

    @cached_property
    def face_edges(self) -> np.ndarray:
        """(f, 3) rows of the edges of every face, ascending (-1 pads a face that has
        fewer than three edges in ``ev``, which a clean mesh never has)."""
        face = self.ef.ravel()
        edge = np.repeat(np.arange(len(self.ev)), 2)
        ok = face >= 0
        face, edge = face[ok], edge[ok]
        order = np.lexsort((edge, face))
        face, edge = face[order], edge[order]
        start = np.searchsorted(face, np.arange(len(self.F)))
        slot = np.arange(len(face)) - start[face]
        out = np.full((len(self.F), 3), -1, dtype=np.int64)
        keep = slot < 3
        out[face[keep], slot[keep]] = edge[keep]
        return out

    @cached_property
    def _edge_keys(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.V)
        key = np.minimum(self.ev[:, 0], self.ev[:, 1]) * n + np.maximum(self.ev[:, 0],
                                                                        self.ev[:, 1])
        order = np.argsort(key, kind="stable")
        return key[order], order

    def edge_between(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Row of the edge joining ``a[k]`` and ``b[k]``, -1 where there is none (or
        ``a[k] == b[k]``)."""
        a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
        key, order = self._edge_keys
        if len(key) == 0:
            return np.full(a.shape, -1, dtype=np.int64)
        n = len(self.V)
        q = np.minimum(a, b) * n + np.maximum(a, b)
        pos = np.minimum(np.searchsorted(key, q), len(key) - 1)
        return np.where((key[pos] == q) & (a != b), order[pos], -1)

    @cached_property
    def side_edges(self) -> np.ndarray:
        """(f, 3) rows of the edges of the sides ``(F0, F1)``, ``(F1, F2)``, ``(F2, F0)``
        of every face, in that order."""
        F = self.F
        return np.stack([self.edge_between(F[:, a], F[:, b])
                         for a, b in ((0, 1), (1, 2), (2, 0))], axis=1)

    @cached_property
    def ring(self) -> sp.csr_matrix:
        """(n, n) CSR matrix of ones joining each vertex to itself and its neighbours."""
        return ring_matrix(self.ev, len(self.V))


def hysteresis(
    edge_vertices: np.ndarray, strong: np.ndarray, weak: np.ndarray, n_vertices: int
) -> np.ndarray:
    """Weak edges connected through weak edges to at least one strong edge.

    Parameters
    ----------
    edge_vertices : (k, 2) int array
    strong, weak : (k,) bool arrays
        ``strong`` implies ``weak`` (strong edges are kept in any case).
    n_vertices : int

    Returns
    -------
    (k,) bool array
    """
    weak = weak | strong
    label = connected_labels(edge_vertices[weak], n_vertices)
    seeded = np.zeros(label.max() + 1, dtype=bool)
    seeded[label[edge_vertices[strong, 0]]] = True
    return weak & seeded[label[edge_vertices[:, 0]]]



def ring_matrix(edges: np.ndarray, n: int) -> sp.csr_matrix:
    """(n, n) CSR matrix of ones joining each vertex to itself and to its neighbours
    along ``edges`` (each edge once)."""
    own = np.arange(n)
    rows = np.concatenate([edges[:, 0], edges[:, 1], own])
    cols = np.concatenate([edges[:, 1], edges[:, 0], own])
    return sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))


def ring_average(edges: np.ndarray, x: np.ndarray, n: int, rounds: int,
                 ring: sp.csr_matrix | None = None) -> np.ndarray:
    """``x`` averaged ``rounds`` times over each vertex and its neighbours along ``edges``
    (``ring``: :func:`ring_matrix` of those edges, if at hand)."""
    ring = ring_matrix(edges, n) if ring is None else ring
    size = np.asarray(ring.sum(axis=1)).ravel()
    for _ in range(rounds):
        x = (ring @ x) / size
    return x


def mask_graph(edges: np.ndarray, n: int) -> sp.csr_matrix:
    """Symmetric (n, n) int8 graph of the vertices joined by ``edges`` (k, 2)."""
    a = sp.coo_matrix((np.ones(len(edges), dtype=np.int8), (edges[:, 0], edges[:, 1])),
                      shape=(n, n)).tocsr()
    return (a + a.T).tocsr()


def weighted_graph(edges: np.ndarray, keep: np.ndarray, weight: np.ndarray, n: int
                ) -> sp.csr_matrix:
    """Symmetric (n, n) graph of the edges ``keep`` with their weights."""
    e, w = edges[keep], weight[keep]
    g = sp.coo_matrix((np.concatenate([w, w]), (np.concatenate([e[:, 0], e[:, 1]]),
                                                np.concatenate([e[:, 1], e[:, 0]]))),
                      shape=(n, n))
    return g.tocsr()


def edge_rows(edges: np.ndarray, n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows of ``edges`` joining ``a[k]`` and ``b[k]`` (either way; every pair an edge)."""
    key = np.minimum(edges[:, 0], edges[:, 1]) * n + np.maximum(edges[:, 0], edges[:, 1])
    order = np.argsort(key)
    want = np.minimum(a, b) * n + np.maximum(a, b)
    return order[np.searchsorted(key[order], want)]


def polylines(edge_vertices: np.ndarray, mask: np.ndarray, n_vertices: int,
              points: np.ndarray | None = None,
              through_deg: float = RobustParams.through_junction_deg
              ) -> list[np.ndarray]:
    """Chain the selected edges into polylines of vertex indices.

    Parameters
    ----------
    edge_vertices : (k, 2) int array
    mask : (k,) bool array
        The feature edges.
    n_vertices : int
    points : (n, 3) float array, optional
        Vertex positions. When given, chains run straight through junctions: at a
        vertex where three or more feature edges meet, the two edges that turn least
        (by less than ``through_deg``) continue one chain, then the next
        such pair, and the rest end there (a T gives one through-line and a branch, a
        crossing two through-lines). Without, every junction ends its chains.
    through_deg : float
        The largest turn (degrees) of a chain through a junction.

    Returns
    -------
    list of int arrays
        Each at least two vertices long, ordered along the chain; sorted by first
        vertex so that the output does not depend on evaluation order.

    Notes
    -----
    Junction and end vertices (feature degree other than 2) are split into one copy
    per incident feature edge (two paired edges share one), which leaves disjoint
    simple paths and cycles. A single
    depth-first search from a virtual root joined to one end of every path and to one
    vertex of every cycle then lists each chain contiguously and in order.
    """
    e = edge_vertices[mask].astype(np.int64)
    k = len(e)
    if k == 0:
        return []
    deg = np.bincount(e.ravel(), minlength=n_vertices)
    # node id for each edge end: the vertex itself if it has degree 2, else a copy
    ends = e.ravel()
    split = deg[ends] != 2
    node = np.where(split, n_vertices + np.arange(2 * k), ends)
    paired = np.zeros(2 * k, dtype=bool)
    if points is not None:
        paired = _pair_through_junctions(e, deg, node, np.asarray(points, dtype=np.float64),
                                         through_deg)
    a, b = node[0::2], node[1::2]
    n_nodes = n_vertices + 2 * k + 1
    is_end = np.zeros(n_nodes, dtype=bool)
    is_end[node[split & ~paired]] = True
    orig = np.arange(n_nodes)
    orig[n_vertices : n_vertices + 2 * k] = ends  # copies map back to their vertex
    mod = _native.compiled("_mesh")
    walked = mod.chain_walk(n_nodes, np.stack([a, b], axis=1), is_end.view(np.int8)) \
        if mod is not None else None
    if walked is not None:  # the same chains in the same order, without a graph search
        seq, offsets = walked
        chains = [seq[offsets[i]:offsets[i + 1]] for i in range(len(offsets) - 1)]
    else:
        chains = _chains_by_search(a, b, n_nodes, is_end)
    out = []
    for chain in chains:
        verts = orig[chain]
        if not is_end[chain[0]]:  # a cycle: close it
            verts = np.append(verts, verts[0])
        out.append(verts)
    out.sort(key=lambda p: (int(p[0]), int(p[-1]), len(p)))
    return out


def _chains_by_search(a: np.ndarray, b: np.ndarray, n_nodes: int, is_end: np.ndarray
                      ) -> list[np.ndarray]:
    """The chains of :func:`polylines` by one depth-first search (see its Notes)."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components, depth_first_order

    k = len(a)
    root = n_nodes - 1
    g = sp.coo_matrix((np.ones(k), (a, b)), shape=(n_nodes, n_nodes)).tocsr()
    g = g + g.T
    _n_comp, label = connected_components(g, directed=False)
    present = np.zeros(n_nodes, dtype=bool)
    present[a] = present[b] = True
    # one start per component: a path end (split copy) if there is one, else the
    # smallest node (a cycle)
    cand = np.flatnonzero(present)
    key = np.where(is_end[cand], 0, 1) * n_nodes + cand
    order = np.lexsort((key, label[cand]))
    first = np.r_[True, label[cand][order][1:] != label[cand][order][:-1]]
    starts = cand[order][first]
    starts = starts[np.argsort(label[starts])]
    rows = np.concatenate([np.full(len(starts), root), starts])
    cols = np.concatenate([starts, np.full(len(starts), root)])
    g = g + sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_nodes, n_nodes)).tocsr()
    seq = depth_first_order(g, root, directed=False, return_predecessors=False)[1:]
    lab = label[seq]
    cuts = np.flatnonzero(lab[1:] != lab[:-1]) + 1
    return np.split(seq, cuts)


def _pair_through_junctions(e: np.ndarray, deg: np.ndarray, node: np.ndarray,
                            points: np.ndarray, through_deg: float) -> np.ndarray:
    """Give the straightest pairs of edge ends at each junction one node (in place).

    Returns the (2k,) mask of the edge ends that were paired.
    """
    ends = e.ravel()
    other = e[:, ::-1].ravel()  # the far vertex of each edge end
    j = np.flatnonzero(deg[ends] >= 3)
    paired = np.zeros(len(ends), dtype=bool)
    if len(j) == 0:
        return paired
    j = j[np.argsort(ends[j], kind="stable")]
    v = ends[j]
    start = np.r_[0, np.flatnonzero(v[1:] != v[:-1]) + 1]
    size = np.diff(np.r_[start, len(v)])
    slot = np.arange(len(j)) - np.repeat(start, size)
    d = points[other[j]] - points[v]
    d /= np.maximum(row_norms(d)[:, None], 1e-300)
    width = int(size.max())
    dirs = np.zeros((len(start), width, 3))
    dirs[np.repeat(np.arange(len(start)), size), slot] = d
    idx = np.full((len(start), width), -1, dtype=np.int64)
    idx[np.repeat(np.arange(len(start)), size), slot] = j
    # straightness of each pair: 1 for a straight continuation, -1 for a fold back
    straight = -np.einsum("jad,jbd->jab", dirs, dirs)
    valid = (idx[:, :, None] >= 0) & (idx[:, None, :] >= 0)
    valid &= ~np.eye(width, dtype=bool)[None]
    limit = np.cos(np.radians(through_deg))
    rows = np.arange(len(start))
    for _ in range(width // 2):  # at most width / 2 pairs per junction
        score = np.where(valid, straight, -np.inf)
        flat = score.reshape(len(start), -1).argmax(axis=1)
        a, b = flat // width, flat % width
        ok = score[rows, a, b] > limit
        if not ok.any():
            break
        ea, eb = idx[rows[ok], a[ok]], idx[rows[ok], b[ok]]
        node[eb] = node[ea]
        paired[ea] = paired[eb] = True
        for s_ in (a, b):  # neither end pairs again
            valid[rows[ok], s_[ok], :] = False
            valid[rows[ok], :, s_[ok]] = False
    return paired
