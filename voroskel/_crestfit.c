/*
 * The per-vertex fits of voroskel.crests (its _Fitter.quadric and _Fitter.kfield), one
 * centre at a time instead of numpy's chunks of centres.
 *
 * Bit for bit the numpy code: the same float32 and float64 operations in the same
 * order. numpy sums its (K, c) arrays over K one row after another, which is the loop
 * over a centre's neighbours here; its padding of short balls adds zeros, which change
 * no sum. Every sum below starts at 0 and adds in neighbour order, every product and
 * quotient is written in numpy's association, and only +, -, *, / and sqrt are used
 * (crests._chebyshev_root and crests._half_angle replace arccos and arctan2 for this).
 * np.maximum's NaN rule is kept by np_max. Built with -ffp-contract=off (setup.py).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "_crestfit.h"

#define RIDGE 1e-7
#define NEWTON_STEPS 16
#define MIN_POINTS 6

/* np.maximum: a NaN on either side wins */
static inline float np_maxf(float a, float b) { return (a >= b || a != a) ? a : b; }
static inline double np_max(double a, double b) { return (a >= b || a != a) ? a : b; }
static inline double np_min(double a, double b) { return (a <= b || a != a) ? a : b; }

/* which of the 15 moments each entry of phi phi^T is (crests._moment_tables) */
static const int MOMENT[6][6] = {{0, 1, 2, 3, 4, 5},     {1, 3, 4, 6, 7, 8},
                                 {2, 4, 5, 7, 8, 9},     {3, 6, 7, 10, 11, 12},
                                 {4, 7, 8, 11, 12, 13},  {5, 8, 9, 12, 13, 14}};
static const double FAC[6] = {1.0, 1.0, 1.0, 0.5, 1.0, 0.5};

/* _Design.normal_matrix */
static void normal_matrix(const float *w, const float *u, const float *v, Py_ssize_t n,
                          double M[6][6]) {
    float s[15] = {0};
    for (Py_ssize_t k = 0; k < n; k++) {
        float uu = u[k] * u[k], uv = u[k] * v[k], vv = v[k] * v[k];
        float wuu = w[k] * uu, wvv = w[k] * vv;
        s[0] += w[k];
        s[1] += w[k] * u[k];
        s[2] += w[k] * v[k];
        s[3] += wuu;
        s[4] += w[k] * uv;
        s[5] += wvv;
        s[6] += wuu * u[k];
        s[7] += wuu * v[k];
        s[8] += wvv * u[k];
        s[9] += wvv * v[k];
        s[10] += wuu * uu;
        s[11] += wuu * uv;
        s[12] += wuu * vv;
        s[13] += wvv * uv;
        s[14] += wvv * vv;
    }
    for (int a = 0; a < 6; a++)
        for (int b = 0; b < 6; b++) M[a][b] = (double)s[MOMENT[a][b]] * (FAC[a] * FAC[b]);
}

/* _Design.rhs */
static void rhs(const float *w, const float *y, const float *u, const float *v,
                Py_ssize_t n, double out[6]) {
    float s[6] = {0};
    for (Py_ssize_t k = 0; k < n; k++) {
        float wy = w[k] * y[k];
        s[0] += wy;
        s[1] += wy * u[k];
        s[2] += wy * v[k];
        s[3] += wy * (u[k] * u[k]);
        s[4] += wy * (u[k] * v[k]);
        s[5] += wy * (v[k] * v[k]);
    }
    for (int a = 0; a < 6; a++) out[a] = (double)s[a];
    out[3] *= 0.5;
    out[5] *= 0.5;
}

/* _Design.value at pair k */
static inline float value(const float cf[6], float u, float v) {
    float out = cf[0] + cf[1] * u;
    out += cf[2] * v;
    out += (0.5f * cf[3]) * (u * u);
    out += cf[4] * (u * v);
    out += (0.5f * cf[5]) * (v * v);
    return out;
}

static inline void as_float(const double c[6], float cf[6]) {
    for (int a = 0; a < 6; a++) cf[a] = (float)c[a];
}

/* _tukey with the reciprocal of the cut */
static inline float tukey(float r, float inv_cut) {
    float q = r * inv_cut;
    q *= q;
    q = 1.0f - q;
    q = np_maxf(q, 0.0f);
    return q * q;
}

