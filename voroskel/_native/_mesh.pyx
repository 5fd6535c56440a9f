"""Compiled kernels of the mesh stages: halfedge twins, fans, edges, components and the
chains of the polylines.

Each is the counterpart of numpy code at its call site (named in its docstring), which
stays the reference: integer outputs are the same, floating ones agree to rounding.
Arguments are C-contiguous arrays of the stated types; indices are checked here.
"""

from libc.stdint cimport int32_t, int64_t

import numpy as np


cdef inline int64_t _root(int64_t[::1] parent, int64_t x) noexcept nogil:
    while parent[x] != x:
        parent[x] = parent[parent[x]]  # path halving
        x = parent[x]
    return x


cdef inline void _union(int64_t[::1] parent, int64_t a, int64_t b) noexcept nogil:
    # the root of a set stays its smallest node
    a = _root(parent, a)
    b = _root(parent, b)
    if a < b:
        parent[b] = a
    elif b < a:
        parent[a] = b


def halfedge_twins(const int32_t[:, ::1] F, Py_ssize_t n):
    """The opposite halfedge of every halfedge (``3 f + k``), -1 on the boundary.

    Counterpart of the sort in :func:`voroskel.mesh.topology.check_clean`: halfedges
    grouped by tail (a counting sort), a twin looked up among those leaving the head.

    Parameters
    ----------
    F : (f, 3) int32 array
        Triangles of ``n`` vertices.
    n : int

    Returns
    -------
    (3 f,) int64 array, or None where a directed side repeats.
    """
    cdef Py_ssize_t h3 = 3 * F.shape[0], h, i, v
    if h3 == 0:
        return np.empty(0, dtype=np.int64)
    cdef const int32_t* tail = &F[0, 0]  # halfedge h leaves tail[h]
    cdef int64_t[::1] start = np.zeros(n + 1, dtype=np.int64)
    cdef int64_t[::1] order = np.empty(h3, dtype=np.int64)
    cdef int32_t[::1] head = np.empty(h3, dtype=np.int32)
    twin_arr = np.full(h3, -1, dtype=np.int64)
    cdef int64_t[::1] twin = twin_arr
    cdef int status = 0
    cdef int32_t a, b
    cdef int64_t g
    with nogil:
        for h in range(h3):
            head[h] = tail[h - h % 3 + (h % 3 + 1) % 3]
            if tail[h] < 0 or tail[h] >= n:
                status = -1
                break
            start[tail[h] + 1] += 1
        if status == 0:
            for v in range(n):
                start[v + 1] += start[v]
            for h in range(h3):  # start[v] runs to the end of v's group
                order[start[tail[h]]] = h
                start[tail[h]] += 1
            for v in range(n, 0, -1):
                start[v] = start[v - 1]
            start[0] = 0
        for h in range(h3 if status == 0 else 0):
            a, b = tail[h], head[h]
            for i in range(start[a], start[a + 1]):
                g = order[i]
                if g != h and head[g] == b:
                    status = 1
                    break
            if status:
                break
            for i in range(start[b], start[b + 1]):
                if head[order[i]] == a:
                    twin[h] = order[i]
                    break
    if status < 0:
        raise ValueError("halfedge_twins: a vertex index out of range")
    return None if status else twin_arr


cdef inline int64_t _next_corner(const int64_t[::1] twin, int64_t c) noexcept nogil:
    # the corner of the same vertex across the side entering corner c
    return twin[c - c % 3 + (c % 3 + 2) % 3]


