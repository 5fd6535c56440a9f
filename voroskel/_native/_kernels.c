/*
 * The C kernels of 0.1 that the robust detectors still call (voroskel._native.kernels),
 * until their Cython successors replace them; the mesh and Voronoi kernels are Cython
 * (_mesh.pyx, _poles.pyx).
 *
 * Each kernel is the exact counterpart of a numpy function that stays the reference.
 * It uses only the buffer protocol (no numpy headers at build time);
 * voroskel._native.kernels checks dtypes, shapes and contiguity before calling in.
 * Built with -ffp-contract=off so no multiply-add is fused: a fused one would round
 * differently from numpy.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "_crestfit.h"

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
    {"crest_fit", crest_fit, METH_VARARGS,
     "crest_fit(which, P, N, indptr, indices, rows, ...): see voroskel.crests._Fitter."},
    {"ball_rows", ball_rows, METH_VARARGS,
     "ball_rows(pairs, n, indptr, indices): see voroskel.crests._ball."},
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