/* _solve6 for nr right-hand sides B[r][6] into X[r][6] */
static void solve6(const double M[6][6], int nr, const double B[][6], double X[][6]) {
    double tr = 0.0;
    for (int a = 0; a < 6; a++) tr += M[a][a];
    double reg = RIDGE * tr + 1e-300;
    double L[6][6], inv[6];
    for (int a = 0; a < 6; a++)
        for (int b = 0; b <= a; b++) {
            double s = a == b ? M[a][b] + reg : M[a][b];
            for (int k = 0; k < b; k++) s = s - L[a][k] * L[b][k];
            if (a == b) {
                L[a][a] = sqrt(np_max(s, reg));
                inv[a] = 1.0 / L[a][a];
            } else {
                L[a][b] = s * inv[b];
            }
        }
    for (int r = 0; r < nr; r++) {
        double y[6];
        for (int a = 0; a < 6; a++) {
            double s = B[r][a];
            for (int k = 0; k < a; k++) s = s - L[a][k] * y[k];
            y[a] = s * inv[a];
        }
        for (int a = 5; a >= 0; a--) {
            double s = y[a];
            for (int k = a + 1; k < 6; k++) s = s - L[k][a] * X[r][k];
            X[r][a] = s * inv[a];
        }
    }
}

/* crests._chebyshev_root */
static double chebyshev_root(double r) {
    double x = -1.0;
    for (int it = 0; it < NEWTON_STEPS; it++) {
        double x2 = x * x;
        double f = (4.0 * x2 - 3.0) * x - r;
        double fp = 12.0 * x2 - 3.0;
        x = x - (fp > 0.0 ? f / fp : 0.0);
    }
    return x;
}

static inline void cross3(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* crests._smallest_eigenvector */
static void smallest_eigenvector(const double C[3][3], double v[3]) {
    double q = ((C[0][0] + C[1][1]) + C[2][2]) / 3.0;
    double B[3][3], ss = 0.0;
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
            B[a][b] = C[a][b] - q * (a == b ? 1.0 : 0.0);
            ss += B[a][b] * B[a][b];
        }
    double p = sqrt(np_max(ss / 6.0, 1e-300));
    double det = B[0][0] * (B[1][1] * B[2][2] - B[1][2] * B[2][1]) -
                 B[0][1] * (B[1][0] * B[2][2] - B[1][2] * B[2][0]) +
                 B[0][2] * (B[1][0] * B[2][1] - B[1][1] * B[2][0]);
    double r = np_min(np_max(det / (2.0 * (p * p * p)), -1.0), 1.0);
    if (r != r) r = 0.0; /* np.nan_to_num */
    double lam = q + 2.0 * p * chebyshev_root(r);
    double A[3][3];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) A[a][b] = C[a][b] - lam * (a == b ? 1.0 : 0.0);
    double cand[3][3], size[3];
    cross3(A[0], A[1], cand[0]);
    cross3(A[0], A[2], cand[1]);
    cross3(A[1], A[2], cand[2]);
    for (int k = 0; k < 3; k++) {
        double s = 0.0;
        for (int a = 0; a < 3; a++) s += cand[k][a] * cand[k][a];
        size[k] = s;
    }
    int best = 0; /* np.argmax: the first maximum, or the first NaN */
    double mp = size[0];
    if (mp == mp)
        for (int k = 1; k < 3; k++)
            if (!(size[k] <= mp)) {
                mp = size[k];
                best = k;
                if (mp != mp) break;
            }
    double den = sqrt(np_max(size[best], 1e-300));
    for (int a = 0; a < 3; a++) v[a] = cand[best][a] / den;
}

/* crests._pca over the n pairs of D (3 rows of n) with weights w */
static void pca(const float *w, float *const D[3], Py_ssize_t n, const float ref[3],
                float out[3]) {
    double W = 0.0, mu[3] = {0.0, 0.0, 0.0};
    float S[3][3] = {{0}};
    for (Py_ssize_t k = 0; k < n; k++) {
        float wD[3];
        W += (double)w[k];
        for (int a = 0; a < 3; a++) {
            wD[a] = D[a][k] * w[k];
            mu[a] += (double)wD[a];
        }
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) S[a][b] += wD[a] * D[b][k];
    }
    W = np_max(W, 1e-30);
    double Cm[3][3], v[3];
    for (int a = 0; a < 3; a++) mu[a] = mu[a] / W;
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) Cm[a][b] = (double)S[a][b] / W - mu[a] * mu[b];
    smallest_eigenvector(Cm, v);
    double dot = (v[0] * (double)ref[0] + v[1] * (double)ref[1]) + v[2] * (double)ref[2];
    double sgn = dot < 0 ? -1.0 : 1.0;
    for (int a = 0; a < 3; a++) v[a] *= sgn;
    if (!((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2] > 0.5))
        for (int a = 0; a < 3; a++) v[a] = (double)ref[a];
    if (!((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2] > 0.5)) {
        v[0] = 0.0;
        v[1] = 0.0;
        v[2] = 1.0;
    }
    for (int a = 0; a < 3; a++) out[a] = (float)v[a];
}

