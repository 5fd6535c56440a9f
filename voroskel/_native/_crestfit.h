/* The per-vertex fits of voroskel.crests (_crestfit.c), called from _kernels.c. */
#ifndef VOROSKEL_CRESTFIT_H
#define VOROSKEL_CRESTFIT_H

#include <Python.h>
#include <stdint.h>

typedef struct {
    Py_ssize_t n, nrows;
    const float *P, *N;        /* (3, n) float32: positions (units of rho), normals */
    const int64_t *indptr;     /* (n + 1,) ball rows */
    const int32_t *indices;    /* the balls' vertices */
    const int64_t *rows;       /* the centres of this call */
    float cut, wd_scale;       /* Tukey cut of the quadric fit, (rho / rho_d)^2 */
    double rho, rho2;
    double *k1, *k2, *d1, *d2; /* (n,), (n,), (n, 3), (n, 3) */
    float *foot;               /* (3, n) */
    unsigned char *keep;       /* per ball pair: kept by the quadric fit */
    const float *k32;          /* (2, n) float32 k1, k2 (the k-field pass) */
    double *e1, *e2, *k1ss, *k2ss;
} CrestArgs;

/* which = 0: the quadric fits, 1: the k-field fits; 0 done, -1 out of memory, -2 a row
   or a ball index out of range or an empty ball (outputs then partly written) */
int crest_pass(const CrestArgs *A, int which);

#endif
