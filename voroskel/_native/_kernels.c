/*
 * Compiled kernels for the hot loops numpy cannot do in one pass (voroskel.kernels).
 *
 * Each kernel is the exact counterpart of a numpy function that stays the reference
 * (voroskel.poles._farthest and _sides): the same comparisons on the same doubles, so
 * the outputs are bit-identical with or without this module. It uses only the buffer
 * protocol (no numpy headers at build time); voroskel.kernels checks dtypes, shapes
 * and contiguity before calling in. Built with -ffp-contract=off so no multiply-add
 * is fused: a fused one would round differently from numpy.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <locale.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "_crestfit.h"

/*
 * farthest(tets, radii, best_t, centers, points, dirs, sign)
 *
 * For every point v, the index of the incident tetrahedron of largest finite radius
 * (ties to the lowest index: tetrahedra are visited in order and only a strictly
 * larger radius replaces the best), -1 if none. best_t (n, int64) comes in filled with
 * -1. With sign != 0 a tetrahedron t only counts for its corner v when
 * s = (c_t . d_v) - (p_v . d_v) has that sign (s < 0 for sign -1, s > 0 for +1);
 * centers (m, 3), points (n, 3) and dirs (n, 3) are float64 then, else ignored.
 * The side test runs only for a tetrahedron that would win, so most corners cost one
 * comparison.
 */
static PyObject *farthest(PyObject *self, PyObject *args) {
    Py_buffer tets, radii, best, centers, points, dirs;
    int sign;
    if (!PyArg_ParseTuple(args, "y*y*w*y*y*y*i", &tets, &radii, &best, &centers, &points,
                          &dirs, &sign))
        return NULL;
    const int32_t *T = (const int32_t *)tets.buf;
    const double *R = (const double *)radii.buf;
    int64_t *B = (int64_t *)best.buf;
    const double *C = (const double *)centers.buf;
    const double *P = (const double *)points.buf;
    const double *D = (const double *)dirs.buf;
    Py_ssize_t m = radii.len / (Py_ssize_t)sizeof(double);
    Py_ssize_t n = best.len / (Py_ssize_t)sizeof(int64_t);
    int ok = tets.len == 4 * m * (Py_ssize_t)sizeof(int32_t);
    if (ok && sign != 0)
        ok = centers.len == 3 * m * (Py_ssize_t)sizeof(double) &&
             points.len == 3 * n * (Py_ssize_t)sizeof(double) && dirs.len == points.len;
    if (ok) {
        Py_BEGIN_ALLOW_THREADS
        double *best_r = (double *)malloc((size_t)n * sizeof(double));
        double *offset = NULL;
        if (sign != 0) offset = (double *)malloc((size_t)n * sizeof(double));
        if (best_r == NULL || (sign != 0 && offset == NULL)) {
            ok = -1;
        } else {
            for (Py_ssize_t v = 0; v < n; v++) best_r[v] = -INFINITY;
            if (sign != 0)
                for (Py_ssize_t v = 0; v < n; v++)
                    offset[v] = P[3 * v] * D[3 * v] + P[3 * v + 1] * D[3 * v + 1] +
                                P[3 * v + 2] * D[3 * v + 2];
            for (Py_ssize_t t = 0; t < m; t++) {
                double r = R[t];
                if (!isfinite(r)) continue;
                for (int k = 0; k < 4; k++) {
                    int32_t v = T[4 * t + k];
                    if (v < 0 || v >= n || !(r > best_r[v])) continue;
                    if (sign != 0) {
                        const double *c = C + 3 * t, *d = D + 3 * (Py_ssize_t)v;
                        double s = (c[0] * d[0] + c[1] * d[1] + c[2] * d[2]) - offset[v];
                        if (sign < 0 ? !(s < 0) : !(s > 0)) continue;
                    }
                    best_r[v] = r;
                    B[v] = t;
                }
            }
        }
        free(best_r);
        free(offset);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&tets);
    PyBuffer_Release(&radii);
    PyBuffer_Release(&best);
    PyBuffer_Release(&centers);
    PyBuffer_Release(&points);
    PyBuffer_Release(&dirs);
    if (ok == 0) {
        PyErr_SetString(PyExc_ValueError, "farthest: arrays of inconsistent sizes");
        return NULL;
    }
    if (ok < 0) return PyErr_NoMemory();
    Py_RETURN_NONE;
}


/*
 * halfedge_twins(F, n, twin) -> 0 if clean, 1 if a directed side repeats
 *
 * F (f, 3) int32 triangles of n vertices; halfedge 3 f + k runs from F[f, k] to
 * F[f, (k + 1) % 3]. Fills twin (3 f, int64) with the opposite halfedge, -1 on the
 * boundary. A directed side met twice (two triangles wound the same way across an
 * edge, or a third triangle on it) makes the mesh unclean: the counterpart of the
 * sort in voroskel.topology.check_clean. Halfedges are grouped by tail with a
 * counting sort, and a twin is looked up among the few halfedges leaving the head.
 */
static PyObject *halfedge_twins(PyObject *self, PyObject *args) {
    Py_buffer faces, twins;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "y*nw*", &faces, &n, &twins)) return NULL;
    const int32_t *F = (const int32_t *)faces.buf;
    int64_t *twin = (int64_t *)twins.buf;
    Py_ssize_t h3 = faces.len / (Py_ssize_t)sizeof(int32_t);
    int status = (h3 % 3 == 0 && twins.len == h3 * (Py_ssize_t)sizeof(int64_t) && n >= 0)
                     ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        int64_t *start = (int64_t *)calloc((size_t)n + 1, sizeof(int64_t));
        int64_t *out = (int64_t *)malloc((size_t)(h3 > 0 ? h3 : 1) * sizeof(int64_t));
        int32_t *head = (int32_t *)malloc((size_t)(h3 > 0 ? h3 : 1) * sizeof(int32_t));
        if (start == NULL || out == NULL || head == NULL) {
            status = -1;
        } else {
            for (Py_ssize_t f3 = 0; f3 < h3; f3 += 3) { /* the vertex each halfedge enters */
                head[f3] = F[f3 + 1];
                head[f3 + 1] = F[f3 + 2];
                head[f3 + 2] = F[f3];
            }
            for (Py_ssize_t h = 0; h < h3 && status == 0; h++) {
                int32_t a = F[h];
                if (a < 0 || a >= n) status = -2;
                else start[a + 1]++;
            }
            if (status == 0) {
                for (Py_ssize_t v = 0; v < n; v++) start[v + 1] += start[v];
                /* the counting sort's cursor: start[v] moves to the end of v's group */
                for (Py_ssize_t h = 0; h < h3; h++) out[start[F[h]]++] = h;
                for (Py_ssize_t v = n; v > 0; v--) start[v] = start[v - 1];
                start[0] = 0;
                for (Py_ssize_t h = 0; h < h3 && status == 0; h++) {
                    int32_t a = F[h], b = head[h];
                    for (int64_t i = start[a]; i < start[a + 1]; i++) {
                        int64_t g = out[i];
                        if (g != h && head[g] == b) {
                            status = 1;
                            break;
                        }
                    }
                    int64_t tw = -1;
                    for (int64_t i = start[b]; i < start[b + 1]; i++) {
                        int64_t g = out[i];
                        if (head[g] == a) {
                            tw = g;
                            break;
                        }
                    }
                    twin[h] = tw;
                }
            }
        }
        free(start);
        free(out);
        free(head);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&faces);
    PyBuffer_Release(&twins);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "halfedge_twins: bad sizes or vertex indices");
        return NULL;
    }
    if (status == -1) return PyErr_NoMemory();
    return PyLong_FromLong(status);
}

/*
 * one_fan_per_vertex(F, twin, n) -> 1 if no vertex has a closed fan and another fan
 *
 * Corner c = 3 f + k (vertex F[f, k]) leads to the corner of the same vertex across
 * the side entering it: twin[3 f + (k + 2) % 3], -1 at a boundary. The fans of a
 * vertex are the chains of that map. A vertex with no chain end must be one cycle
 * through all its corners; a vertex with ends must have all its corners on paths.
 * The counterpart of voroskel.topology._one_fan_per_vertex (pointer doubling there).
 */
