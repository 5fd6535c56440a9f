"""Optional compiled kernels for the loops numpy cannot do in one pass.

``voroskel._kernels`` is a small C extension built at install time where a C compiler
is present (``setup.py``; it is optional: without it, or with ``VOROSKEL_KERNELS=0``
in the environment, voroskel runs the numpy code that stays the reference). Each
kernel gives bit-identical results to its numpy counterpart, which the tests check.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

try:
    from voroskel._native import _kernels
except ImportError:  # a plain install without a compiler
    _kernels = None

#: Whether the compiled kernels are used (installed and not switched off).
AVAILABLE: bool = _kernels is not None and os.environ.get("VOROSKEL_KERNELS", "1") != "0"

_EMPTY = np.empty(0)


def _built() -> Any:
    """The compiled module; RuntimeError where it was not built."""
    if _kernels is None:
        raise RuntimeError("voroskel._kernels is not built")
    return _kernels


def farthest(
    n: int, tets: np.ndarray, radii: np.ndarray, side: int = 0,
    centers: np.ndarray | None = None, points: np.ndarray | None = None,
    directions: np.ndarray | None = None,
) -> np.ndarray:
    """Index of the incident tetrahedron of largest finite radius per point, -1 if none.

    Ties go to the lowest tetrahedron index. With ``side`` -1 (or +1) a tetrahedron
    counts for its corner ``v`` only where ``(c_t - v) . d_v`` is negative (positive),
    ``c_t`` its centre and ``d_v = directions[v]``: the compiled counterpart of
    :func:`voroskel.skeleton.poles._farthest` with the masks of
    :func:`voroskel.skeleton.poles._sides`.

    Parameters
    ----------
    n : int
        Number of points.
    tets : (m, 4) int array
    radii : (m,) float array
        Non-finite where a tetrahedron may not be chosen.
    side : {0, -1, 1}
    centers : (m, 3) float array, optional
        Needed when ``side`` is not 0, as are ``points`` and ``directions`` (n, 3).

    Returns
    -------
    (n,) int64 array
    """
    lib = _built()
    best = np.full(n, -1, dtype=np.int64)
    args = [np.ascontiguousarray(tets, dtype=np.int32),
            np.ascontiguousarray(radii, dtype=np.float64), best]
    if side:
        if centers is None or points is None or directions is None:
            raise ValueError("a side test needs centers, points and directions")
        args += [np.ascontiguousarray(a, dtype=np.float64)
                 for a in (centers, points, directions)]
    else:
        args += [_EMPTY, _EMPTY, _EMPTY]
    lib.farthest(*args, int(np.sign(side)))
    return best


def halfedge_twins(F: np.ndarray, n_vertices: int) -> np.ndarray | None:
    """The opposite halfedge of every halfedge (``3 f + k`` order), -1 on the boundary.

    The compiled counterpart of the sort in :func:`voroskel.mesh.topology.check_clean`:
    None when a directed side repeats (two triangles wound the same way across an
    edge, or a third triangle on it).

    Parameters
    ----------
    F : (f, 3) int array
        Triangles without repeated vertices, indices below ``n_vertices`` < 2**31.
    n_vertices : int

    Returns
    -------
    (3 f,) int64 array or None
    """
    lib = _built()
    F32 = np.ascontiguousarray(F, dtype=np.int32)
    twin = np.empty(F32.size, dtype=np.int64)
    return None if lib.halfedge_twins(F32, int(n_vertices), twin) else twin


def one_fan_per_vertex(F: np.ndarray, twin: np.ndarray, n_vertices: int) -> bool:
    """True when no vertex has a closed fan of triangles and another fan.

    The compiled counterpart of :func:`voroskel.mesh.topology._one_fan_per_vertex`, with
    ``twin`` from :func:`halfedge_twins`.
    """
    lib = _built()
    return bool(lib.one_fan_per_vertex(np.ascontiguousarray(F, dtype=np.int32),
                                            np.ascontiguousarray(twin, dtype=np.int64),
                                            int(n_vertices)))


def pair_components(pairs: np.ndarray, n: int) -> np.ndarray:
    """Component label of each of ``n`` nodes joined by ``pairs`` (k, 2).

    Pairs with a negative end join nothing. Labels are numbered in the order of each
    component's smallest node, as :func:`scipy.sparse.csgraph.connected_components`
    numbers them (the counterpart used by :func:`voroskel.mesh.topology.face_components`).

    Returns
    -------
    (n,) int32 array
    """
    lib = _built()
    labels = np.empty(n, dtype=np.int32)
    lib.pair_components(np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2),
                             int(n), labels)
    return labels


def circumcenters(points: np.ndarray, tets: np.ndarray, degenerate_tolerance: float,
                  centers: np.ndarray, radii: np.ndarray, ok: np.ndarray) -> None:
    """Fill ``centers`` (m, 3), ``radii`` (m,) and ``ok`` (m,) bool for ``tets`` (m, 4).

    The compiled counterpart of :func:`voroskel.skeleton.voronoi.circumcenters`, bit for bit;
    the outputs must be C-contiguous arrays of those shapes (float64, float64, bool).
    """
    lib = _built()
    for a, dt in ((centers, np.float64), (radii, np.float64), (ok, np.bool_)):
        if a.dtype != dt or not a.flags.c_contiguous:
            raise ValueError("circumcenters: outputs must be C-contiguous float64/bool")
    lib.circumcenters(np.ascontiguousarray(points, dtype=np.float64),
                           np.ascontiguousarray(tets, dtype=np.int32),
                           float(degenerate_tolerance), centers, radii, ok)


def uniform_smooth(edges: np.ndarray, n: int, step: float, iterations: int,
                   Y: np.ndarray) -> np.ndarray:
    """``iterations`` steps of the uniform Laplacian flow on ``Y`` (n, 3), in place.

    The compiled counterpart of the uniform branch of
    :func:`voroskel.skeleton.smoothing.laplacian_smooth` (bit for bit: each row summed in the
    order of its sparse product): ``edges`` (k, 2) are the neighbour pairs, each once.
    ``Y`` must be a C-contiguous float64 array; it is returned.
    """
    lib = _built()
    if Y.dtype != np.float64 or not Y.flags.c_contiguous or Y.shape != (n, 3):
        raise ValueError("uniform_smooth: Y must be a C-contiguous (n, 3) float64 array")
    lib.uniform_smooth(np.ascontiguousarray(edges, dtype=np.int64).reshape(-1, 2),
                            int(n), float(step), int(iterations), Y)
    return Y


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Area-weighted triangle normals, the compiled counterpart of
    :func:`voroskel.mesh.orientation.face_normals` (bit for bit), (m, 3) float64."""
    lib = _built()
    F64 = np.ascontiguousarray(F, dtype=np.int64)
    out = np.empty((len(F64), 3))
    lib.face_normals(np.ascontiguousarray(V, dtype=np.float64), F64, out)
    return out


