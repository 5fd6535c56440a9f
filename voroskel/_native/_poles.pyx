"""Compiled kernels of the pole stage: the farthest Voronoi vertices and the empty-ball
check.

Each is the counterpart of numpy code in :mod:`voroskel.skeleton.poles` (named in its
docstring), which stays the reference: the outputs are the same up to the documented
rounding case. Arguments are C-contiguous arrays of the stated types; indices are
checked here. The GIL is released.
"""

from libc.math cimport INFINITY, isfinite, sqrt
from libc.stdint cimport int32_t, int64_t

import numpy as np


def farthest(Py_ssize_t n, const int32_t[:, ::1] tets, const double[::1] radii,
             int side=0, const double[:, ::1] centers=None,
             const double[:, ::1] points=None, const double[:, ::1] directions=None):
    """Index of the incident tetrahedron of largest finite radius per point, -1 if none.

    Counterpart of :func:`voroskel.skeleton.poles._farthest`, ties to the lowest
    tetrahedron index. With ``side`` -1 (+1), tetrahedron ``t`` counts for its corner
    ``v`` only where ``(c_t - v) . d_v`` is negative (positive), ``c_t = centers[t]``,
    ``v = points[v]``, ``d_v = directions[v]`` (the masks of ``poles._sides``; a value
    that rounds to zero one way and not the other may be counted differently).

    Returns
    -------
    (n,) int64 array
    """
    cdef Py_ssize_t m = tets.shape[0], t, v
    if radii.shape[0] != m:
        raise ValueError("farthest: radii of another length than tets")
    if side and (centers is None or points is None or directions is None
                 or centers.shape[0] != m or points.shape[0] != n
                 or directions.shape[0] != n):
        raise ValueError("farthest: a side test needs centers (m, 3), points and "
                         "directions (n, 3)")
    best_arr = np.full(n, -1, dtype=np.int64)
    cdef int64_t[::1] best = best_arr
    cdef double[::1] best_r = np.full(n, -INFINITY)
    cdef double[::1] offset = np.zeros(n if side else 0)
    cdef double r, s
    cdef int32_t w
    cdef int k, status = 0
    with nogil:
        if side:
            for v in range(n):
                offset[v] = (points[v, 0] * directions[v, 0] + points[v, 1] * directions[v, 1]
                             + points[v, 2] * directions[v, 2])
        for t in range(m):
            r = radii[t]
            if not isfinite(r):
                continue
            for k in range(4):
                w = tets[t, k]
                if w < 0 or w >= n:
                    status = -1
                    break
                if not r > best_r[w]:
                    continue
                if side:  # only for a tetrahedron that would win
                    s = (centers[t, 0] * directions[w, 0] + centers[t, 1] * directions[w, 1]
                         + centers[t, 2] * directions[w, 2]) - offset[w]
                    if not (s < 0 if side < 0 else s > 0):
                        continue
                best_r[w] = r
                best[w] = t
    if status:
        raise ValueError("farthest: a vertex index out of range")
    return best_arr


def locally_delaunay(const double[:, ::1] points, const int32_t[:, ::1] tets,
                     const int32_t[:, ::1] neighbors, const double[:, ::1] centers,
                     const double[::1] radii, const int64_t[::1] chosen,
                     double tolerance):
    """For each chosen tetrahedron: no opposite neighbour vertex inside its sphere.

    Counterpart of :func:`voroskel.skeleton.poles._locally_delaunay`: a vertex is inside
    when nearer the centre than ``radii[t] * (1 - tolerance)``.

    Returns
    -------
    (c,) bool array
    """
    cdef Py_ssize_t n = points.shape[0], m = tets.shape[0], c = chosen.shape[0], i
    if neighbors.shape[0] != m or centers.shape[0] != m or radii.shape[0] != m:
        raise ValueError("locally_delaunay: arrays of inconsistent lengths")
    good_arr = np.ones(c, dtype=bool)
    cdef char[::1] good = good_arr.view(np.int8)
    cdef double shrink = 1.0 - tolerance, dx, dy, dz
    cdef int64_t t
    cdef int32_t u, o
    cdef int k, j, q, status = 0
    with nogil:
        for i in range(c):
            t = chosen[i]
            if t < 0 or t >= m:
                status = -1
                break
            for k in range(4):  # good is an AND over the faces: any order
                u = neighbors[t, k]
                if u < 0:
                    continue
                if u >= m:
                    status = -1
                    break
                j = 0  # the corner of u opposite the shared face (numpy's argmax)
                for q in range(4):
                    if neighbors[u, q] == t:
                        j = q
                        break
                o = tets[u, j]
                if o < 0 or o >= n:
                    status = -1
                    break
                dx = points[o, 0] - centers[t, 0]
                dy = points[o, 1] - centers[t, 1]
                dz = points[o, 2] - centers[t, 2]
                if sqrt(dx * dx + dy * dy + dz * dz) < radii[t] * shrink:
                    good[i] = 0
                    break
            if status:
                break
    if status:
        raise ValueError("locally_delaunay: an index out of range")
    return good_arr