static PyObject *one_fan_per_vertex(PyObject *self, PyObject *args) {
    Py_buffer faces, twins;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "y*y*n", &faces, &twins, &n)) return NULL;
    const int32_t *F = (const int32_t *)faces.buf;
    const int64_t *twin = (const int64_t *)twins.buf;
    Py_ssize_t h3 = faces.len / (Py_ssize_t)sizeof(int32_t);
    int status = (h3 % 3 == 0 && twins.len == h3 * (Py_ssize_t)sizeof(int64_t) && n >= 0)
                     ? 1 : -2;
    if (status == 1) {
        Py_BEGIN_ALLOW_THREADS
        int64_t *corners = (int64_t *)calloc((size_t)n + 1, sizeof(int64_t));
        int64_t *on_path = (int64_t *)calloc((size_t)n + 1, sizeof(int64_t));
        int64_t *ends = (int64_t *)calloc((size_t)n + 1, sizeof(int64_t));
        int64_t *first = (int64_t *)malloc(((size_t)n + 1) * sizeof(int64_t));
        char *has_prev = (char *)calloc((size_t)(h3 > 0 ? h3 : 1), 1);
        if (!corners || !on_path || !ends || !first || !has_prev) {
            status = -1;
        } else {
            for (Py_ssize_t v = 0; v < n; v++) first[v] = -1;
            for (Py_ssize_t c = 0; c < h3 && status == 1; c++) {
                int32_t v = F[c];
                int64_t nx = twin[c - c % 3 + (c % 3 + 2) % 3];
                if (v < 0 || v >= n || nx >= h3 || (nx >= 0 && F[nx] != v)) {
                    status = -2;
                    break;
                }
                corners[v]++;
                if (first[v] < 0) first[v] = c;
                if (nx < 0) ends[v]++;
                else has_prev[nx] = 1;
            }
            /* walk every path from its start: each path corner is visited once */
            for (Py_ssize_t c = 0; c < h3 && status == 1; c++) {
                if (has_prev[c]) continue;
                int32_t v = F[c];
                int64_t x = c, steps = 0;
                while (x >= 0 && steps <= corners[v]) {
                    steps++;
                    x = twin[x - x % 3 + (x % 3 + 2) % 3];
                }
                on_path[v] += steps;
            }
            for (Py_ssize_t v = 0; v < n && status == 1; v++) {
                if (corners[v] == 0) continue;
                if (ends[v] > 0) {
                    if (on_path[v] != corners[v]) status = 0; /* a cycle beside paths */
                } else {
                    int64_t x = first[v], steps = 0;
                    do {
                        steps++;
                        x = twin[x - x % 3 + (x % 3 + 2) % 3];
                    } while (x >= 0 && x != first[v] && steps <= corners[v]);
                    if (x != first[v] || steps != corners[v]) status = 0; /* two cycles */
                }
            }
        }
        free(corners);
        free(on_path);
        free(ends);
        free(first);
        free(has_prev);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&faces);
    PyBuffer_Release(&twins);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "one_fan_per_vertex: bad sizes or indices");
        return NULL;
    }
    if (status == -1) return PyErr_NoMemory();
    return PyBool_FromLong(status);
}


static int64_t find_root(int64_t *parent, int64_t x) {
    while (parent[x] != x) {
        parent[x] = parent[parent[x]]; /* path halving */
        x = parent[x];
    }
    return x;
}

/*
 * pair_components(pairs, n, labels) -> number of components
 *
 * Connected components of n nodes joined by the pairs (k, 2) int64 (a pair with a
 * negative end joins nothing), by union-find. labels (n, int32) are numbered in the
 * order of each component's smallest node, as scipy's connected_components numbers
 * them: the counterpart of voroskel.topology.face_components.
 */
static PyObject *pair_components(PyObject *self, PyObject *args) {
    Py_buffer pairs, labels;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "y*nw*", &pairs, &n, &labels)) return NULL;
    const int64_t *P = (const int64_t *)pairs.buf;
    int32_t *L = (int32_t *)labels.buf;
    Py_ssize_t k = pairs.len / (Py_ssize_t)(2 * sizeof(int64_t));
    int64_t count = 0;
    int status = (pairs.len == k * (Py_ssize_t)(2 * sizeof(int64_t)) &&
                  labels.len == n * (Py_ssize_t)sizeof(int32_t) && n >= 0 && n < INT32_MAX)
                     ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        int64_t *parent = (int64_t *)malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
        if (parent == NULL) {
            status = -1;
        } else {
            for (Py_ssize_t i = 0; i < n; i++) parent[i] = i;
            for (Py_ssize_t e = 0; e < k && status == 0; e++) {
                int64_t a = P[2 * e], b = P[2 * e + 1];
                if (a < 0 || b < 0) continue;
                if (a >= n || b >= n) {
                    status = -2;
                    break;
                }
                a = find_root(parent, a);
                b = find_root(parent, b);
                if (a < b) parent[b] = a;
                else if (b < a) parent[a] = b;
            }
            if (status == 0) {
                /* roots are the smallest node of their component: number them in order */
                for (Py_ssize_t i = 0; i < n; i++) {
                    int64_t r = find_root(parent, i);
                    if (r == i) L[i] = (int32_t)count++;
                    else L[i] = L[r];
                }
            }
        }
        free(parent);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&pairs);
    PyBuffer_Release(&labels);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "pair_components: bad sizes or node indices");
        return NULL;
    }
    if (status == -1) return PyErr_NoMemory();
    return PyLong_FromLongLong((long long)count);
}


/*
 * circumcenters(points, tets, tol, centers, radii, ok)
 *
 * The counterpart of voroskel.voronoi.circumcenters, operation for operation (the
 * same sums in the same order, so the same doubles): corners sorted by index, edge
 * vectors b, c, d from the first corner a, centre a + (|b|² c×d + |c|² d×b + |d|² b×c)
 * / (2 b·(c×d)). A tetrahedron with |det| <= tol sqrt(|b|²|c|²|d|²) is degenerate:
 * NaN centre and radius, ok 0. points (n, 3) float64, tets (m, 4) int32; the outputs
 * centers (m, 3) float64, radii (m,) float64, ok (m,) bool are filled.
 */
static PyObject *circumcenters(PyObject *self, PyObject *args) {
    Py_buffer points, tets, centers, radii, oks;
    double tol;
    if (!PyArg_ParseTuple(args, "y*y*dw*w*w*", &points, &tets, &tol, &centers, &radii, &oks))
        return NULL;
    const double *P = (const double *)points.buf;
    const int32_t *T = (const int32_t *)tets.buf;
    double *C = (double *)centers.buf, *R = (double *)radii.buf;
    char *OK = (char *)oks.buf;
    Py_ssize_t n = points.len / (Py_ssize_t)(3 * sizeof(double));
    Py_ssize_t m = tets.len / (Py_ssize_t)(4 * sizeof(int32_t));
    int status = (points.len == n * (Py_ssize_t)(3 * sizeof(double)) &&
                  tets.len == m * (Py_ssize_t)(4 * sizeof(int32_t)) &&
                  centers.len == m * (Py_ssize_t)(3 * sizeof(double)) &&
                  radii.len == m * (Py_ssize_t)sizeof(double) && oks.len == m) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t t = 0; t < m; t++) {
            int32_t q[4] = {T[4 * t], T[4 * t + 1], T[4 * t + 2], T[4 * t + 3]};
            int bad = 0;
            for (int k = 0; k < 4; k++) bad |= q[k] < 0 || q[k] >= n;
            if (bad) {
                status = -2;
                break;
            }
            /* the five-comparison network of voroskel.voronoi._sorted_corners */
            int32_t x, y;
            x = q[0] < q[1] ? q[0] : q[1]; y = q[0] < q[1] ? q[1] : q[0]; q[0] = x; q[1] = y;
            x = q[2] < q[3] ? q[2] : q[3]; y = q[2] < q[3] ? q[3] : q[2]; q[2] = x; q[3] = y;
            x = q[0] < q[2] ? q[0] : q[2]; y = q[0] < q[2] ? q[2] : q[0]; q[0] = x; q[2] = y;
            x = q[1] < q[3] ? q[1] : q[3]; y = q[1] < q[3] ? q[3] : q[1]; q[1] = x; q[3] = y;
            x = q[1] < q[2] ? q[1] : q[2]; y = q[1] < q[2] ? q[2] : q[1]; q[1] = x; q[2] = y;
            const double *A = P + 3 * (Py_ssize_t)q[0], *B = P + 3 * (Py_ssize_t)q[1];
            const double *Cc = P + 3 * (Py_ssize_t)q[2], *D = P + 3 * (Py_ssize_t)q[3];
            double ax = A[0], ay = A[1], az = A[2];
            double bx = B[0] - ax, by = B[1] - ay, bz = B[2] - az;
            double cx = Cc[0] - ax, cy = Cc[1] - ay, cz = Cc[2] - az;
            double dx = D[0] - ax, dy = D[1] - ay, dz = D[2] - az;
            double u1 = cy * dz - cz * dy, u2 = cz * dx - cx * dz, u3 = cx * dy - cy * dx;
            double v1 = dy * bz - dz * by, v2 = dz * bx - dx * bz, v3 = dx * by - dy * bx;
            double w1 = by * cz - bz * cy, w2 = bz * cx - bx * cz, w3 = bx * cy - by * cx;
            double det = bx * u1 + by * u2 + bz * u3;
            double bb = bx * bx + by * by + bz * bz;
            double cc = cx * cx + cy * cy + cz * cz;
            double dd = dx * dx + dy * dy + dz * dz;
            int good = fabs(det) > tol * sqrt(bb * cc * dd);
            double inv = good ? 0.5 / det : NAN;
            double ox = (bb * u1 + cc * v1 + dd * w1) * inv;
            double oy = (bb * u2 + cc * v2 + dd * w2) * inv;
            double oz = (bb * u3 + cc * v3 + dd * w3) * inv;
            C[3 * t] = ax + ox;
            C[3 * t + 1] = ay + oy;
            C[3 * t + 2] = az + oz;
            R[t] = sqrt(ox * ox + oy * oy + oz * oz);
            OK[t] = (char)good;
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&points);
    PyBuffer_Release(&tets);
    PyBuffer_Release(&centers);
    PyBuffer_Release(&radii);
    PyBuffer_Release(&oks);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "circumcenters: bad sizes or vertex indices");
        return NULL;
    }
    Py_RETURN_NONE;
}


