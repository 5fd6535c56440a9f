/*
 * The per-vertex fits of voroskel.crests (its _Fitter.quadric and _Fitter.kfield), eight
 * centres at a time (LANES, below) where numpy takes chunks of thousands.
 *
 * Bit for bit the numpy code: the same float32 and float64 operations in the same
 * order. numpy sums its (K, c) arrays over K one row after another, which is the loop
 * over a lane's neighbours here; its padding of short balls (and this code's) adds
 * zeros, which change no sum. Every sum below starts at 0 and adds in neighbour order, every product and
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

/* the end of crests._pca, from its sums W, mu (float64) and S (float32) */
static void pca_finish(double W, const double mu_in[3], const float S[3][3], const float ref[3],
                       float out[3]) {
    double mu[3], Cm[3][3], v[3];
    W = np_max(W, 1e-30);
    for (int a = 0; a < 3; a++) mu[a] = mu_in[a] / W;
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

/*
 * The pair loops run over LANES centres at once, as numpy runs them over a chunk: the
 * arrays are (K, LANES), a lane's neighbours past its own count repeat its last one
 * with weight 0 (numpy's padding), and the loop over the lanes of one pair is what the
 * compiler turns into vector instructions. Everything per centre (eigenvectors, the
 * 6 x 6 solves, frames, curvature) is scalar, lane by lane.
 */
#define LANES 8
#define FOR_LANES for (int l = 0; l < LANES; l++)

typedef struct {
    Py_ssize_t K; /* rows: the longest ball of the group */
    int bad;      /* a ball held an index out of range */
    int32_t *J;
    float *D[3], *U[3], *d2, *w0, *w, *r, *y, *valid;
    unsigned char *agree;
} Group;

static int group_alloc(Group *g, Py_ssize_t most) {
    size_t n = (size_t)(most > 0 ? most : 1) * LANES;
    g->J = (int32_t *)malloc(n * sizeof(int32_t));
    float *block = (float *)malloc(n * 14 * sizeof(float));
    g->agree = (unsigned char *)malloc(n);
    if (g->J == NULL || block == NULL || g->agree == NULL) {
        free(g->J);
        free(block);
        free(g->agree);
        return 0;
    }
    for (int a = 0; a < 3; a++) {
        g->D[a] = block + a * n;
        g->U[a] = block + (3 + a) * n;
    }
    g->d2 = block + 6 * n;
    g->w0 = block + 7 * n;
    g->w = block + 8 * n;
    g->r = block + 9 * n;
    g->y = block + 10 * n;
    g->valid = block + 11 * n;
    return 1;
}

static void group_free(Group *g) {
    free(g->J);
    free(g->D[0]);
    free(g->agree);
}

/* the neighbours of the group's centres (padded) and their offsets from P */
static void gather(const CrestArgs *A, const int64_t ids[LANES], Group *g) {
    Py_ssize_t K = 0, cnt[LANES], n0[LANES];
    FOR_LANES {
        n0[l] = A->indptr[ids[l]];
        cnt[l] = A->indptr[ids[l] + 1] - n0[l];
        if (cnt[l] > K) K = cnt[l];
    }
    g->K = K;
    for (Py_ssize_t k = 0; k < K; k++)
        FOR_LANES {
            Py_ssize_t kk = k < cnt[l] ? k : cnt[l] - 1;
            int32_t j = A->indices[n0[l] + kk];
            if (j < 0 || j >= A->n) {
                g->bad = 1;
                j = 0;
            }
            g->J[k * LANES + l] = j;
            g->valid[k * LANES + l] = k < cnt[l] ? 1.0f : 0.0f;
        }
}

static void offsets(const float *P, Py_ssize_t npts, const int64_t ids[LANES], Group *g) {
    for (int a = 0; a < 3; a++) {
        const float *row = P + a * npts;
        float pi[LANES];
        FOR_LANES pi[l] = row[ids[l]];
        for (Py_ssize_t k = 0; k < g->K; k++)
            FOR_LANES g->D[a][k * LANES + l] = row[g->J[k * LANES + l]] - pi[l];
    }
    for (Py_ssize_t k = 0; k < g->K; k++)
        FOR_LANES {
            Py_ssize_t q = k * LANES + l;
            g->d2[q] = (g->D[0][q] * g->D[0][q] + g->D[1][q] * g->D[1][q]) + g->D[2][q] * g->D[2][q];
        }
}

/* _Design.normal_matrix of every lane */
static void normal_matrix(const float *w, const float *u, const float *v, Py_ssize_t K,
                          double M[LANES][6][6]) {
    float s[15][LANES] = {{0}};
    for (Py_ssize_t k = 0; k < K; k++) {
        const float *wk = w + k * LANES, *uk = u + k * LANES, *vk = v + k * LANES;
        FOR_LANES {
            float uu = uk[l] * uk[l], uv = uk[l] * vk[l], vv = vk[l] * vk[l];
            float wuu = wk[l] * uu, wvv = wk[l] * vv;
            s[0][l] += wk[l];
            s[1][l] += wk[l] * uk[l];
            s[2][l] += wk[l] * vk[l];
            s[3][l] += wuu;
            s[4][l] += wk[l] * uv;
            s[5][l] += wvv;
            s[6][l] += wuu * uk[l];
            s[7][l] += wuu * vk[l];
            s[8][l] += wvv * uk[l];
            s[9][l] += wvv * vk[l];
            s[10][l] += wuu * uu;
            s[11][l] += wuu * uv;
            s[12][l] += wuu * vv;
            s[13][l] += wvv * uv;
            s[14][l] += wvv * vv;
        }
    }
    FOR_LANES
        for (int a = 0; a < 6; a++)
            for (int b = 0; b < 6; b++)
                M[l][a][b] = (double)s[MOMENT[a][b]][l] * (FAC[a] * FAC[b]);
}

/* _Design.rhs of every lane */
static void rhs(const float *w, const float *y, const float *u, const float *v, Py_ssize_t K,
                double out[LANES][6]) {
    float s[6][LANES] = {{0}};
    for (Py_ssize_t k = 0; k < K; k++) {
        const float *wk = w + k * LANES, *yk = y + k * LANES;
        const float *uk = u + k * LANES, *vk = v + k * LANES;
        FOR_LANES {
            float wy = wk[l] * yk[l];
            s[0][l] += wy;
            s[1][l] += wy * uk[l];
            s[2][l] += wy * vk[l];
            s[3][l] += wy * (uk[l] * uk[l]);
            s[4][l] += wy * (uk[l] * vk[l]);
            s[5][l] += wy * (vk[l] * vk[l]);
        }
    }
    FOR_LANES {
        for (int a = 0; a < 6; a++) out[l][a] = (double)s[a][l];
        out[l][3] *= 0.5;
        out[l][5] *= 0.5;
    }
}

/* the least-squares fit of y over the group's (u, v) with weights w, lane by lane */
static void fit(const float *w, const float *y, const float *u, const float *v, Py_ssize_t K,
                double c[LANES][6]) {
    double M[LANES][6][6], b[LANES][6];
    normal_matrix(w, u, v, K, M);
    rhs(w, y, u, v, K, b);
    FOR_LANES solve6(M[l], 1, (const double(*)[6])b[l], (double(*)[6])c[l]);
}

/* crests._pca of every lane: its sums over the pairs, then pca_finish */
static void pca(const Group *g, const float *w, const float ref[LANES][3], float out[LANES][3]) {
    double W[LANES] = {0}, mu[3][LANES] = {{0}};
    float S[3][3][LANES] = {{{0}}};
    for (Py_ssize_t k = 0; k < g->K; k++) {
        Py_ssize_t q0 = k * LANES;
        FOR_LANES {
            float wk = w[q0 + l], wD[3];
            W[l] += (double)wk;
            for (int a = 0; a < 3; a++) {
                wD[a] = g->D[a][q0 + l] * wk;
                mu[a][l] += (double)wD[a];
            }
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) S[a][b][l] += wD[a] * g->D[b][q0 + l];
        }
    }
    FOR_LANES {
        double m[3] = {mu[0][l], mu[1][l], mu[2][l]};
        float Sl[3][3];
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) Sl[a][b] = S[a][b][l];
        pca_finish(W[l], m, (const float(*)[3])Sl, ref[l], out[l]);
    }
}