/* crests._frame: rows t1, t2 = n x t1, n */
static void make_frame(const float n[3], float F[3][3]) {
    int use_x = fabsf(n[0]) < 0.9f;
    float t[3] = {use_x ? 0.0f : -n[2], use_x ? n[2] : 0.0f, use_x ? -n[1] : n[0]};
    float nn = sqrtf((t[0] * t[0] + t[1] * t[1]) + t[2] * t[2]);
    for (int a = 0; a < 3; a++) {
        F[0][a] = t[a] / nn;
        F[2][a] = n[a];
    }
    F[1][0] = n[1] * F[0][2] - n[2] * F[0][1];
    F[1][1] = n[2] * F[0][0] - n[0] * F[0][2];
    F[1][2] = n[0] * F[0][1] - n[1] * F[0][0];
}

/* crests._tilt */
static void tilt(const float F[3][3], const double c[6], float out[3]) {
    float g1 = (float)c[1], g2 = (float)c[2], m[3];
    for (int a = 0; a < 3; a++) m[a] = (F[2][a] - g1 * F[0][a]) - g2 * F[1][a];
    float nn = sqrtf((m[0] * m[0] + m[1] * m[1]) + m[2] * m[2]);
    for (int a = 0; a < 3; a++) out[a] = m[a] / nn;
}

/* u, v, z of the offsets in frame F */
static void project(const float F[3][3], float *const D[3], Py_ssize_t n, float *U[3]) {
    for (int b = 0; b < 3; b++)
        for (Py_ssize_t k = 0; k < n; k++)
            U[b][k] = (F[b][0] * D[0][k] + F[b][1] * D[1][k]) + F[b][2] * D[2][k];
}

/* crests._half_angle */
static void half_angle(double q, double off, double rad, double *cs, double *sn) {
    double cos2 = rad > 0.0 ? q / rad : 1.0, sin2 = rad > 0.0 ? off / rad : 0.0;
    double hc = sqrt(np_max(0.5 * (1.0 + cos2), 0.0));
    double hs = copysign(sqrt(np_max(0.5 * (1.0 - cos2), 0.0)), sin2);
    if (cos2 >= 0.0) {
        *cs = hc;
        *sn = sin2 / (2.0 * hc);
    } else {
        *cs = sin2 / (2.0 * hs);
        *sn = hs;
    }
}

/* _Fitter._curvature of one centre: k1, k2 and d1, d2 (3 doubles each) */
static void curvature(const double c[6], const float F[3][3], double rho, double *k1,
                      double *k2, double d1[3], double d2[3]) {
    double c1 = c[1], c2 = c[2];
    double a = c[3] / rho, b = c[4] / rho, d = c[5] / rho;
    double g = sqrt((1.0 + c1 * c1) + c2 * c2);
    double E = 1.0 + c1 * c1, Fm = c1 * c2, G = 1.0 + c2 * c2;
    double L = -a / g, Mm = -b / g, N = -d / g;
    double det = E * G - Fm * Fm;
    double w11 = (G * L - Fm * Mm) / det, w12 = (G * Mm - Fm * N) / det;
    double w21 = (E * Mm - Fm * L) / det, w22 = (E * N - Fm * Mm) / det;
    double p = 0.5 * (w11 + w22), q = 0.5 * (w11 - w22), off = 0.5 * (w12 + w21);
    double rad = sqrt(q * q + off * off), cs, sn;
    half_angle(q, off, rad, &cs, &sn);
    *k1 = p + rad;
    *k2 = p - rad;
    float f32[3];
    tilt(F, c, f32);
    double f[3] = {f32[0], f32[1], f32[2]};
    for (int k = 0; k < 3; k++) d1[k] = cs * (double)F[0][k] + sn * (double)F[1][k];
    double dot = (d1[0] * f[0] + d1[1] * f[1]) + d1[2] * f[2];
    for (int k = 0; k < 3; k++) d1[k] -= dot * f[k];
    double nn = sqrt((d1[0] * d1[0] + d1[1] * d1[1]) + d1[2] * d1[2]);
    for (int k = 0; k < 3; k++) d1[k] /= nn;
    cross3(f, d1, d2);
}