static int cmp_int64(const void *a, const void *b) {
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

/*
 * uniform_smooth(edges, n, step, iterations, Y)
 *
 * The uniform Laplacian flow of voroskel.smoothing, iterations explicit steps on Y
 * (n, 3) float64 in place: y_i <- keep_i y_i + sum_j (step / deg_i) y_j over the
 * neighbours j of i along edges (k, 2) int64 (each edge once), keep_i = 1 - step
 * (1 where i has no neighbour). Each row is summed as the sparse product of the numpy
 * path sums it: from zero, the vertex itself first (left out where keep_i is 0), then
 * its neighbours in increasing order.
 */
static PyObject *uniform_smooth(PyObject *self, PyObject *args) {
    Py_buffer edges, ys;
    Py_ssize_t n;
    double step;
    int iterations;
    if (!PyArg_ParseTuple(args, "y*ndiw*", &edges, &n, &step, &iterations, &ys)) return NULL;
    const int64_t *E = (const int64_t *)edges.buf;
    double *Y = (double *)ys.buf;
    Py_ssize_t k = edges.len / (Py_ssize_t)(2 * sizeof(int64_t));
    int status = (edges.len == k * (Py_ssize_t)(2 * sizeof(int64_t)) &&
                  ys.len == n * (Py_ssize_t)(3 * sizeof(double)) && n >= 0) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        int64_t *start = (int64_t *)calloc((size_t)n + 1, sizeof(int64_t));
        int64_t *nb = (int64_t *)malloc((size_t)(2 * k > 0 ? 2 * k : 1) * sizeof(int64_t));
        double *Z = (double *)malloc((size_t)(n > 0 ? 3 * n : 1) * sizeof(double));
        if (!start || !nb || !Z) {
            status = -1;
        } else {
            for (Py_ssize_t e = 0; e < 2 * k && status == 0; e++) {
                if (E[e] < 0 || E[e] >= n) status = -2;
                else start[E[e] + 1]++;
            }
            if (status == 0) {
                for (Py_ssize_t v = 0; v < n; v++) start[v + 1] += start[v];
                for (Py_ssize_t e = 0; e < k; e++) {
                    nb[start[E[2 * e]]++] = E[2 * e + 1];
                    nb[start[E[2 * e + 1]]++] = E[2 * e];
                }
                for (Py_ssize_t v = n; v > 0; v--) start[v] = start[v - 1];
                start[0] = 0;
                for (Py_ssize_t v = 0; v < n; v++) {
                    int64_t a = start[v], b = start[v + 1];
                    if (b - a > 16) {
                        qsort(nb + a, (size_t)(b - a), sizeof(int64_t), cmp_int64);
                    } else {
                        for (int64_t i = a + 1; i < b; i++) { /* rows are short */
                            int64_t x = nb[i], j = i - 1;
                            while (j >= a && nb[j] > x) {
                                nb[j + 1] = nb[j];
                                j--;
                            }
                            nb[j + 1] = x;
                        }
                    }
                }
                double *src = Y, *dst = Z;
                for (int it = 0; it < iterations; it++) {
                    for (Py_ssize_t v = 0; v < n; v++) {
                        int64_t a = start[v], b = start[v + 1];
                        double deg = (double)(b - a);
                        double scale = b > a ? step / deg : 0.0;
                        double keep = b > a ? 1.0 - step : 1.0;
                        double s0 = 0.0, s1 = 0.0, s2 = 0.0;
                        if (keep != 0.0) {
                            s0 += keep * src[3 * v];
                            s1 += keep * src[3 * v + 1];
                            s2 += keep * src[3 * v + 2];
                        }
                        for (int64_t i = a; i < b; i++) {
                            const double *x = src + 3 * nb[i];
                            s0 += scale * x[0];
                            s1 += scale * x[1];
                            s2 += scale * x[2];
                        }
                        dst[3 * v] = s0;
                        dst[3 * v + 1] = s1;
                        dst[3 * v + 2] = s2;
                    }
                    double *t = src;
                    src = dst;
                    dst = t;
                }
                if (src != Y) memcpy(Y, src, (size_t)n * 3 * sizeof(double));
            }
        }
        free(start);
        free(nb);
        free(Z);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&edges);
    PyBuffer_Release(&ys);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "uniform_smooth: bad sizes or vertex indices");
        return NULL;
    }
    if (status == -1) return PyErr_NoMemory();
    Py_RETURN_NONE;
}


/*
 * face_normals(points, faces, out)
 *
 * Area-weighted triangle normals (b - a) x (c - a), the counterpart of
 * voroskel.orientation.face_normals (the same products and differences, so the same
 * doubles): points (n, 3) float64, faces (m, 3) int64, out (m, 3) float64.
 */
static PyObject *face_normals(PyObject *self, PyObject *args) {
    Py_buffer points, faces, outs;
    if (!PyArg_ParseTuple(args, "y*y*w*", &points, &faces, &outs)) return NULL;
    const double *P = (const double *)points.buf;
    const int64_t *F = (const int64_t *)faces.buf;
    double *O = (double *)outs.buf;
    Py_ssize_t n = points.len / (Py_ssize_t)(3 * sizeof(double));
    Py_ssize_t m = faces.len / (Py_ssize_t)(3 * sizeof(int64_t));
    int status = (points.len == n * (Py_ssize_t)(3 * sizeof(double)) &&
                  faces.len == m * (Py_ssize_t)(3 * sizeof(int64_t)) &&
                  outs.len == m * (Py_ssize_t)(3 * sizeof(double))) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t f = 0; f < m; f++) {
            int64_t a = F[3 * f], b = F[3 * f + 1], c = F[3 * f + 2];
            if (a < 0 || a >= n || b < 0 || b >= n || c < 0 || c >= n) {
                status = -2;
                break;
            }
            const double *A = P + 3 * a, *B = P + 3 * b, *C = P + 3 * c;
            double ux = B[0] - A[0], uy = B[1] - A[1], uz = B[2] - A[2];
            double vx = C[0] - A[0], vy = C[1] - A[1], vz = C[2] - A[2];
            O[3 * f] = uy * vz - uz * vy;
            O[3 * f + 1] = uz * vx - ux * vz;
            O[3 * f + 2] = ux * vy - uy * vx;
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&points);
    PyBuffer_Release(&faces);
    PyBuffer_Release(&outs);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "face_normals: bad sizes or vertex indices");
        return NULL;
    }
    Py_RETURN_NONE;
}

/*
 * edges_from_twins(faces, twin, edges, edge_faces)
 *
 * OpenMesh's edges from the halfedges (the counterpart of
 * voroskel.topology._edges_from_twins): an edge is created by the first of its
 * halfedges in halfedge order, oriented as it runs, with its face and the opposite
 * halfedge's face (-1 on the boundary). faces (f, 3) int64, twin (3 f) int64; edges and
 * edge_faces are (k, 2) int64 with k the number of edges (checked).
 */
