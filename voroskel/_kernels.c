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
#include <math.h>
#include <stdint.h>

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

static PyMethodDef methods[] = {
    {"farthest", farthest, METH_VARARGS,
     "farthest(tets, radii, best_t, centers, points, dirs, sign): see voroskel.kernels."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_kernels",
                                    "Compiled kernels of voroskel (see voroskel.kernels).",
                                    -1, methods};

PyMODINIT_FUNC PyInit__kernels(void) { return PyModule_Create(&module); }