def edges_from_twins(F: np.ndarray, twin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenMesh's ``(edges, edge_faces)`` from the halfedge twins, the compiled
    counterpart of :func:`voroskel.mesh.topology._edges_from_twins`; (k, 2) int64 each."""
    lib = _built()
    twin = np.ascontiguousarray(twin, dtype=np.int64)
    # one edge per boundary halfedge and one per pair of twins
    boundary = int(np.count_nonzero(twin < 0))
    k = boundary + (len(twin) - boundary) // 2
    edges = np.empty((k, 2), dtype=np.int64)
    edge_faces = np.empty((k, 2), dtype=np.int64)
    lib.edges_from_twins(np.ascontiguousarray(F, dtype=np.int64), twin, edges,
                              edge_faces)
    return edges, edge_faces


def chain_walk(n_nodes: int, edges: np.ndarray, is_end: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray] | None:
    """The chains of :func:`voroskel.mesh.adjacency.polylines` over nodes of degree one or two.

    Returns ``(seq, offsets)``: the nodes chain after chain, each from its smallest end
    node (a cycle: its smallest node) on to the smaller unvisited neighbour, chains in
    increasing order of their start; chain ``i`` is ``seq[offsets[i]:offsets[i + 1]]``.
    None if a node has more than two edges.
    """
    lib = _built()
    E = np.ascontiguousarray(edges, dtype=np.int64).reshape(-1, 2)
    ends = np.ascontiguousarray(is_end, dtype=np.bool_)
    seq = np.empty(2 * len(E) + 1, dtype=np.int64)
    offsets = np.empty(len(E) + 2, dtype=np.int64)
    chains = lib.chain_walk(int(n_nodes), E, ends, seq, offsets)
    if chains < 0:
        return None
    return seq[: offsets[chains]], offsets[: chains + 1]


def corner_sums(F: np.ndarray, weights: np.ndarray, n: int) -> np.ndarray:
    """Per vertex, the sum of ``weights`` (m, 3) over its triangles, (n, 3) float64.

    The compiled counterpart of the bincounts of
    :func:`voroskel.mesh.orientation.vertex_normals` (bit for bit: corner 0's sums, then
    corner 1's, then corner 2's, each in triangle order).
    """
    lib = _built()
    out = np.empty((int(n), 3))
    lib.corner_sums(np.ascontiguousarray(F, dtype=np.int64),
                         np.ascontiguousarray(weights, dtype=np.float64), int(n), out)
    return out


def crest_fit(which: int, fit: dict[str, Any], rows: np.ndarray) -> None:
    """One pass of the curvature fits of :class:`voroskel.robust.crests._Fitter` over ``rows``.

    The compiled counterpart of ``_Fitter.quadric`` (``which`` 0: writes ``k1``, ``k2``,
    ``d1``, ``d2``, ``foot``, ``keep``) and ``_Fitter.kfield`` (1: reads those and
    ``k32``, writes ``e1``, ``e2``, ``k1ss``, ``k2ss``), bit for bit. The GIL is released,
    so calls on disjoint ``rows`` may run in threads at once.

    Parameters
    ----------
    which : {0, 1}
    fit : dict
        The fitter's arrays, written in place: ``P``, ``N``, ``foot`` (3, n) float32,
        ``k32`` (2, n) float32, ``indptr`` (n + 1,) int64, ``indices`` int32, ``keep``
        uint8 per index, ``k1``, ``k2``, ``e1``, ``e2``, ``k1ss``, ``k2ss`` (n,) and
        ``d1``, ``d2`` (n, 3) float64, all C-contiguous; and the numbers ``cut``,
        ``wd_scale`` (float32 values), ``rho``, ``rho2``.
    rows : (r,) int64 array
        The centres.
    """
    lib = _built()
    kinds = {"P": np.float32, "N": np.float32, "foot": np.float32, "k32": np.float32,
             "indptr": np.int64, "indices": np.int32, "keep": np.uint8}
    for name in ("P", "N", "indptr", "indices", "k1", "k2", "d1", "d2", "foot", "keep",
                 "k32", "e1", "e2", "k1ss", "k2ss"):
        a = fit[name]
        if a.dtype != kinds.get(name, np.float64) or not a.flags.c_contiguous:
            raise ValueError(f"crest_fit: {name} must be C-contiguous {kinds.get(name, 'float64')}")
    lib.crest_fit(int(which), fit["P"], fit["N"], fit["indptr"], fit["indices"],
                  np.ascontiguousarray(rows, dtype=np.int64), float(fit["cut"]),
                  float(fit["wd_scale"]), float(fit["rho"]), float(fit["rho2"]), fit["k1"],
                  fit["k2"], fit["d1"], fit["d2"], fit["foot"], fit["keep"], fit["k32"],
                  fit["e1"], fit["e2"], fit["k1ss"], fit["k2ss"])


def ball_rows(pairs: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR rows of every point's ball from its pairs, the point itself included.

    The compiled counterpart of the COO -> CSR pass in :func:`voroskel.robust.crests._ball`:
    row ``i`` lists, in pair order, the partners of the pairs ``(i, j)``, then of the
    pairs ``(j, i)``, then ``i``.

    Parameters
    ----------
    pairs : (m, 2) int array
        Each unordered pair once.
    n : int
        Number of points.

    Returns
    -------
    indptr : (n + 1,) int64 array
    indices : (2 m + n,) int32 array
    """
    pairs = np.ascontiguousarray(pairs, dtype=np.int32)
    indptr = np.empty(n + 1, dtype=np.int64)
    indices = np.empty(2 * len(pairs) + n, dtype=np.int32)
    _built().ball_rows(pairs, int(n), indptr, indices)
    return indptr, indices


def pair_sums(pairs: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """``Σ_j Q[j]`` over each point's pairs, both ways, plus its own row.

    The compiled counterpart of the sparse products of
    :func:`voroskel.robust.creases.ball_sums`, bit for bit: ``up @ Q + up.T @ Q + Q`` with
    ``up`` the COO matrix of ones at the pairs (scipy adds in pair order).

    Parameters
    ----------
    pairs : (m, 2) int array
        Each unordered pair once, as ``cKDTree.query_pairs`` gives them.
    Q : (n, k) float array

    Returns
    -------
    (n, k) float64 array
    """
    Q = np.ascontiguousarray(Q, dtype=np.float64)
    if Q.ndim != 2 or Q.shape[1] == 0:
        raise ValueError(f"pair_sums: Q must be (n, k) with k > 0, got {Q.shape}")
    out = np.empty_like(Q)
    _built().pair_sums(np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2), Q,
                       Q.shape[1], out)
    return out


def face_edge_rows(edge_faces: np.ndarray, nf: int) -> np.ndarray | None:
    """The edges of every face, ascending, (nf, 3) int64; None unless every face has
    exactly three (the caller's numpy path then decides).

    The compiled counterpart of the stable sort in :class:`voroskel.robust.crests._Mesh`.
    """
    out = np.empty((int(nf), 3), dtype=np.int64)
    status = _built().face_edge_rows(np.ascontiguousarray(edge_faces, dtype=np.int64), out)
    return out if status == 0 else None


def pairs_within(X: np.ndarray, pairs: np.ndarray, radius: float) -> np.ndarray:
    """The pairs, in order, whose points are within ``radius``: the compiled
    counterpart of :func:`voroskel.robust.creases.pairs_within`, bit for bit.

    Parameters
    ----------
    X : (n, 3) float array
    pairs : (m, 2) int array
    radius : float

    Returns
    -------
    (k, 2) int64 array
    """
    pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2)
    out = np.empty_like(pairs)
    k = _built().pairs_within(np.ascontiguousarray(X, dtype=np.float64), pairs,
                              float(radius) * float(radius), out)
    return out[:k]