static PyObject *edges_from_twins(PyObject *self, PyObject *args) {
    Py_buffer faces, twins, edges, efs;
    if (!PyArg_ParseTuple(args, "y*y*w*w*", &faces, &twins, &edges, &efs)) return NULL;
    const int64_t *F = (const int64_t *)faces.buf;
    const int64_t *T = (const int64_t *)twins.buf;
    int64_t *E = (int64_t *)edges.buf, *EF = (int64_t *)efs.buf;
    Py_ssize_t h3 = faces.len / (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t k = edges.len / (Py_ssize_t)(2 * sizeof(int64_t));
    int status = (twins.len == faces.len && efs.len == edges.len) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        Py_ssize_t e = 0;
        for (Py_ssize_t h = 0; h < h3; h++) {
            int64_t t = T[h];
            if (t >= 0 && t <= h) continue; /* its twin created the edge */
            if (t >= h3 || e >= k) {
                status = -2;
                break;
            }
            E[2 * e] = F[h];
            E[2 * e + 1] = F[h - h % 3 + (h % 3 + 1) % 3];
            EF[2 * e] = h / 3;
            EF[2 * e + 1] = t >= 0 ? t / 3 : -1;
            e++;
        }
        if (status == 0 && e != k) status = -2;
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&faces);
    PyBuffer_Release(&twins);
    PyBuffer_Release(&edges);
    PyBuffer_Release(&efs);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "edges_from_twins: bad sizes or twins");
        return NULL;
    }
    Py_RETURN_NONE;
}


/*
 * chain_walk(n_nodes, edges, is_end, seq, offsets) -> number of chains, -1 if a node
 * has more than two edges
 *
 * The chains of voroskel.features.polylines: nodes of degree one or two joined by
 * edges (k, 2) int64 make disjoint paths and cycles. Each chain starts at its smallest
 * end node (is_end, (n_nodes,) bool) or, for a cycle, at its smallest node, and goes
 * on to the smaller unvisited neighbour at every step; chains come in increasing order
 * of their start. That is the order of the depth-first search from a root joined to
 * every start that the numpy path runs. seq (>= nodes with an edge) and offsets
 * (>= chains + 1) are int64 outputs.
 */
static PyObject *chain_walk(PyObject *self, PyObject *args) {
    Py_buffer edges, ends, seqs, offs;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "ny*y*w*w*", &n, &edges, &ends, &seqs, &offs)) return NULL;
    const int64_t *E = (const int64_t *)edges.buf;
    const char *is_end = (const char *)ends.buf;
    int64_t *seq = (int64_t *)seqs.buf, *off = (int64_t *)offs.buf;
    Py_ssize_t k = edges.len / (Py_ssize_t)(2 * sizeof(int64_t));
    Py_ssize_t seq_cap = seqs.len / (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t off_cap = offs.len / (Py_ssize_t)sizeof(int64_t);
    long long chains = 0;
    int status = (ends.len == n && n >= 0) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        int64_t *nb = (int64_t *)malloc((size_t)(n > 0 ? 2 * n : 1) * sizeof(int64_t));
        int64_t *parent = (int64_t *)malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
        int64_t *start = (int64_t *)malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
        char *seen = (char *)calloc((size_t)(n > 0 ? n : 1), 1);
        if (!nb || !parent || !start || !seen) {
            status = -3;
        } else {
            for (Py_ssize_t v = 0; v < n; v++) {
                nb[2 * v] = nb[2 * v + 1] = -1;
                parent[v] = v;
                start[v] = -1;
            }
            for (Py_ssize_t e = 0; e < k && status == 0; e++) {
                int64_t a = E[2 * e], b = E[2 * e + 1];
                if (a < 0 || a >= n || b < 0 || b >= n) {
                    status = -2;
                    break;
                }
                int64_t ab[2] = {a, b};
                for (int s = 0; s < 2; s++) {
                    int64_t x = ab[s], y = ab[1 - s];
                    if (nb[2 * x] < 0) nb[2 * x] = y;
                    else if (nb[2 * x + 1] < 0) nb[2 * x + 1] = y;
                    else status = -1; /* a third edge at a node */
                }
                a = find_root(parent, a);
                b = find_root(parent, b);
                if (a < b) parent[b] = a;
                else if (b < a) parent[a] = b;
            }
            if (status == 0) {
                /* per component (its root is its smallest node): the smallest end node,
                   else the smallest node; nodes in increasing order see both first */
                for (Py_ssize_t v = 0; v < n; v++) {
                    if (nb[2 * v] < 0) continue;
                    int64_t r = find_root(parent, v);
                    if (start[r] < 0) start[r] = v; /* r itself: the smallest */
                    if (is_end[v] && !is_end[start[r]]) start[r] = v;
                }
                /* the chosen starts are later walked in increasing order: mark them */
                for (Py_ssize_t v = 0; v < n; v++) {
                    if (nb[2 * v] >= 0 && find_root(parent, v) == v) seen[start[v]] = 2;
                }
                Py_ssize_t pos = 0;
                for (Py_ssize_t s = 0; s < n && status == 0; s++) {
                    if (seen[s] != 2) continue;
                    if (chains + 1 >= off_cap) {
                        status = -2;
                        break;
                    }
                    off[chains++] = pos;
                    int64_t cur = s;
                    while (cur >= 0) {
                        if (pos >= seq_cap) {
                            status = -2;
                            break;
                        }
                        seq[pos++] = cur;
                        seen[cur] = 1;
                        int64_t p = nb[2 * cur], q = nb[2 * cur + 1], nx = -1;
                        if (p >= 0 && seen[p] != 1) nx = p;
                        if (q >= 0 && seen[q] != 1 && (nx < 0 || q < nx)) nx = q;
                        cur = nx;
                    }
                }
                if (status == 0) off[chains] = pos;
            }
        }
        free(nb);
        free(parent);
        free(start);
        free(seen);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&edges);
    PyBuffer_Release(&ends);
    PyBuffer_Release(&seqs);
    PyBuffer_Release(&offs);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "chain_walk: bad sizes or node indices");
        return NULL;
    }
    if (status == -3) return PyErr_NoMemory();
    if (status == -1) return PyLong_FromLong(-1);
    return PyLong_FromLongLong(chains);
}


/*
 * corner_sums(faces, weights, n, out)
 *
 * out[v] = ((0 + S0[v]) + S1[v]) + S2[v] per column, where Sk[v] sums weights[f] in
 * face order over the faces f whose corner k is v: the counterpart, sum for sum, of
 * the three bincounts per column in voroskel.orientation.vertex_normals. faces (m, 3)
 * int64, weights (m, 3) float64, out (n, 3) float64.
 */
static PyObject *corner_sums(PyObject *self, PyObject *args) {
    Py_buffer faces, weights, outs;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "y*y*nw*", &faces, &weights, &n, &outs)) return NULL;
    const int64_t *F = (const int64_t *)faces.buf;
    const double *W = (const double *)weights.buf;
    double *O = (double *)outs.buf;
    Py_ssize_t m = faces.len / (Py_ssize_t)(3 * sizeof(int64_t));
    int status = (faces.len == m * (Py_ssize_t)(3 * sizeof(int64_t)) &&
                  weights.len == m * (Py_ssize_t)(3 * sizeof(double)) &&
                  outs.len == n * (Py_ssize_t)(3 * sizeof(double)) && n >= 0) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        double *S = (double *)calloc((size_t)(n > 0 ? 9 * n : 1), sizeof(double));
        if (S == NULL) {
            status = -1;
        } else {
            for (Py_ssize_t f = 0; f < m && status == 0; f++) {
                for (int k = 0; k < 3; k++) {
                    int64_t v = F[3 * f + k];
                    if (v < 0 || v >= n) {
                        status = -2;
                        break;
                    }
                    double *acc = S + (size_t)k * 3 * n + 3 * v;
                    acc[0] += W[3 * f];
                    acc[1] += W[3 * f + 1];
                    acc[2] += W[3 * f + 2];
                }
            }
            if (status == 0) {
                for (Py_ssize_t v = 0; v < n; v++) {
                    for (int c = 0; c < 3; c++) {
                        double x = 0.0;
                        x += S[3 * v + c];
                        x += S[3 * n + 3 * v + c];
                        x += S[6 * n + 3 * v + c];
                        O[3 * v + c] = x;
                    }
                }
            }
            free(S);
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&faces);
    PyBuffer_Release(&weights);
    PyBuffer_Release(&outs);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "corner_sums: bad sizes or vertex indices");
        return NULL;
    }
    if (status == -1) return PyErr_NoMemory();
    Py_RETURN_NONE;
}

/*
 * crest_fit(which, P, N, indptr, indices, rows, cut, wd_scale, rho, rho2,
 *           k1, k2, d1, d2, foot, keep, k32, e1, e2, k1ss, k2ss)
 *
 * One pass of voroskel.crests._Fitter over the centres rows (int64): which = 0 the
 * quadric fits (writes k1, k2, d1, d2, foot, keep), 1 the k-field fits (reads foot,
 * keep, k32, d1, d2; writes e1, e2, k1ss, k2ss). See _crestfit.c. P, N, foot (3, n)
 * and k32 (2, n) float32; indptr (n + 1) int64; indices int32; keep uint8 per index;
 * the rest float64. The GIL is released: two calls on disjoint rows may run at once.
 */