def one_fan_per_vertex(const int32_t[:, ::1] F, const int64_t[::1] twin, Py_ssize_t n):
    """True when no vertex has a closed fan of triangles beside another fan.

    Counterpart of :func:`voroskel.mesh.topology._one_fan_per_vertex` (pointer doubling
    there): the fans of a vertex are the chains of the map from a corner to the next
    around its vertex; every path is walked once from its start, and a vertex without
    path ends must be one cycle through all its corners.
    """
    cdef Py_ssize_t h3 = 3 * F.shape[0], c, v
    if twin.shape[0] != h3:
        raise ValueError("one_fan_per_vertex: twin must have 3 f entries")
    if h3 == 0:
        return True
    cdef const int32_t* corner = &F[0, 0]  # corner c is at vertex corner[c]
    cdef int64_t[::1] corners = np.zeros(n, dtype=np.int64)
    cdef int64_t[::1] on_path = np.zeros(n, dtype=np.int64)
    cdef int64_t[::1] ends = np.zeros(n, dtype=np.int64)
    cdef int64_t[::1] first = np.full(n, -1, dtype=np.int64)
    cdef char[::1] has_prev = np.zeros(h3, dtype=np.int8)
    cdef int status = 1
    cdef int64_t x, nx, steps
    cdef int32_t w
    with nogil:
        for c in range(h3):
            w = corner[c]
            nx = _next_corner(twin, c)
            if w < 0 or w >= n or nx >= h3 or (nx >= 0 and corner[nx] != w):
                status = -1
                break
            corners[w] += 1
            if first[w] < 0:
                first[w] = c
            if nx < 0:
                ends[w] += 1
            else:
                has_prev[nx] = 1
        for c in range(h3 if status == 1 else 0):
            if has_prev[c]:
                continue
            x, steps = c, 0
            while x >= 0 and steps <= corners[corner[c]]:
                steps += 1
                x = _next_corner(twin, x)
            on_path[corner[c]] += steps
        for v in range(n if status == 1 else 0):
            if corners[v] == 0:
                continue
            if ends[v] > 0:
                if on_path[v] != corners[v]:  # a cycle beside the paths
                    status = 0
                    break
                continue
            x, steps = first[v], 0
            while True:
                steps += 1
                x = _next_corner(twin, x)
                if x < 0 or x == first[v] or steps > corners[v]:
                    break
            if x != first[v] or steps != corners[v]:  # two cycles
                status = 0
                break
    if status < 0:
        raise ValueError("one_fan_per_vertex: bad vertex indices or twins")
    return status == 1