def _symmetric(acc: np.ndarray, d: int) -> np.ndarray:
    """(k, d, d) symmetric matrices from the first columns of ``acc``: their upper
    triangles row by row, as the kernels write them."""
    G = np.empty((len(acc), d, d))
    x = 0
    for a in range(d):
        for b in range(a, d):
            G[:, a, b] = G[:, b, a] = acc[:, x]
            x += 1
    return G


def quadric_sums(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray,
                 w: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray]:
    """The per-centre sums of :func:`voroskel.robust.noise.quadric_residuals`, in one pass.

    Bit for bit its bincounts (the same products, added in point order).

    Parameters
    ----------
    row : (p,) int array
        The centre (0 … k-1) of every point.
    t, s, z, w : (p,) float arrays
    k : int

    Returns
    -------
    G : (k, 6, 6) float array
        Sums of ``w b_a b_c`` for the terms ``b = 1, t, t², s², s, s t``.
    rhs : (k, 6) float array
        Sums of ``w b_a z``.
    zz : (k,) float array
        Sums of ``w z z``.
    count : (k,) int64 array
    """
    cols = [np.ascontiguousarray(a, dtype=np.float64) for a in (t, s, z, w)]
    acc = np.empty((int(k), 28))
    count = np.empty(int(k), dtype=np.int64)
    _built().quadric_sums(np.ascontiguousarray(row, dtype=np.int64), *cols, acc, count)
    return _symmetric(acc, 6), acc[:, 21:27].copy(), acc[:, 27].copy(), count