static PyObject *crest_fit(PyObject *self, PyObject *args) {
    int which;
    Py_buffer b[16];
    CrestArgs A;
    if (!PyArg_ParseTuple(args, "iy*y*y*y*y*ffddw*w*w*w*w*w*y*w*w*w*w*", &which, &b[0], &b[1],
                          &b[2], &b[3], &b[4], &A.cut, &A.wd_scale, &A.rho, &A.rho2, &b[5],
                          &b[6], &b[7], &b[8], &b[9], &b[10], &b[11], &b[12], &b[13], &b[14],
                          &b[15]))
        return NULL;
    const Py_ssize_t F4 = (Py_ssize_t)sizeof(float), D8 = (Py_ssize_t)sizeof(double);
    Py_ssize_t n = b[5].len / D8;
    A.n = n;
    A.P = (const float *)b[0].buf;
    A.N = (const float *)b[1].buf;
    A.indptr = (const int64_t *)b[2].buf;
    A.indices = (const int32_t *)b[3].buf;
    A.rows = (const int64_t *)b[4].buf;
    A.nrows = b[4].len / (Py_ssize_t)sizeof(int64_t);
    A.k1 = (double *)b[5].buf;
    A.k2 = (double *)b[6].buf;
    A.d1 = (double *)b[7].buf;
    A.d2 = (double *)b[8].buf;
    A.foot = (float *)b[9].buf;
    A.keep = (unsigned char *)b[10].buf;
    A.k32 = (const float *)b[11].buf;
    A.e1 = (double *)b[12].buf;
    A.e2 = (double *)b[13].buf;
    A.k1ss = (double *)b[14].buf;
    A.k2ss = (double *)b[15].buf;
    Py_ssize_t nnz = b[3].len / (Py_ssize_t)sizeof(int32_t);
    int status = (which == 0 || which == 1) && b[0].len == 3 * n * F4 &&
                 b[1].len == 3 * n * F4 && b[2].len == (n + 1) * (Py_ssize_t)sizeof(int64_t) &&
                 b[6].len == n * D8 && b[7].len == 3 * n * D8 && b[8].len == 3 * n * D8 &&
                 b[9].len == 3 * n * F4 && b[10].len == nnz && b[11].len == 2 * n * F4 &&
                 b[12].len == n * D8 && b[13].len == n * D8 && b[14].len == n * D8 &&
                 b[15].len == n * D8 && A.indptr[0] == 0 && A.indptr[n] == nnz
                 ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t v = 0; v < n && status == 0; v++)
            if (A.indptr[v + 1] < A.indptr[v]) status = -2;
        if (status == 0) status = crest_pass(&A, which); /* checks rows and ball indices */
        Py_END_ALLOW_THREADS
    }
    for (int k = 0; k < 16; k++) PyBuffer_Release(&b[k]);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "crest_fit: bad sizes, balls or rows");
        return NULL;
    }
    if (status == -1) return PyErr_NoMemory();
    Py_RETURN_NONE;
}

/*
 * ball_rows(pairs, n, indptr, indices)
 *
 * CSR rows of the symmetric neighbour relation of pairs (m, 2) int32 (each unordered
 * pair once, as cKDTree.query_pairs lists them) plus every point itself, laid out as
 * scipy's COO -> CSR bucket pass lays out the entries (rows p0 -> p1 in pair order,
 * then p1 -> p0, then the point itself): voroskel.crests._ball. indptr (n + 1) int64,
 * indices (2 m + n) int32, both written.
 */
static PyObject *ball_rows(PyObject *self, PyObject *args) {
    Py_buffer pairs, ptr, idx;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "y*nw*w*", &pairs, &n, &ptr, &idx)) return NULL;
    const int32_t *P = (const int32_t *)pairs.buf;
    int64_t *R = (int64_t *)ptr.buf;
    int32_t *I = (int32_t *)idx.buf;
    Py_ssize_t m = pairs.len / (Py_ssize_t)(2 * sizeof(int32_t));
    int status = (n >= 0 && pairs.len == m * (Py_ssize_t)(2 * sizeof(int32_t)) &&
                  ptr.len == (n + 1) * (Py_ssize_t)sizeof(int64_t) &&
                  idx.len == (2 * m + n) * (Py_ssize_t)sizeof(int32_t)) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t v = 0; v <= n; v++) R[v] = 0;
        for (Py_ssize_t k = 0; k < 2 * m && status == 0; k++) {
            int32_t v = P[k];
            if (v < 0 || v >= n) status = -2;
            else R[v + 1]++;
        }
        if (status == 0) {
            for (Py_ssize_t v = 0; v < n; v++) R[v + 1] += R[v] + 1; /* + the point itself */
            int64_t *next = (int64_t *)malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
            if (next == NULL) {
                status = -1;
            } else {
                memcpy(next, R, (size_t)n * sizeof(int64_t));
                for (Py_ssize_t k = 0; k < m; k++) I[next[P[2 * k]]++] = P[2 * k + 1];
                for (Py_ssize_t k = 0; k < m; k++) I[next[P[2 * k + 1]]++] = P[2 * k];
                for (Py_ssize_t v = 0; v < n; v++) I[next[v]++] = (int32_t)v;
                free(next);
            }
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&pairs);
    PyBuffer_Release(&ptr);
    PyBuffer_Release(&idx);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "ball_rows: bad sizes or point indices");
        return NULL;
    }
    if (status == -1) return PyErr_NoMemory();
    Py_RETURN_NONE;
}

/*
 * text_rows(data, ncols, integer) -> (bytearray, ncols) or None
 *
 * The fast path of voroskel.io.read._rows (numpy.loadtxt of whitespace-separated
 * rows): the first ncols numbers of every non-blank line (ncols 0: all of them, as
 * many on every line as on the first), as float64 or int64. None, for numpy to
 * decide, wherever this parser could read differently from loadtxt: a token other
 * than [+-]digits[.digits][(e|E)[+-]digits] (integers: [+-] and at most 18 digits), a
 * '#', a byte outside printable ASCII and white space, a short or ragged line, no
 * rows. The doubles are numpy's (correctly rounded): a significand of at most 2^53
 * with a power of ten up to 10^22 is one exact product or quotient (Clinger's fast
 * path); other tokens go to strtod, which rounds correctly too.
 */
static int is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

static const double POW10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                 1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* 1 and *out on success, 0 if a, b is not a plain decimal number */
static int parse_double(const char *a, const char *b, double *out) {
    const char *p = a;
    int neg = 0;
    if (p < b && (*p == '+' || *p == '-')) neg = *p++ == '-';
    uint64_t w = 0;
    int digits = 0, sig = 0, exp10 = 0;
    for (; p < b && *p >= '0' && *p <= '9'; p++, digits++) {
        if (sig < 19) {
            if (w != 0 || *p != '0') sig++;
            w = w * 10 + (uint64_t)(*p - '0');
        } else {
            exp10++; /* digits past 19: strtod decides */
            sig++;
        }
    }
    if (p < b && *p == '.') {
        for (p++; p < b && *p >= '0' && *p <= '9'; p++, digits++) {
            if (sig < 19) {
                if (w != 0 || *p != '0') sig++;
                w = w * 10 + (uint64_t)(*p - '0');
                exp10--;
            } else {
                sig++;
            }
        }
    }
    if (digits == 0) return 0;
    if (p < b && (*p == 'e' || *p == 'E')) {
        p++;
        int eneg = 0, e = 0, ed = 0;
        if (p < b && (*p == '+' || *p == '-')) eneg = *p++ == '-';
        for (; p < b && *p >= '0' && *p <= '9'; p++, ed++)
            if (e < 100000) e = e * 10 + (*p - '0');
        if (ed == 0) return 0;
        exp10 += eneg ? -e : e;
    }
    if (p != b) return 0;
    if (sig <= 19 && w <= (1ULL << 53) && exp10 >= -22 && exp10 <= 22) {
        double v = (double)w;
        v = exp10 < 0 ? v / POW10[-exp10] : v * POW10[exp10];
        *out = neg ? -v : v;
        return 1;
    }
    char tok[400];
    if (b - a >= (Py_ssize_t)sizeof(tok)) return 0;
    memcpy(tok, a, (size_t)(b - a));
    tok[b - a] = 0;
    *out = strtod(tok, NULL);
    return 1;
}

static int parse_int(const char *a, const char *b, int64_t *out) {
    const char *p = a;
    int neg = 0;
    if (p < b && (*p == '+' || *p == '-')) neg = *p++ == '-';
    if (p == b || b - p > 18) return 0;
    int64_t v = 0;
    for (; p < b; p++) {
        if (*p < '0' || *p > '9') return 0;
        v = v * 10 + (*p - '0');
    }
    *out = neg ? -v : v;
    return 1;
}