/* u, v, z of the offsets in each lane's frame */
static void project(Group *g, const float F[LANES][3][3]) {
    for (int b = 0; b < 3; b++)
        for (Py_ssize_t k = 0; k < g->K; k++)
            FOR_LANES {
                Py_ssize_t q = k * LANES + l;
                g->U[b][q] = (F[l][b][0] * g->D[0][q] + F[l][b][1] * g->D[1][q]) +
                             F[l][b][2] * g->D[2][q];
            }
}

/* _Fitter.quadric for the centres ids (nl of them real, the rest repeats) */
static void quadric_group(const CrestArgs *A, const int64_t ids[LANES], int nl, Group *g) {
    Py_ssize_t np_ = A->n, K;
    gather(A, ids, g);
    offsets(A->P, np_, ids, g);
    K = g->K;
    for (Py_ssize_t q = 0; q < K * LANES; q++) {
        float w = np_maxf(1.0f - g->d2[q], 0.0f);
        w *= w;
        g->w0[q] = w * g->valid[q];
    }
    float ref[LANES][3], nrm[LANES][3];
    FOR_LANES for (int a = 0; a < 3; a++) ref[l][a] = A->N[a * np_ + ids[l]];
    pca(g, g->w0, (const float(*)[3])ref, nrm);
    float sa[LANES] = {0}, sw[LANES] = {0};
    for (Py_ssize_t k = 0; k < K; k++)
        FOR_LANES {
            Py_ssize_t q = k * LANES + l, j = g->J[q];
            float dot = (A->N[j] * nrm[l][0] + A->N[np_ + j] * nrm[l][1]) +
                        A->N[2 * np_ + j] * nrm[l][2];
            g->agree[q] = dot > 0;
            sa[l] += g->w0[q] * (g->agree[q] ? 1.0f : 0.0f);
            sw[l] += g->w0[q];
        }
    int other[LANES], any = 0;
    FOR_LANES {
        other[l] = 0;
        if (2.0f * sa[l] < sw[l]) {
            for (int a = 0; a < 3; a++) {
                nrm[l][a] *= -1.0f;
                ref[l][a] *= -1.0f;
            }
            for (Py_ssize_t k = 0; k < K; k++) g->agree[k * LANES + l] = !g->agree[k * LANES + l];
        }
    }
    for (Py_ssize_t k = 0; k < K; k++)
        FOR_LANES {
            Py_ssize_t q = k * LANES + l;
            if (!g->agree[q] && g->w0[q] > 0) {
                g->w0[q] = 0.0f;
                other[l] = 1;
            }
        }
    FOR_LANES any |= other[l];
    if (any) { /* only the lanes that dropped pairs take the new normal */
        float again[LANES][3];
        pca(g, g->w0, (const float(*)[3])ref, again);
        FOR_LANES if (other[l]) for (int a = 0; a < 3; a++) nrm[l][a] = again[l][a];
    }
    float F[LANES][3][3];
    double c[LANES][6];
    FOR_LANES make_frame(nrm[l], F[l]);
    project(g, (const float(*)[3][3])F);
    fit(g->w0, g->U[2], g->U[0], g->U[1], K, c);
    float cf[LANES][6], inv_cut = 1.0f / A->cut;
    FOR_LANES as_float(c[l], cf[l]);
    for (Py_ssize_t k = 0; k < K; k++)
        FOR_LANES {
            Py_ssize_t q = k * LANES + l;
            g->w[q] = g->w0[q] * tukey(g->U[2][q] - value(cf[l], g->U[0][q], g->U[1][q]), inv_cut);
        }
    FOR_LANES {
        float t[3];
        tilt(F[l], c[l], t);
        make_frame(t, F[l]);
    }
    project(g, (const float(*)[3][3])F);
    fit(g->w, g->U[2], g->U[0], g->U[1], K, c);
    for (int l = 0; l < nl; l++) {
        Py_ssize_t i = ids[l], n0 = A->indptr[i], cnt = A->indptr[i + 1] - n0, kept = 0;
        double k1, k2;
        curvature(c[l], F[l], A->rho, &k1, &k2, A->d1 + 3 * i, A->d2 + 3 * i);
        for (Py_ssize_t k = 0; k < cnt; k++) {
            int keep = g->w[k * LANES + l] > 0;
            A->keep[n0 + k] = (unsigned char)keep;
            kept += keep;
        }
        if (kept < MIN_POINTS) k1 = k2 = 0.0;
        A->k1[i] = k1;
        A->k2[i] = k2;
        float c0 = (float)c[l][0];
        for (int a = 0; a < 3; a++) A->foot[a * np_ + i] = A->P[a * np_ + i] + c0 * F[l][2][a];
    }
}