def wedge_sums(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray,
               w: np.ndarray, k: int, K: int, first: float, step: float
               ) -> dict[str, np.ndarray]:
    """The per-centre sums of the crease wedge fits, in one pass over the points.

    The compiled counterpart of :func:`voroskel.robust.creases._wedge_sums`, bit for bit (the
    same products, added in point order as its bincounts add them).

    Parameters
    ----------
    row : (p,) int array
        The centre (0 … k-1) of every point.
    t, s, z, w : (p,) float arrays
    k : int
        Number of centres.
    K : int
        Number of offsets; the t-cells are ``floor((t - first) / step) + 1`` in 0 … K.
    first, step : float
        The first offset and the offsets' step.

    Returns
    -------
    dict
        The fields of ``voroskel.robust.creases._WedgeSums`` by name.
    """
    cols = [np.ascontiguousarray(a, dtype=np.float64) for a in (t, s, z, w)]
    acc = np.empty((int(k), 31))
    count = np.empty(int(k), dtype=np.int64)
    cells = np.empty((2, int(k), int(K) + 1, 6))
    _built().wedge_sums(np.ascontiguousarray(row, dtype=np.int64), *cols, int(K),
                        float(first), float(step), acc, count, cells)
    columns = {"w": 20, "wzz": 21, "wzt2": 27, "wt4": 28, "wt2": 29, "wt": 30}
    return {"G": _symmetric(acc, 5), "bx": acc[:, 15:20].copy(), "g_q": acc[:, 22:27].copy(),
            **{name: acc[:, c].copy() for name, c in columns.items()},
            "count": count, "cells": cells}