static PyObject *text_rows(PyObject *self, PyObject *args) {
    Py_buffer data;
    Py_ssize_t ncols;
    int integer;
    if (!PyArg_ParseTuple(args, "y*ni", &data, &ncols, &integer)) return NULL;
    const char *point = localeconv()->decimal_point;
    if (ncols < 0 || point[0] != '.' || point[1] != 0) { /* strtod would read "1,5" */
        PyBuffer_Release(&data);
        Py_RETURN_NONE;
    }
    const char *s = (const char *)data.buf, *end = s + data.len;
    Py_ssize_t lines = 1;
    for (const char *p = s; p < end; p++) lines += *p == '\n';
    int fixed = ncols > 0;
    if (ncols == 0) { /* the first non-blank line's count */
        for (const char *p = s; p < end && ncols == 0; p++) {
            for (; p < end && *p != '\n'; ) {
                while (p < end && is_blank(*p)) p++;
                if (p < end && *p != '\n') {
                    ncols++;
                    while (p < end && *p != '\n' && !is_blank(*p)) p++;
                }
            }
        }
    }
    PyObject *out = NULL;
    if (ncols > 0 && lines <= PY_SSIZE_T_MAX / 8 / ncols)
        out = PyByteArray_FromStringAndSize(NULL, lines * ncols * 8);
    if (out == NULL) {
        PyBuffer_Release(&data);
        if (PyErr_Occurred()) return NULL;
        Py_RETURN_NONE;
    }
    double *D = (double *)PyByteArray_AS_STRING(out);
    int64_t *I = (int64_t *)PyByteArray_AS_STRING(out);
    Py_ssize_t rows = 0;
    int ok = 1;
    Py_BEGIN_ALLOW_THREADS
    const char *p = s;
    while (ok && p < end) {
        Py_ssize_t k = 0;
        while (p < end && *p != '\n') {
            unsigned char c = (unsigned char)*p;
            if (is_blank((char)c)) {
                p++;
                continue;
            }
            if (c < 33 || c > 126 || c == '#') {
                ok = 0;
                break;
            }
            const char *a = p;
            while (p < end && *p != '\n' && !is_blank(*p)) p++;
            if (k < ncols) {
                Py_ssize_t at = rows * ncols + k;
                if (!(integer ? parse_int(a, p, I + at) : parse_double(a, p, D + at))) {
                    ok = 0;
                    break;
                }
            }
            k++;
        }
        if (!ok) break;
        if (p < end) p++; /* the newline */
        if (k == 0) continue; /* a blank line */
        if (k < ncols || (!fixed && k != ncols)) {
            ok = 0;
            break;
        }
        rows++;
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&data);
    if (!ok || rows == 0) {
        Py_DECREF(out);
        Py_RETURN_NONE;
    }
    if (PyByteArray_Resize(out, rows * ncols * 8) < 0) {
        Py_DECREF(out);
        return NULL;
    }
    return Py_BuildValue("Nn", out, ncols);
}

/*
 * touching(tets, flags, out) -> k
 *
 * The tetrahedra (m, 4) int32 with a corner whose flag (n, uint8) is set, ascending,
 * into out[:k] (m, int64): np.unique(np.flatnonzero(flags[tets.ravel()]) // 4) of
 * voroskel.poles.classify_poles in one pass.
 */
static PyObject *touching(PyObject *self, PyObject *args) {
    Py_buffer tets, flags, outs;
    if (!PyArg_ParseTuple(args, "y*y*w*", &tets, &flags, &outs)) return NULL;
    const int32_t *T = (const int32_t *)tets.buf;
    const unsigned char *fl = (const unsigned char *)flags.buf;
    int64_t *O = (int64_t *)outs.buf;
    Py_ssize_t m = tets.len / (Py_ssize_t)(4 * sizeof(int32_t)), n = flags.len, k = 0;
    int status = (tets.len == m * (Py_ssize_t)(4 * sizeof(int32_t)) &&
                  outs.len == m * (Py_ssize_t)sizeof(int64_t)) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t t = 0; t < m && status == 0; t++) {
            int hit = 0;
            for (int c = 0; c < 4; c++) {
                int32_t v = T[4 * t + c];
                if (v < 0 || v >= n) {
                    status = -2;
                    break;
                }
                hit |= fl[v] != 0;
            }
            if (hit) O[k++] = t;
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&tets);
    PyBuffer_Release(&flags);
    PyBuffer_Release(&outs);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "touching: bad sizes or vertex indices");
        return NULL;
    }
    return PyLong_FromSsize_t(k);
}

/*
 * locally_delaunay(points, tets, neighbors, centers, radii, chosen, good)
 *
 * For each chosen tetrahedron t and each face k with a neighbour u = neighbors[t, k]
 * >= 0: the corner of u opposite the shared face is tets[u, j], j the first with
 * neighbors[u, j] == t (0 if none, as numpy's argmax of no match); good[i] is cleared
 * when its distance to t's centre, sqrt((dx*dx + dy*dy) + dz*dz) as row_norms adds it,
 * is below radii[t] * (1 - 1e-6). The counterpart of voroskel.poles._locally_delaunay.
 * points (n, 3) and centers (m, 3) float64, tets and neighbors (m, 4) int32, radii (m,)
 * float64, chosen (c,) int64, good (c,) uint8 filled with 1. The GIL is released.
 */
static PyObject *locally_delaunay(PyObject *self, PyObject *args) {
    Py_buffer pts, tets, nbs, cen, rad, cho, good;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*w*", &pts, &tets, &nbs, &cen, &rad, &cho,
                          &good))
        return NULL;
    const double *P = (const double *)pts.buf, *C = (const double *)cen.buf;
    const double *R = (const double *)rad.buf;
    const int32_t *T = (const int32_t *)tets.buf, *N = (const int32_t *)nbs.buf;
    const int64_t *H = (const int64_t *)cho.buf;
    unsigned char *G = (unsigned char *)good.buf;
    Py_ssize_t n = pts.len / (Py_ssize_t)(3 * sizeof(double));
    Py_ssize_t m = rad.len / (Py_ssize_t)sizeof(double);
    Py_ssize_t c = cho.len / (Py_ssize_t)sizeof(int64_t);
    int status = (tets.len == m * (Py_ssize_t)(4 * sizeof(int32_t)) &&
                  nbs.len == tets.len && cen.len == m * (Py_ssize_t)(3 * sizeof(double)) &&
                  good.len == c) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        const double shrink = 1.0 - 1e-6;
        /* a tetrahedron at a time, its four faces in turn: good is an AND over the faces,
           so the order (numpy's goes face by face) changes nothing */
        for (Py_ssize_t i = 0; i < c && status == 0; i++) {
            int64_t t = H[i];
            if (t < 0 || t >= m) {
                status = -2;
                break;
            }
            for (int k = 0; k < 4; k++) {
                int32_t u = N[4 * t + k];
                if (u < 0) continue;
                if (u >= m) {
                    status = -2;
                    break;
                }
                int j = 0;
                for (int q = 0; q < 4; q++) {
                    if (N[4 * (Py_ssize_t)u + q] == t) {
                        j = q;
                        break;
                    }
                }
                int32_t o = T[4 * (Py_ssize_t)u + j];
                if (o < 0 || o >= n) {
                    status = -2;
                    break;
                }
                double dx = P[3 * (Py_ssize_t)o] - C[3 * t];
                double dy = P[3 * (Py_ssize_t)o + 1] - C[3 * t + 1];
                double dz = P[3 * (Py_ssize_t)o + 2] - C[3 * t + 2];
                double sq = dx * dx;
                sq = sq + dy * dy;
                sq = sq + dz * dz;
                if (sqrt(sq) < R[t] * shrink) {
                    G[i] = 0;
                    break;
                }
            }
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&pts);
    PyBuffer_Release(&tets);
    PyBuffer_Release(&nbs);
    PyBuffer_Release(&cen);
    PyBuffer_Release(&rad);
    PyBuffer_Release(&cho);
    PyBuffer_Release(&good);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "locally_delaunay: bad sizes or indices");
        return NULL;
    }
    Py_RETURN_NONE;
}

/*
 * pair_sums(pairs, Q, k, out)
 *
 * out[i] = (S1[i] + S2[i]) + Q[i], S1[i] the sum of Q[j] over the pairs (i, j) and
 * S2[i] that of Q[j] over the pairs (j, i), each added in pair order from 0.0: bit for
 * bit scipy's  coo(pairs) @ Q + coo(pairs).T @ Q + Q  (coo_matmat_dense adds
 * 1.0 * Q[j] in nonzero order, and 1.0 * x is x) of voroskel.creases.ball_sums.
 * pairs (m, 2) int64, Q and out (n, k) float64. The GIL is released.
 */