typedef struct {
    float *D[3], *U[3], *d2, *w0, *w, *r;
    unsigned char *agree;
} Scratch;

static int scratch_alloc(Scratch *s, Py_ssize_t n) {
    float *block = (float *)malloc((size_t)(n > 0 ? n : 1) * 10 * sizeof(float));
    s->agree = (unsigned char *)malloc((size_t)(n > 0 ? n : 1));
    if (block == NULL || s->agree == NULL) {
        free(block);
        free(s->agree);
        return 0;
    }
    for (int a = 0; a < 3; a++) {
        s->D[a] = block + a * n;
        s->U[a] = block + (3 + a) * n;
    }
    s->d2 = block + 6 * n;
    s->w0 = block + 7 * n;
    s->w = block + 8 * n;
    s->r = block + 9 * n;
    return 1;
}

static void scratch_free(Scratch *s) {
    free(s->D[0]);
    free(s->agree);
}

/* offsets D = P_j - P_i (3 x n, float32) and their squared lengths */
static void offsets(const float *P, Py_ssize_t npts, const int32_t *J, Py_ssize_t n,
                    Py_ssize_t i, Scratch *s) {
    for (int a = 0; a < 3; a++) {
        const float *row = P + a * npts;
        float pi = row[i];
        for (Py_ssize_t k = 0; k < n; k++) s->D[a][k] = row[J[k]] - pi;
    }
    for (Py_ssize_t k = 0; k < n; k++)
        s->d2[k] = (s->D[0][k] * s->D[0][k] + s->D[1][k] * s->D[1][k]) +
                   s->D[2][k] * s->D[2][k];
}

/* _Fitter.quadric for centre i */
static void quadric_one(const CrestArgs *A, Py_ssize_t i, Scratch *s) {
    Py_ssize_t n0 = A->indptr[i], n = A->indptr[i + 1] - n0, np_ = A->n;
    const int32_t *J = A->indices + n0;
    offsets(A->P, np_, J, n, i, s);
    for (Py_ssize_t k = 0; k < n; k++) {
        float w = np_maxf(1.0f - s->d2[k], 0.0f);
        s->w0[k] = w * w;
    }
    float ref[3] = {A->N[i], A->N[np_ + i], A->N[2 * np_ + i]}, nrm[3];
    pca(s->w0, s->D, n, ref, nrm);
    float sa = 0.0f, sw = 0.0f;
    for (Py_ssize_t k = 0; k < n; k++) {
        Py_ssize_t j = J[k];
        float dot = (A->N[j] * nrm[0] + A->N[np_ + j] * nrm[1]) + A->N[2 * np_ + j] * nrm[2];
        s->agree[k] = dot > 0;
        sa += s->w0[k] * (s->agree[k] ? 1.0f : 0.0f);
        sw += s->w0[k];
    }
    if (2.0f * sa < sw) {
        for (int a = 0; a < 3; a++) {
            nrm[a] *= -1.0f;
            ref[a] *= -1.0f;
        }
        for (Py_ssize_t k = 0; k < n; k++) s->agree[k] = !s->agree[k];
    }
    int other = 0;
    for (Py_ssize_t k = 0; k < n; k++)
        if (!s->agree[k] && s->w0[k] > 0) {
            s->w0[k] = 0.0f;
            other = 1;
        }
    if (other) pca(s->w0, s->D, n, ref, nrm);
    float F[3][3], cf[6], t[3];
    double M[6][6], b[1][6], c[1][6];
    make_frame(nrm, F);
    project(F, s->D, n, s->U);
    normal_matrix(s->w0, s->U[0], s->U[1], n, M);
    rhs(s->w0, s->U[2], s->U[0], s->U[1], n, b[0]);
    solve6(M, 1, b, c);
    as_float(c[0], cf);
    float inv_cut = 1.0f / A->cut;
    for (Py_ssize_t k = 0; k < n; k++)
        s->w[k] = s->w0[k] * tukey(s->U[2][k] - value(cf, s->U[0][k], s->U[1][k]), inv_cut);
    tilt(F, c[0], t);
    make_frame(t, F);
    project(F, s->D, n, s->U);
    normal_matrix(s->w, s->U[0], s->U[1], n, M);
    rhs(s->w, s->U[2], s->U[0], s->U[1], n, b[0]);
    solve6(M, 1, b, c);
    double k1, k2;
    curvature(c[0], F, A->rho, &k1, &k2, A->d1 + 3 * i, A->d2 + 3 * i);
    Py_ssize_t kept = 0;
    for (Py_ssize_t k = 0; k < n; k++) {
        A->keep[n0 + k] = s->w[k] > 0;
        kept += s->w[k] > 0;
    }
    if (kept < MIN_POINTS) k1 = k2 = 0.0;
    A->k1[i] = k1;
    A->k2[i] = k2;
    float c0 = (float)c[0][0];
    for (int a = 0; a < 3; a++) A->foot[a * np_ + i] = A->P[a * np_ + i] + c0 * F[2][a];
}