def edges_from_twins(const int64_t[:, ::1] F, const int64_t[::1] twin):
    """OpenMesh's ``(edges, edge_faces)``, (k, 2) int64 each, from the twins.

    Counterpart of :func:`voroskel.mesh.topology._edges_from_twins`: an edge is created
    by the first of its halfedges in halfedge order, oriented as it runs.
    """
    cdef Py_ssize_t h3 = 3 * F.shape[0], h, e = 0
    if twin.shape[0] != h3:
        raise ValueError("edges_from_twins: twin must have 3 f entries")
    cdef Py_ssize_t k = 0
    for h in range(h3):
        k += twin[h] < 0 or twin[h] > h
    edges_arr = np.empty((k, 2), dtype=np.int64)
    faces_arr = np.empty((k, 2), dtype=np.int64)
    cdef int64_t[:, ::1] edges = edges_arr, faces = faces_arr
    cdef int64_t t
    with nogil:
        for h in range(h3):
            t = twin[h]
            if 0 <= t <= h:  # its twin created the edge
                continue
            edges[e, 0] = F[h // 3, h % 3]
            edges[e, 1] = F[h // 3, (h % 3 + 1) % 3]
            faces[e, 0] = h // 3
            faces[e, 1] = t // 3 if t >= 0 else -1
            e += 1
    return edges_arr, faces_arr


def pair_components(const int64_t[:, ::1] pairs, Py_ssize_t n):
    """Component label of each of ``n`` nodes joined by ``pairs`` (k, 2), (n,) int32.

    Counterpart of scipy's ``connected_components`` in
    :func:`voroskel.mesh.topology.connected_labels`, by union-find: labels numbered in
    the order of each component's smallest node; a pair with a negative end joins
    nothing.
    """
    cdef Py_ssize_t e, i
    cdef int64_t a, b, r
    cdef int64_t[::1] parent = np.arange(n, dtype=np.int64)
    labels_arr = np.empty(n, dtype=np.int32)
    cdef int32_t[::1] labels = labels_arr
    cdef int32_t count = 0
    cdef int status = 0
    with nogil:
        for e in range(pairs.shape[0]):
            a, b = pairs[e, 0], pairs[e, 1]
            if a < 0 or b < 0:
                continue
            if a >= n or b >= n:
                status = -1
                break
            _union(parent, a, b)
        for i in range(n if status == 0 else 0):
            r = _root(parent, i)
            if r == i:
                labels[i] = count
                count += 1
            else:
                labels[i] = labels[r]
    if status:
        raise ValueError("pair_components: a node index out of range")
    return labels_arr


def chain_walk(Py_ssize_t n, const int64_t[:, ::1] edges, const char[::1] is_end):
    """The chains of :func:`voroskel.mesh.adjacency.polylines` over nodes of degree <= 2.

    Counterpart of its depth-first search (``_chains_by_search``): each chain starts at
    its smallest end node (a cycle: its smallest node) and goes on to the smaller
    unvisited neighbour; chains come in increasing order of their start.

    Returns
    -------
    (seq, offsets) : int64 arrays, chain ``i`` being ``seq[offsets[i]:offsets[i + 1]]``;
    or None where a node has more than two edges.
    """
    cdef Py_ssize_t k = edges.shape[0], e, v, s, pos = 0, chains = 0
    if is_end.shape[0] != n:
        raise ValueError("chain_walk: is_end must have n entries")
    cdef int64_t[:, ::1] nb = np.full((n, 2), -1, dtype=np.int64)
    cdef int64_t[::1] parent = np.arange(n, dtype=np.int64)
    cdef int64_t[::1] start = np.full(n, -1, dtype=np.int64)
    cdef char[::1] seen = np.zeros(n, dtype=np.int8)
    seq_arr = np.empty(2 * k, dtype=np.int64)
    off_arr = np.empty(k + 1, dtype=np.int64)
    cdef int64_t[::1] seq = seq_arr, off = off_arr
    cdef int64_t a, b, x, y, r, cur, nx
    cdef int side, status = 0
    with nogil:
        for e in range(k):
            a, b = edges[e, 0], edges[e, 1]
            if a < 0 or a >= n or b < 0 or b >= n:
                status = -1
                break
            for side in range(2):
                x = a if side == 0 else b
                y = b if side == 0 else a
                if nb[x, 0] < 0:
                    nb[x, 0] = y
                elif nb[x, 1] < 0:
                    nb[x, 1] = y
                else:
                    status = 1  # a third edge at a node
            _union(parent, a, b)
        for v in range(n if status == 0 else 0):
            # per component (its root is its smallest node): the smallest end node,
            # else the smallest node
            if nb[v, 0] < 0:
                continue
            r = _root(parent, v)
            if start[r] < 0:
                start[r] = v
            if is_end[v] and not is_end[start[r]]:
                start[r] = v
        for v in range(n if status == 0 else 0):
            if nb[v, 0] >= 0 and _root(parent, v) == v:
                seen[start[v]] = 2  # a start, walked in increasing order below
        for s in range(n if status == 0 else 0):
            if seen[s] != 2:
                continue
            off[chains] = pos
            chains += 1
            cur = s
            while cur >= 0:
                seq[pos] = cur
                pos += 1
                seen[cur] = 1
                nx = -1
                for side in range(2):
                    y = nb[cur, side]
                    if y >= 0 and seen[y] != 1 and (nx < 0 or y < nx):
                        nx = y
                cur = nx
        off[chains] = pos
    if status < 0:
        raise ValueError("chain_walk: a node index out of range")
    return None if status else (seq_arr[:pos], off_arr[:chains + 1])