static PyObject *pair_sums(PyObject *self, PyObject *args) {
    Py_buffer pairs, rows, outs;
    Py_ssize_t k;
    if (!PyArg_ParseTuple(args, "y*y*nw*", &pairs, &rows, &k, &outs)) return NULL;
    const int64_t *P = (const int64_t *)pairs.buf;
    const double *Q = (const double *)rows.buf;
    double *O = (double *)outs.buf;
    Py_ssize_t m = pairs.len / (Py_ssize_t)(2 * sizeof(int64_t));
    Py_ssize_t n = k > 0 ? rows.len / (k * (Py_ssize_t)sizeof(double)) : 0;
    int status = (k > 0 && pairs.len == m * (Py_ssize_t)(2 * sizeof(int64_t)) &&
                  rows.len == n * k * (Py_ssize_t)sizeof(double) &&
                  outs.len == rows.len) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        double *S = (double *)calloc((size_t)(n > 0 ? n * k : 1), sizeof(double));
        if (S == NULL) {
            status = -1;
        } else {
            memset(O, 0, (size_t)(n * k) * sizeof(double));
            for (Py_ssize_t p = 0; p < m; p++) {
                int64_t i = P[2 * p], j = P[2 * p + 1];
                if (i < 0 || i >= n || j < 0 || j >= n) {
                    status = -2;
                    break;
                }
                double *a = O + i * k, *b = S + j * k;
                const double *qi = Q + i * k, *qj = Q + j * k;
                for (Py_ssize_t c = 0; c < k; c++) {
                    a[c] += qj[c];
                    b[c] += qi[c];
                }
            }
            if (status == 0) {
                for (Py_ssize_t x = 0; x < n * k; x++) O[x] = (O[x] + S[x]) + Q[x];
            }
            free(S);
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&pairs);
    PyBuffer_Release(&rows);
    PyBuffer_Release(&outs);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "pair_sums: bad sizes or point indices");
        return NULL;
    }
    if (status == -1) return PyErr_NoMemory();
    Py_RETURN_NONE;
}

/*
 * wedge_sums(row, t, s, z, w, K, off0, step, acc, count, cells)
 *
 * The per-centre sums of voroskel.creases._wedge_sums in one pass over the points,
 * each added in point order as numpy's bincounts add them, from the same products
 * (b = 1, t, s*s, s, s*t; wb_a = w * b_a): acc (k, 31) holds G's upper triangle
 * (wb_a * b_b, a <= b, row by row), wb_a * z, w, (w*z)*z, wb_a * t2, (w*z)*t2,
 * (w*t2)*t2, w*t2, w*t (t2 = t*t); count (k) int64 the points; cells (2, k, K + 1, 6)
 * q (cells[0]) and q*t (cells[1]) per t-cell for q = wb_0 .. wb_4, w*z, the cell
 * floor((t - off0) / step) + 1 clipped to 0 .. K, then summed over the cells as
 * numpy's cumsum does (x[j] = x[j-1] + x[j]). row int64, t, s, z, w float64 (p). The
 * GIL is released.
 */
static PyObject *wedge_sums(PyObject *self, PyObject *args) {
    Py_buffer rows, tb, sb, zb, wbuf, accb, countb, cellb;
    Py_ssize_t K;
    double off0, step;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*nddw*w*w*", &rows, &tb, &sb, &zb, &wbuf, &K,
                          &off0, &step, &accb, &countb, &cellb)) return NULL;
    const int64_t *R = (const int64_t *)rows.buf;
    const double *T = (const double *)tb.buf, *S = (const double *)sb.buf;
    const double *Z = (const double *)zb.buf, *W = (const double *)wbuf.buf;
    double *A = (double *)accb.buf, *C = (double *)cellb.buf;
    int64_t *N = (int64_t *)countb.buf;
    Py_ssize_t p = rows.len / (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t k = countb.len / (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t plen = p * (Py_ssize_t)sizeof(double);
    Py_ssize_t span = k * (K + 1);
    int status = (K > 0 && rows.len == p * (Py_ssize_t)sizeof(int64_t) && tb.len == plen &&
                  sb.len == plen && zb.len == plen && wbuf.len == plen &&
                  countb.len == k * (Py_ssize_t)sizeof(int64_t) &&
                  accb.len == k * 31 * (Py_ssize_t)sizeof(double) &&
                  cellb.len == 12 * span * (Py_ssize_t)sizeof(double)) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        memset(A, 0, (size_t)(k * 31) * sizeof(double));
        memset(N, 0, (size_t)k * sizeof(int64_t));
        memset(C, 0, (size_t)(12 * span) * sizeof(double));
        for (Py_ssize_t i = 0; i < p; i++) {
            int64_t r = R[i];
            if (r < 0 || r >= k) {
                status = -2;
                break;
            }
            double t = T[i], s = S[i], z = Z[i], w = W[i];
            double b[5] = {1.0, t, s * s, s, s * t};
            double wb[6];
            for (int a = 0; a < 5; a++) wb[a] = w * b[a];
            wb[5] = w * z;
            double t2 = t * t;
            double *acc = A + r * 31;
            int x = 0;
            for (int a = 0; a < 5; a++)
                for (int c = a; c < 5; c++) acc[x++] += wb[a] * b[c];
            for (int a = 0; a < 5; a++) acc[15 + a] += wb[a] * z;
            acc[20] += w;
            acc[21] += wb[5] * z;
            for (int a = 0; a < 5; a++) acc[22 + a] += wb[a] * t2;
            acc[27] += wb[5] * t2;
            double wt2 = w * t2;
            acc[28] += wt2 * t2;
            acc[29] += wt2;
            acc[30] += w * t;
            N[r] += 1;
            /* numpy: floor(...).astype(int64) + 1, clipped; NaN would clip to 0 */
            double q = floor((t - off0) / step);
            int64_t cell = q >= 0.0 ? (q < (double)K ? (int64_t)q + 1 : K) : 0;
            double *h = C + (r * (K + 1) + cell) * 6;
            for (int c = 0; c < 6; c++) {
                h[c] += wb[c];
                h[6 * span + c] += wb[c] * t;
            }
        }
        if (status == 0) {
            for (Py_ssize_t row = 0; row < 2 * k; row++) {
                double *h = C + row * (K + 1) * 6;
                for (Py_ssize_t j = 1; j <= K; j++)
                    for (int c = 0; c < 6; c++) h[6 * j + c] = h[6 * (j - 1) + c] + h[6 * j + c];
            }
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&rows);
    PyBuffer_Release(&tb);
    PyBuffer_Release(&sb);
    PyBuffer_Release(&zb);
    PyBuffer_Release(&wbuf);
    PyBuffer_Release(&accb);
    PyBuffer_Release(&countb);
    PyBuffer_Release(&cellb);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "wedge_sums: bad sizes or centre indices");
        return NULL;
    }
    Py_RETURN_NONE;
}

/*
 * quadric_sums(row, t, s, z, w, acc, count)
 *
 * The sums of voroskel.noise.quadric_residuals in one pass over the points, each added
 * in point order as numpy's bincounts add them, from the same products (b = 1, t, t*t,
 * s*s, s, s*t; wb_a = w * b_a): acc (k, 28) holds G's upper triangle (wb_a * b_c,
 * a <= c, row by row), then wb_a * z, then (w*z)*z; count (k) int64 the points. row
 * int64, t, s, z, w float64 (p). The GIL is released.
 */
static PyObject *quadric_sums(PyObject *self, PyObject *args) {
    Py_buffer rows, tb, sb, zb, wbuf, accb, countb;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*w*w*", &rows, &tb, &sb, &zb, &wbuf, &accb,
                          &countb)) return NULL;
    const int64_t *R = (const int64_t *)rows.buf;
    const double *T = (const double *)tb.buf, *S = (const double *)sb.buf;
    const double *Z = (const double *)zb.buf, *W = (const double *)wbuf.buf;
    double *A = (double *)accb.buf;
    int64_t *N = (int64_t *)countb.buf;
    Py_ssize_t p = rows.len / (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t k = countb.len / (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t plen = p * (Py_ssize_t)sizeof(double);
    int status = (rows.len == p * (Py_ssize_t)sizeof(int64_t) && tb.len == plen &&
                  sb.len == plen && zb.len == plen && wbuf.len == plen &&
                  countb.len == k * (Py_ssize_t)sizeof(int64_t) &&
                  accb.len == k * 28 * (Py_ssize_t)sizeof(double)) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        memset(A, 0, (size_t)(k * 28) * sizeof(double));
        memset(N, 0, (size_t)k * sizeof(int64_t));
        for (Py_ssize_t i = 0; i < p; i++) {
            int64_t r = R[i];
            if (r < 0 || r >= k) {
                status = -2;
                break;
            }
            double t = T[i], s = S[i], z = Z[i], w = W[i];
            double b[6] = {1.0, t, t * t, s * s, s, s * t};
            double wb[6];
            for (int a = 0; a < 6; a++) wb[a] = w * b[a];
            double *acc = A + r * 28;
            int x = 0;
            for (int a = 0; a < 6; a++)
                for (int c = a; c < 6; c++) acc[x++] += wb[a] * b[c];
            for (int a = 0; a < 6; a++) acc[21 + a] += wb[a] * z;
            acc[27] += (w * z) * z;
            N[r] += 1;
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&rows);
    PyBuffer_Release(&tb);
    PyBuffer_Release(&sb);
    PyBuffer_Release(&zb);
    PyBuffer_Release(&wbuf);
    PyBuffer_Release(&accb);
    PyBuffer_Release(&countb);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "quadric_sums: bad sizes or centre indices");
        return NULL;
    }
    Py_RETURN_NONE;
}