/* _Fitter.kfield for the centres ids */
static void kfield_group(const CrestArgs *A, const int64_t ids[LANES], int nl, Group *g) {
    Py_ssize_t np_ = A->n, K, n0[LANES];
    gather(A, ids, g);
    offsets(A->P, np_, ids, g);
    K = g->K;
    FOR_LANES n0[l] = A->indptr[ids[l]];
    for (Py_ssize_t k = 0; k < K; k++)
        FOR_LANES {
            Py_ssize_t q = k * LANES + l;
            float w = np_maxf(1.0f - g->d2[q] * A->wd_scale, 0.0f);
            w *= w;
            float kept = g->valid[q] > 0 && A->keep[n0[l] + k] ? 1.0f : 0.0f;
            g->w0[q] = w * kept;
        }
    offsets(A->foot, np_, ids, g); /* the foot offsets, in the (d1, d2) frame */
    float R[LANES][2][3];
    FOR_LANES for (int a = 0; a < 3; a++) {
        R[l][0][a] = (float)A->d1[3 * ids[l] + a];
        R[l][1][a] = (float)A->d2[3 * ids[l] + a];
    }
    float *u = g->U[0], *v = g->U[1], *y = g->y;
    for (Py_ssize_t k = 0; k < K; k++)
        FOR_LANES {
            Py_ssize_t q = k * LANES + l;
            u[q] = (R[l][0][0] * g->D[0][q] + R[l][0][1] * g->D[1][q]) + R[l][0][2] * g->D[2][q];
            v[q] = (R[l][1][0] * g->D[0][q] + R[l][1][1] * g->D[1][q]) + R[l][1][2] * g->D[2][q];
        }
    double M[LANES][6][6], b[2][LANES][6], coef[2][LANES][6];
    normal_matrix(g->w0, u, v, K, M);
    for (int col = 0; col < 2; col++) {
        for (Py_ssize_t q = 0; q < K * LANES; q++) y[q] = A->k32[col * np_ + g->J[q]];
        rhs(g->w0, y, u, v, K, b[col]);
    }
    FOR_LANES {
        double B2[2][6], X2[2][6];
        for (int a = 0; a < 6; a++) {
            B2[0][a] = b[0][l][a];
            B2[1][a] = b[1][l][a];
        }
        solve6(M[l], 2, (const double(*)[6])B2, X2);
        for (int a = 0; a < 6; a++) {
            coef[0][l][a] = X2[0][a];
            coef[1][l][a] = X2[1][a];
        }
    }
    float wsum[LANES];
    FOR_LANES wsum[l] = (float)np_max(M[l][0][0], 1e-30);
    for (int col = 0; col < 2; col++) {
        for (Py_ssize_t q = 0; q < K * LANES; q++) y[q] = A->k32[col * np_ + g->J[q]];
        float cf[LANES][6], es[LANES] = {0}, inv_cut[LANES];
        FOR_LANES as_float(coef[col][l], cf[l]);
        for (Py_ssize_t k = 0; k < K; k++)
            FOR_LANES {
                Py_ssize_t q = k * LANES + l;
                g->r[q] = y[q] - value(cf[l], u[q], v[q]);
                es[l] += g->w0[q] * (g->r[q] * g->r[q]);
            }
        FOR_LANES inv_cut[l] = 1.0f / (3.0f * sqrtf(es[l] / wsum[l]) + 1e-30f);
        for (Py_ssize_t k = 0; k < K; k++)
            FOR_LANES {
                Py_ssize_t q = k * LANES + l;
                g->w[q] = g->w0[q] * tukey(g->r[q], inv_cut[l]);
            }
        fit(g->w, y, u, v, K, coef[col]);
    }
    for (int l = 0; l < nl; l++) {
        Py_ssize_t i = ids[l];
        A->e1[i] = coef[0][l][1] / A->rho;
        A->k1ss[i] = coef[0][l][3] / A->rho2;
        A->e2[i] = coef[1][l][2] / A->rho;
        A->k2ss[i] = coef[1][l][5] / A->rho2;
    }
}

int crest_pass(const CrestArgs *A, int which) {
    Py_ssize_t most = 0;
    for (Py_ssize_t r = 0; r < A->nrows; r++) {
        Py_ssize_t i = A->rows[r];
        if (i < 0 || i >= A->n) return -2;
        Py_ssize_t c = A->indptr[i + 1] - A->indptr[i];
        if (c <= 0) return -2; /* a ball holds its centre */
        if (c > most) most = c;
    }
    Group g;
    if (!group_alloc(&g, most)) return -1;
    g.bad = 0;
    for (Py_ssize_t r = 0; r < A->nrows; r += LANES) {
        int64_t ids[LANES];
        int nl = A->nrows - r < LANES ? (int)(A->nrows - r) : LANES;
        FOR_LANES ids[l] = A->rows[r + (l < nl ? l : nl - 1)];
        if (which == 0)
            quadric_group(A, ids, nl, &g);
        else
            kfield_group(A, ids, nl, &g);
    }
    group_free(&g);
    return g.bad ? -2 : 0;
}