/* _Fitter.kfield for centre i */
static void kfield_one(const CrestArgs *A, Py_ssize_t i, Scratch *s) {
    Py_ssize_t n0 = A->indptr[i], n = A->indptr[i + 1] - n0, np_ = A->n;
    const int32_t *J = A->indices + n0;
    offsets(A->P, np_, J, n, i, s);
    for (Py_ssize_t k = 0; k < n; k++) {
        float w = np_maxf(1.0f - s->d2[k] * A->wd_scale, 0.0f);
        w *= w;
        s->w0[k] = w * (A->keep[n0 + k] ? 1.0f : 0.0f);
    }
    /* the foot offsets, in the (d1, d2) frame, reuse D */
    offsets(A->foot, np_, J, n, i, s);
    float R[2][3];
    for (int a = 0; a < 3; a++) {
        R[0][a] = (float)A->d1[3 * i + a];
        R[1][a] = (float)A->d2[3 * i + a];
    }
    float *u = s->U[0], *v = s->U[1], *y = s->U[2];
    for (Py_ssize_t k = 0; k < n; k++) {
        u[k] = (R[0][0] * s->D[0][k] + R[0][1] * s->D[1][k]) + R[0][2] * s->D[2][k];
        v[k] = (R[1][0] * s->D[0][k] + R[1][1] * s->D[1][k]) + R[1][2] * s->D[2][k];
    }
    double M[6][6], b[2][6], coef[2][6];
    normal_matrix(s->w0, u, v, n, M);
    for (int col = 0; col < 2; col++) {
        for (Py_ssize_t k = 0; k < n; k++) y[k] = A->k32[col * np_ + J[k]];
        rhs(s->w0, y, u, v, n, b[col]);
    }
    solve6(M, 2, b, coef);
    float wsum = (float)np_max(M[0][0], 1e-30);
    for (int col = 0; col < 2; col++) {
        for (Py_ssize_t k = 0; k < n; k++) y[k] = A->k32[col * np_ + J[k]];
        float cf[6], es = 0.0f;
        as_float(coef[col], cf);
        for (Py_ssize_t k = 0; k < n; k++) {
            s->r[k] = y[k] - value(cf, u[k], v[k]);
            es += s->w0[k] * (s->r[k] * s->r[k]);
        }
        float rms = sqrtf(es / wsum);
        float inv_cut = 1.0f / (3.0f * rms + 1e-30f);
        for (Py_ssize_t k = 0; k < n; k++) s->w[k] = s->w0[k] * tukey(s->r[k], inv_cut);
        double Mw[6][6], bw[1][6], cw[1][6];
        normal_matrix(s->w, u, v, n, Mw);
        rhs(s->w, y, u, v, n, bw[0]);
        solve6(Mw, 1, bw, cw);
        for (int a = 0; a < 6; a++) coef[col][a] = cw[0][a];
    }
    A->e1[i] = coef[0][1] / A->rho;
    A->k1ss[i] = coef[0][3] / A->rho2;
    A->e2[i] = coef[1][2] / A->rho;
    A->k2ss[i] = coef[1][5] / A->rho2;
}

int crest_pass(const CrestArgs *A, int which) {
    Py_ssize_t most = 0;
    for (Py_ssize_t r = 0; r < A->nrows; r++) {
        Py_ssize_t i = A->rows[r], c = A->indptr[i + 1] - A->indptr[i];
        if (c > most) most = c;
    }
    Scratch s;
    if (!scratch_alloc(&s, most)) return 0;
    for (Py_ssize_t r = 0; r < A->nrows; r++) {
        if (which == 0)
            quadric_one(A, A->rows[r], &s);
        else
            kfield_one(A, A->rows[r], &s);
    }
    scratch_free(&s);
    return 1;
}