def text_rows(block: bytes, ncols: int, integer: bool) -> np.ndarray | None:
    """Rows of whitespace-separated numbers as ``numpy.loadtxt`` reads them, or None.

    The first ``ncols`` numbers of every non-blank line (0: all, as many on every line
    as on the first), float64 or (``integer``) int64: the compiled fast path of
    :func:`voroskel.mesh.read._rows`. None wherever it could read differently from
    numpy (an unusual token, a comment, ragged rows; see ``text_rows`` in
    ``_kernels.c``): the caller then asks numpy.

    Parameters
    ----------
    block : bytes
    ncols : int
    integer : bool

    Returns
    -------
    (rows, ncols) array or None
    """
    got = _built().text_rows(block, int(ncols), int(bool(integer)))
    if got is None:
        return None
    data, width = got
    return np.frombuffer(data, dtype=np.int64 if integer else np.float64).reshape(-1, width)


def touching(tets: np.ndarray, flags: np.ndarray) -> np.ndarray:
    """Indices, ascending, of the tetrahedra with a corner whose flag is set.

    The compiled counterpart of ``np.unique(np.flatnonzero(flags[tets.ravel()]) // 4)``
    in :func:`voroskel.skeleton.poles.classify_poles`.

    Parameters
    ----------
    tets : (m, 4) int array
    flags : (n,) bool array

    Returns
    -------
    (k,) int64 array
    """
    tets = np.ascontiguousarray(tets, dtype=np.int32)
    out = np.empty(len(tets), dtype=np.int64)
    k = _built().touching(tets, np.ascontiguousarray(flags, dtype=np.uint8), out)
    return out[:k].copy()


def locally_delaunay(points: np.ndarray, tets: np.ndarray, neighbors: np.ndarray,
                     centers: np.ndarray, radii: np.ndarray, chosen: np.ndarray
                     ) -> np.ndarray:
    """For each chosen tetrahedron: no opposite neighbour vertex inside its circumsphere.

    The compiled counterpart of :func:`voroskel.skeleton.poles._locally_delaunay`, the same
    comparisons on the same doubles, in one pass without its temporaries.

    Parameters
    ----------
    points : (n, 3) float array
    tets, neighbors : (m, 4) int arrays
    centers : (m, 3) float array
    radii : (m,) float array
    chosen : (c,) int array

    Returns
    -------
    (c,) bool array
    """
    good = np.ones(len(chosen), dtype=np.uint8)
    _built().locally_delaunay(
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(tets, dtype=np.int32),
        np.ascontiguousarray(neighbors, dtype=np.int32),
        np.ascontiguousarray(centers, dtype=np.float64),
        np.ascontiguousarray(radii, dtype=np.float64),
        np.ascontiguousarray(chosen, dtype=np.int64), good)
    return good.view(bool)