/*
 * pairs_within(points, pairs, r2, out) -> k
 *
 * The first k rows of out (m, 2) int64 become, in order, the pairs (m, 2) int64 whose
 * points (n, 3) float64 are within squared distance r2: d = p_i - p_j, kept when
 * (d0*d0 + d1*d1) + d2*d2 <= r2, the sum and test of cKDTree.query_pairs, so a
 * query's pairs filtered to a smaller radius are that radius' own query (see
 * voroskel.creases.pairs_within). The GIL is released.
 */
static PyObject *pairs_within(PyObject *self, PyObject *args) {
    Py_buffer pts, pairs, outs;
    double r2;
    if (!PyArg_ParseTuple(args, "y*y*dw*", &pts, &pairs, &r2, &outs)) return NULL;
    const double *X = (const double *)pts.buf;
    const int64_t *P = (const int64_t *)pairs.buf;
    int64_t *O = (int64_t *)outs.buf;
    Py_ssize_t n = pts.len / (Py_ssize_t)(3 * sizeof(double));
    Py_ssize_t m = pairs.len / (Py_ssize_t)(2 * sizeof(int64_t));
    int status = (pts.len == n * (Py_ssize_t)(3 * sizeof(double)) &&
                  pairs.len == m * (Py_ssize_t)(2 * sizeof(int64_t)) &&
                  outs.len == pairs.len) ? 0 : -2;
    Py_ssize_t k = 0;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t q = 0; q < m; q++) {
            int64_t i = P[2 * q], j = P[2 * q + 1];
            if (i < 0 || i >= n || j < 0 || j >= n) {
                status = -2;
                break;
            }
            double d0 = X[3 * i] - X[3 * j], d1 = X[3 * i + 1] - X[3 * j + 1];
            double d2 = X[3 * i + 2] - X[3 * j + 2];
            if ((d0 * d0 + d1 * d1) + d2 * d2 <= r2) {
                O[2 * k] = i;
                O[2 * k + 1] = j;
                k++;
            }
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&pts);
    PyBuffer_Release(&pairs);
    PyBuffer_Release(&outs);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "pairs_within: bad sizes or point indices");
        return NULL;
    }
    return PyLong_FromSsize_t(k);
}

/*
 * face_edge_rows(edge_faces, out) -> 0, or -1 if a face has not exactly three sides
 *
 * out (nf, 3) int64: the edges of every face in ascending order, as a stable sort of
 * the (edge, side) entries of edge_faces (m, 2) int64 by face gives them (-1: no face;
 * voroskel.crests._Mesh). The GIL is released.
 */
static PyObject *face_edge_rows(PyObject *self, PyObject *args) {
    Py_buffer efb, outs;
    if (!PyArg_ParseTuple(args, "y*w*", &efb, &outs)) return NULL;
    const int64_t *EF = (const int64_t *)efb.buf;
    int64_t *O = (int64_t *)outs.buf;
    Py_ssize_t m = efb.len / (Py_ssize_t)(2 * sizeof(int64_t));
    Py_ssize_t nf = outs.len / (Py_ssize_t)(3 * sizeof(int64_t));
    int status = (efb.len == m * (Py_ssize_t)(2 * sizeof(int64_t)) &&
                  outs.len == nf * (Py_ssize_t)(3 * sizeof(int64_t))) ? 0 : -2;
    if (status == 0) {
        Py_BEGIN_ALLOW_THREADS
        unsigned char *cnt = (unsigned char *)calloc((size_t)(nf > 0 ? nf : 1), 1);
        if (cnt == NULL) {
            status = -3;
        } else {
            for (Py_ssize_t q = 0; q < 2 * m && status == 0; q++) {
                int64_t f = EF[q];
                if (f < 0) continue;
                if (f >= nf || cnt[f] >= 3) {
                    status = -1;
                    break;
                }
                O[3 * f + cnt[f]++] = q / 2;
            }
            for (Py_ssize_t f = 0; f < nf && status == 0; f++)
                if (cnt[f] != 3) status = -1;
            free(cnt);
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&efb);
    PyBuffer_Release(&outs);
    if (status == -2) {
        PyErr_SetString(PyExc_ValueError, "face_edge_rows: bad sizes");
        return NULL;
    }
    if (status == -3) return PyErr_NoMemory();
    return PyLong_FromLong(status);
}

static PyMethodDef methods[] = {
    {"farthest", farthest, METH_VARARGS,
     "farthest(tets, radii, best_t, centers, points, dirs, sign): see voroskel.kernels."},
    {"halfedge_twins", halfedge_twins, METH_VARARGS,
     "halfedge_twins(F, n, twin) -> 0 clean, 1 a directed side repeats."},
    {"one_fan_per_vertex", one_fan_per_vertex, METH_VARARGS,
     "one_fan_per_vertex(F, twin, n) -> True if no vertex has a closed fan and another."},
    {"pair_components", pair_components, METH_VARARGS,
     "pair_components(pairs, n, labels) -> number of connected components."},
    {"circumcenters", circumcenters, METH_VARARGS,
     "circumcenters(points, tets, tol, centers, radii, ok): see voroskel.voronoi."},
    {"uniform_smooth", uniform_smooth, METH_VARARGS,
     "uniform_smooth(edges, n, step, iterations, Y): see voroskel.smoothing."},
    {"face_normals", face_normals, METH_VARARGS,
     "face_normals(points, faces, out): see voroskel.orientation.face_normals."},
    {"edges_from_twins", edges_from_twins, METH_VARARGS,
     "edges_from_twins(faces, twin, edges, edge_faces): see voroskel.topology."},
    {"chain_walk", chain_walk, METH_VARARGS,
     "chain_walk(n_nodes, edges, is_end, seq, offsets) -> chains: see voroskel.features."},
    {"corner_sums", corner_sums, METH_VARARGS,
     "corner_sums(faces, weights, n, out): see voroskel.orientation.vertex_normals."},
    {"crest_fit", crest_fit, METH_VARARGS,
     "crest_fit(which, P, N, indptr, indices, rows, ...): see voroskel.crests._Fitter."},
    {"ball_rows", ball_rows, METH_VARARGS,
     "ball_rows(pairs, n, indptr, indices): see voroskel.crests._ball."},
    {"text_rows", text_rows, METH_VARARGS,
     "text_rows(data, ncols, integer) -> (bytearray, ncols) or None: see voroskel.io.read."},
    {"locally_delaunay", locally_delaunay, METH_VARARGS,
     "Clear good[i] where a neighbour's opposite corner is inside chosen[i]'s sphere."},
    {"touching", touching, METH_VARARGS,
     "touching(tets, flags, out) -> k: see voroskel.poles.classify_poles."},
    {"pair_sums", pair_sums, METH_VARARGS,
     "pair_sums(pairs, Q, k, out): see voroskel.creases.ball_sums."},
    {"face_edge_rows", face_edge_rows, METH_VARARGS,
     "face_edge_rows(edge_faces, out) -> 0 or -1: see voroskel.crests._Mesh."},
    {"pairs_within", pairs_within, METH_VARARGS,
     "pairs_within(points, pairs, r2, out) -> k: see voroskel.creases.pairs_within."},
    {"quadric_sums", quadric_sums, METH_VARARGS,
     "quadric_sums(row, t, s, z, w, acc, count): see voroskel.noise.quadric_residuals."},
    {"wedge_sums", wedge_sums, METH_VARARGS,
     "wedge_sums(row, t, s, z, w, K, off0, step, acc, count, cells): see voroskel.creases."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_kernels",
                                    "Compiled kernels of voroskel (see voroskel.kernels).",
                                    -1, methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__kernels(void) { return PyModule_Create(&module); }
