"""Compiled kernels of the Voronoi stages: circumcenters and the choice of the poles.

Each is the counterpart of numpy code in :mod:`voroskel.skeleton.voronoi` or
:mod:`voroskel.skeleton.poles` (named in its docstring), which stays the reference:
integer outputs are the same up to the documented ties of rounding, floating ones
agree to rounding. Arguments are C-contiguous arrays of the stated types; indices are
checked here. The GIL is released, so calls on disjoint parts may run in threads.
"""

from libc.math cimport INFINITY, NAN, fabs, isfinite, sqrt
from libc.stdint cimport int32_t, int64_t

import numpy as np


cdef inline void _sort4(int32_t *q) noexcept nogil:
    # a five-comparison sorting network, as voronoi._sorted_corners
    cdef int32_t x
    if q[1] < q[0]:
        x = q[0]; q[0] = q[1]; q[1] = x
    if q[3] < q[2]:
        x = q[2]; q[2] = q[3]; q[3] = x
    if q[2] < q[0]:
        x = q[0]; q[0] = q[2]; q[2] = x
    if q[3] < q[1]:
        x = q[1]; q[1] = q[3]; q[3] = x
    if q[2] < q[1]:
        x = q[1]; q[1] = q[2]; q[2] = x


def circumcenters(const double[:, ::1] points, const int32_t[:, ::1] tets,
                  double degenerate_tolerance, double[:, ::1] centers,
                  double[::1] radii, char[::1] ok):
    """Fill ``centers`` (m, 3), ``radii`` (m,) and ``ok`` (m,) for ``tets`` (m, 4).

    Counterpart of :func:`voroskel.skeleton.voronoi.circumcenters` (see its Notes): the
    corners sorted, the edges ``b, c, d`` from the first; a tetrahedron with
    ``|det| <= degenerate_tolerance * |b| |c| |d|`` gets a NaN centre and radius.
    ``ok`` is a bool array seen as bytes.
    """
    cdef Py_ssize_t n = points.shape[0], m = tets.shape[0], t
    if centers.shape[0] != m or radii.shape[0] != m or ok.shape[0] != m:
        raise ValueError("circumcenters: outputs of another length than tets")
    cdef int32_t q[4]
    cdef const double *A
    cdef const double *B
    cdef const double *C
    cdef const double *D
    cdef double bx, by, bz, cx, cy, cz, dx, dy, dz, u1, u2, u3, v1, v2, v3, w1, w2, w3
    cdef double det, bb, cc, dd, inv, ox, oy, oz
    cdef int status = 0
    with nogil:
        for t in range(m):
            q[0], q[1], q[2], q[3] = tets[t, 0], tets[t, 1], tets[t, 2], tets[t, 3]
            _sort4(q)
            if q[0] < 0 or q[3] >= n:
                status = -1
                break
            A, B = &points[q[0], 0], &points[q[1], 0]
            C, D = &points[q[2], 0], &points[q[3], 0]
            bx, by, bz = B[0] - A[0], B[1] - A[1], B[2] - A[2]
            cx, cy, cz = C[0] - A[0], C[1] - A[1], C[2] - A[2]
            dx, dy, dz = D[0] - A[0], D[1] - A[1], D[2] - A[2]
            u1, u2, u3 = cy * dz - cz * dy, cz * dx - cx * dz, cx * dy - cy * dx
            v1, v2, v3 = dy * bz - dz * by, dz * bx - dx * bz, dx * by - dy * bx
            w1, w2, w3 = by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx
            det = bx * u1 + by * u2 + bz * u3
            bb = bx * bx + by * by + bz * bz
            cc = cx * cx + cy * cy + cz * cz
            dd = dx * dx + dy * dy + dz * dz
            ok[t] = fabs(det) > degenerate_tolerance * sqrt(bb * cc * dd)
            inv = 0.5 / det if ok[t] else NAN
            ox = (bb * u1 + cc * v1 + dd * w1) * inv
            oy = (bb * u2 + cc * v2 + dd * w2) * inv
            oz = (bb * u3 + cc * v3 + dd * w3) * inv
            centers[t, 0], centers[t, 1], centers[t, 2] = A[0] + ox, A[1] + oy, A[2] + oz
            radii[t] = sqrt(ox * ox + oy * oy + oz * oz)
    if status:
        raise ValueError("circumcenters: a vertex index out of range")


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


def touching(const int32_t[:, ::1] tets, const char[::1] flags):
    """Indices, ascending, of the tetrahedra with a corner whose flag is set, int64.

    Counterpart of ``np.unique(np.flatnonzero(flags[tets.ravel()]) // 4)`` in
    :func:`voroskel.skeleton.poles.classify_poles`; ``flags`` a bool array seen as bytes.
    """
    cdef Py_ssize_t m = tets.shape[0], n = flags.shape[0], t, count = 0
    out_arr = np.empty(m, dtype=np.int64)
    cdef int64_t[::1] out = out_arr
    cdef int32_t w
    cdef int k, hit, status = 0
    with nogil:
        for t in range(m):
            hit = 0
            for k in range(4):
                w = tets[t, k]
                if w < 0 or w >= n:
                    status = -1
                    break
                hit = hit | (flags[w] != 0)
            if status:
                break
            if hit:
                out[count] = t
                count += 1
    if status:
        raise ValueError("touching: a vertex index out of range")
    return out_arr[:count].copy()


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
