# cython: language_level=3
"""The crest detector's per-vertex fits, one centre after another, without the GIL.

The compiled counterpart of :func:`voroskel.robust.crests.crest_field`'s numpy fits
(``_Fitter.quadric`` and ``_Fitter.kfield``), which stay the reference and document the
method: the same weights, frames, Tukey rounds and 6 x 6 Cholesky solves, summed over
each centre's ball in pair order instead of over padded chunks. Every parameter comes
in as an argument. Positions are in units of the fit radius; calls on disjoint ``rows``
may run in threads at once.
"""

from libc.math cimport acos, atan2, cos, fabs, sin, sqrt
from libc.stdint cimport int32_t, int64_t
from libc.stdlib cimport free, malloc

cdef double PI = 3.14159265358979323846


cdef inline double tukey(double r, double cut) noexcept nogil:
    cdef double q = r / cut
    q = 1.0 - q * q
    return q * q if q > 0.0 else 0.0


cdef void smallest_eigenvector(double *S, double *v) noexcept nogil:
    """Unit eigenvector of the smallest eigenvalue of the symmetric S (xx yy zz xy xz yz),
    zero where none is defined (robust.linalg.sym3_eigenvalues / sym3_eigenvector)."""
    cdef double a = S[0], b = S[1], c = S[2], d = S[3], e = S[4], f = S[5]
    cdef double q = (a + b + c) / 3.0
    cdef double aa = a - q, bb = b - q, cc = c - q
    cdef double p = sqrt((aa * aa + bb * bb + cc * cc + 2.0 * (d * d + e * e + f * f)) / 6.0)
    cdef double s = p if p > 0 else 1.0
    cdef double A = aa / s, B = bb / s, C = cc / s, D = d / s, E = e / s, Fv = f / s
    cdef double half_det = 0.5 * (A * (B * C - Fv * Fv) - D * (D * C - Fv * E)
                                  + E * (D * Fv - B * E))
    if half_det > 1.0:
        half_det = 1.0
    elif half_det < -1.0:
        half_det = -1.0
    cdef double lam = q + 2.0 * p * cos(acos(half_det) / 3.0 + 2.0 * PI / 3.0)
    cdef double r0[3]
    cdef double r1[3]
    cdef double r2[3]
    cdef double cand[9]
    r0[0] = a - lam; r0[1] = d; r0[2] = e
    r1[0] = d; r1[1] = b - lam; r1[2] = f
    r2[0] = e; r2[1] = f; r2[2] = c - lam
    cross(r0, r1, cand)
    cross(r0, r2, cand + 3)
    cross(r1, r2, cand + 6)
    cdef int k, best = 0
    cdef double n2, top = -1.0
    for k in range(3):
        n2 = dot(cand + 3 * k, cand + 3 * k)
        if n2 > top:
            top = n2
            best = k
    cdef double scale = 1.0 / sqrt(top) if top > 0 else 0.0
    for k in range(3):
        v[k] = cand[3 * best + k] * scale


cdef inline double dot(const double *a, const double *b) noexcept nogil:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


cdef inline void cross(const double *a, const double *b, double *out) noexcept nogil:
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


cdef void pca_normal(int K, const double *w, const double *D, const double *ref,
                     double *v) noexcept nogil:
    """Weighted PCA normal of the offsets D (K x 3) oriented like ref (crests._pca_normal)."""
    cdef double W = 0.0
    cdef double mu[3]
    cdef double S[6]
    cdef int k, a
    mu[0] = mu[1] = mu[2] = 0.0
    for a in range(6):
        S[a] = 0.0
    for k in range(K):
        W += w[k]
        for a in range(3):
            mu[a] += w[k] * D[3 * k + a]
        S[0] += w[k] * D[3 * k] * D[3 * k]
        S[1] += w[k] * D[3 * k + 1] * D[3 * k + 1]
        S[2] += w[k] * D[3 * k + 2] * D[3 * k + 2]
        S[3] += w[k] * D[3 * k] * D[3 * k + 1]
        S[4] += w[k] * D[3 * k] * D[3 * k + 2]
        S[5] += w[k] * D[3 * k + 1] * D[3 * k + 2]
    if W < 1e-30:
        W = 1e-30
    for a in range(3):
        mu[a] /= W
    S[0] = S[0] / W - mu[0] * mu[0]
    S[1] = S[1] / W - mu[1] * mu[1]
    S[2] = S[2] / W - mu[2] * mu[2]
    S[3] = S[3] / W - mu[0] * mu[1]
    S[4] = S[4] / W - mu[0] * mu[2]
    S[5] = S[5] / W - mu[1] * mu[2]
    smallest_eigenvector(S, v)
    if dot(v, ref) < 0:
        for a in range(3):
            v[a] = -v[a]
    if not dot(v, v) > 0.5:  # a ball without a plane: the vertex normal stands in
        for a in range(3):
            v[a] = ref[a]
    if not dot(v, v) > 0.5:
        v[0] = 0.0; v[1] = 0.0; v[2] = 1.0


cdef void make_frame(const double *n, double *fr) noexcept nogil:
    """Rows t1, t2 = n x t1, n of a unit normal (crests._frame)."""
    cdef double t[3]
    if fabs(n[0]) < 0.9:
        t[0] = 0.0; t[1] = n[2]; t[2] = -n[1]
    else:
        t[0] = -n[2]; t[1] = 0.0; t[2] = n[0]
    cdef double s = sqrt(dot(t, t))
    fr[0] = t[0] / s; fr[1] = t[1] / s; fr[2] = t[2] / s
    cross(n, fr, fr + 3)
    fr[6] = n[0]; fr[7] = n[1]; fr[8] = n[2]


cdef void tilt(const double *fr, const double *c, double *m) noexcept nogil:
    """Unit normal of the quadric c at the centre (crests._tilt)."""
    cdef int a
    for a in range(3):
        m[a] = fr[6 + a] - c[1] * fr[a] - c[2] * fr[3 + a]
    cdef double s = sqrt(dot(m, m))
    for a in range(3):
        m[a] /= s


cdef inline void accumulate(double wk, double u, double v, double y, double *S,
                            double *b) noexcept nogil:
    """Add one point to the moments S (see :func:`moments`) and the sums b = w y phi
    (b[3], b[5] still without their factor 1/2)."""
    cdef double wu = wk * u, wv = wk * v, wy = wk * y
    cdef double wuu = wu * u, wvv = wv * v, uv = u * v
    S[0] += wk; S[1] += wu; S[2] += wv
    S[3] += wuu; S[4] += wu * v; S[5] += wvv
    S[6] += wuu * u; S[7] += wuu * v; S[8] += wvv * u; S[9] += wvv * v
    S[10] += wuu * u * u; S[11] += wuu * uv; S[12] += wuu * v * v
    S[13] += wvv * uv; S[14] += wvv * v * v
    b[0] += wy; b[1] += wy * u; b[2] += wy * v
    b[3] += wy * u * u; b[4] += wy * uv; b[5] += wy * v * v


cdef inline void clear(double *S, double *b) noexcept nogil:
    cdef int a
    for a in range(15):
        S[a] = 0.0
    for a in range(6):
        b[a] = 0.0


cdef void moments(int K, const double *w, const double *u, const double *v,
                  double *S) noexcept nogil:
    """The 15 weighted moments sum w u^p v^q, p + q <= 4, of the quadric basis
    phi = [1, u, v, u^2/2, uv, v^2/2] (every entry of sum w phi phi^T is one of them):
    S = [00, 10, 01, 20, 11, 02, 30, 21, 12, 03, 40, 31, 22, 13, 04]."""
    cdef int k, a
    cdef double wk, wu, wv, wuu, wvv, uv
    for a in range(15):
        S[a] = 0.0
    for k in range(K):
        wk = w[k]
        if wk == 0.0:
            continue
        wu = wk * u[k]
        wv = wk * v[k]
        wuu = wu * u[k]
        wvv = wv * v[k]
        uv = u[k] * v[k]
        S[0] += wk; S[1] += wu; S[2] += wv
        S[3] += wuu; S[4] += wu * v[k]; S[5] += wvv
        S[6] += wuu * u[k]; S[7] += wuu * v[k]; S[8] += wvv * u[k]; S[9] += wvv * v[k]
        S[10] += wuu * u[k] * u[k]; S[11] += wuu * uv; S[12] += wuu * v[k] * v[k]
        S[13] += wvv * uv; S[14] += wvv * v[k] * v[k]


cdef void rhs(int K, const double *w, const double *u, const double *v, const double *y,
              double *b) noexcept nogil:
    """sum w y phi."""
    cdef int k, a
    cdef double wy
    for a in range(6):
        b[a] = 0.0
    for k in range(K):
        wy = w[k] * y[k]
        if wy == 0.0:
            continue
        b[0] += wy; b[1] += wy * u[k]; b[2] += wy * v[k]
        b[3] += wy * u[k] * u[k]; b[4] += wy * u[k] * v[k]; b[5] += wy * v[k] * v[k]
    b[3] *= 0.5
    b[5] *= 0.5


cdef void solve(const double *S, const double *b, double ridge, double *c) noexcept nogil:
    """The normal equations sum w phi phi^T c = b from the moments S, by a Cholesky with
    the relative Tikhonov term (robust.linalg.solve_spd, crests._solve)."""
    cdef double M[36]
    cdef double L[36]
    cdef double inv[6]
    cdef double z[6]
    cdef int a, bb, i
    cdef double s, reg = 0.0
    # the lower triangle of sum w phi phi^T, row by row
    M[0] = S[0]
    M[6] = S[1]; M[7] = S[3]
    M[12] = S[2]; M[13] = S[4]; M[14] = S[5]
    M[18] = 0.5 * S[3]; M[19] = 0.5 * S[6]; M[20] = 0.5 * S[7]; M[21] = 0.25 * S[10]
    M[24] = S[4]; M[25] = S[7]; M[26] = S[8]; M[27] = 0.5 * S[11]; M[28] = S[12]
    M[30] = 0.5 * S[5]; M[31] = 0.5 * S[8]; M[32] = 0.5 * S[9]; M[33] = 0.25 * S[12]
    M[34] = 0.5 * S[13]; M[35] = 0.25 * S[14]
    for a in range(6):
        reg += M[7 * a]
    reg = ridge * reg + 1e-300
    for a in range(6):
        for bb in range(a + 1):
            s = M[6 * a + bb] + reg if a == bb else M[6 * a + bb]
            for i in range(bb):
                s -= L[6 * a + i] * L[6 * bb + i]
            if a == bb:
                L[7 * a] = sqrt(s if s > reg else reg)
                inv[a] = 1.0 / L[7 * a]
            else:
                L[6 * a + bb] = s * inv[bb]
    for a in range(6):
        s = b[a]
        for i in range(a):
            s -= L[6 * a + i] * z[i]
        z[a] = s * inv[a]
    for a in range(5, -1, -1):
        s = z[a]
        for i in range(a + 1, 6):
            s -= L[6 * i + a] * c[i]
        c[a] = s * inv[a]


cdef void fit(int K, const double *w, const double *u, const double *v, const double *y,
              double ridge, double *c) noexcept nogil:
    """Weighted least-squares quadric y(u, v) (crests._solve of the _Design sums)."""
    cdef double S[15]
    cdef double b[6]
    moments(K, w, u, v, S)
    rhs(K, w, u, v, y, b)
    solve(S, b, ridge, c)


cdef inline double value(const double *c, double u, double v) noexcept nogil:
    return c[0] + c[1] * u + c[2] * v + 0.5 * c[3] * u * u + c[4] * u * v + 0.5 * c[5] * v * v


cdef void principal(const double *c, const double *fr, double *k1, double *k2,
                    double *d1, double *d2) noexcept nogil:
    """Principal curvatures and directions of the height quadric c (crests.principal)."""
    cdef double c1 = c[1], c2 = c[2]
    cdef double g = sqrt(1.0 + c1 * c1 + c2 * c2)
    cdef double E = 1.0 + c1 * c1, Fm = c1 * c2, G = 1.0 + c2 * c2
    cdef double L = -c[3] / g, Mm = -c[4] / g, N = -c[5] / g
    cdef double det = E * G - Fm * Fm
    cdef double w11 = (G * L - Fm * Mm) / det, w12 = (G * Mm - Fm * N) / det
    cdef double w21 = (E * Mm - Fm * L) / det, w22 = (E * N - Fm * Mm) / det
    cdef double p = 0.5 * (w11 + w22), q = 0.5 * (w11 - w22), off = 0.5 * (w12 + w21)
    cdef double rad = sqrt(q * q + off * off)
    cdef double theta = 0.5 * atan2(off, q)
    cdef double f[3]
    cdef int a
    tilt(fr, c, f)
    for a in range(3):
        d1[a] = cos(theta) * fr[a] + sin(theta) * fr[3 + a]
    cdef double s = dot(d1, f)
    for a in range(3):
        d1[a] -= s * f[a]
    s = sqrt(dot(d1, d1))
    for a in range(3):
        d1[a] /= s
    cross(f, d1, d2)
    k1[0] = p + rad
    k2[0] = p - rad


cdef int largest_ball(const int64_t[::1] indptr, const int64_t[::1] rows) noexcept:
    """The most points a ball of the centres ``rows`` holds (the scratch buffers' size)."""
    cdef Py_ssize_t r, i
    cdef int64_t most = 0
    for r in range(rows.shape[0]):
        i = rows[r]
        if indptr[i + 1] - indptr[i] > most:
            most = indptr[i + 1] - indptr[i]
    return <int>most


def fit_quadrics(const double[:, ::1] P, const double[:, ::1] N, const int64_t[::1] indptr,
                 const int32_t[::1] indices, const int64_t[::1] rows, double cut, int rounds,
                 int min_points, double ridge, double[::1] k1, double[::1] k2,
                 double[:, ::1] d1, double[:, ::1] d2, double[:, ::1] foot,
                 unsigned char[::1] keep) -> None:
    """Robust quadric fits at the centres ``rows`` (crests._Fitter.quadric), in place.

    The numpy code's steps in as few passes over each ball as their order allows: the
    offsets, weights and PCA sums together, the sheet test, then each fit's
    residuals, frame and sums together.
    """
    cdef Py_ssize_t r, i, j, start, k
    cdef int K, a, it, most, agreeing, kept
    most = largest_ball(indptr, rows)
    cdef double *buf = <double *> malloc(max(most, 1) * 8 * sizeof(double))
    if buf == NULL:
        raise MemoryError()
    cdef double *D = buf
    cdef double *w0 = buf + 3 * most
    cdef double *u = buf + 4 * most
    cdef double *v = buf + 5 * most
    cdef double *z = buf + 6 * most
    cdef double *agree = buf + 7 * most
    cdef double ref[3]
    cdef double nrm[3]
    cdef double fr[9]
    cdef double nf[9]
    cdef double c[6]
    cdef double t[3]
    cdef double S[15]
    cdef double b[6]
    cdef double d2sum, wsum, wagree, wk, uk, vk, zk
    try:
        with nogil:
            for r in range(rows.shape[0]):
                i = rows[r]
                start = indptr[i]
                K = <int>(indptr[i + 1] - start)
                for k in range(K):
                    j = indices[start + k]
                    for a in range(3):
                        D[3 * k + a] = P[j, a] - P[i, a]
                    d2sum = dot(D + 3 * k, D + 3 * k)
                    w0[k] = (1.0 - d2sum) * (1.0 - d2sum) if d2sum < 1.0 else 0.0
                for a in range(3):
                    ref[a] = N[i, a]
                pca_normal(K, w0, D, ref, nrm)
                # the same sheet only (crests._Fitter.quadric)
                wsum = 0.0
                wagree = 0.0
                for k in range(K):
                    j = indices[start + k]
                    agree[k] = 1.0 if (N[j, 0] * nrm[0] + N[j, 1] * nrm[1]
                                       + N[j, 2] * nrm[2]) > 0 else 0.0
                    wsum += w0[k]
                    wagree += w0[k] * agree[k]
                if 2.0 * wagree < wsum:  # most of the weight disagrees: the majority rules
                    for a in range(3):
                        nrm[a] = -nrm[a]
                        ref[a] = -ref[a]
                    for k in range(K):
                        agree[k] = 1.0 - agree[k]
                agreeing = 1
                for k in range(K):
                    if agree[k] == 0.0 and w0[k] > 0.0:
                        w0[k] = 0.0
                        agreeing = 0
                if not agreeing:
                    pca_normal(K, w0, D, ref, nrm)
                # the plain fit in the PCA frame
                make_frame(nrm, fr)
                clear(S, b)
                for k in range(K):
                    u[k] = dot(fr, D + 3 * k)
                    v[k] = dot(fr + 3, D + 3 * k)
                    z[k] = dot(fr + 6, D + 3 * k)
                    if w0[k] != 0.0:
                        accumulate(w0[k], u[k], v[k], z[k], S, b)
                b[3] *= 0.5
                b[5] *= 0.5
                solve(S, b, ridge, c)
                # Tukey rounds: each point's weight from the last fit's residual, the
                # first round in the frame of that fit's normal
                kept = 0
                for it in range(rounds):
                    if it == 0:
                        tilt(fr, c, t)
                        make_frame(t, nf)
                    clear(S, b)
                    kept = 0
                    for k in range(K):
                        wk = w0[k] * tukey(z[k] - value(c, u[k], v[k]), cut)
                        if it == 0:
                            u[k] = dot(nf, D + 3 * k)
                            v[k] = dot(nf + 3, D + 3 * k)
                            z[k] = dot(nf + 6, D + 3 * k)
                        keep[start + k] = wk > 0.0
                        if wk != 0.0:
                            kept += 1
                            accumulate(wk, u[k], v[k], z[k], S, b)
                    if it == 0:
                        for a in range(9):
                            fr[a] = nf[a]
                    b[3] *= 0.5
                    b[5] *= 0.5
                    solve(S, b, ridge, c)
                if rounds == 0:
                    for k in range(K):
                        keep[start + k] = w0[k] > 0.0
                        if w0[k] > 0.0:
                            kept += 1
                principal(c, fr, &k1[i], &k2[i], &d1[i, 0], &d2[i, 0])
                if kept < min_points:  # too few points for the six terms: no curvature
                    k1[i] = 0.0
                    k2[i] = 0.0
                for a in range(3):
                    foot[i, a] = P[i, a] + c[0] * fr[6 + a]
    finally:
        free(buf)


def fit_kfields(const double[:, ::1] P, const double[:, ::1] foot, const double[:, ::1] d1,
                const double[:, ::1] d2, const double[::1] k1, const double[::1] k2,
                const int64_t[::1] indptr, const int32_t[::1] indices,
                const unsigned char[::1] keep, const int64_t[::1] rows, double wd_scale,
                double tukey_cut, int rounds, double ridge, double[::1] e1, double[::1] e2,
                double[::1] k1ss, double[::1] k2ss) -> None:
    """Robust quadratic fits of the k1 and k2 fields at the centres ``rows`` over the foot
    points in the (d1, d2) frame (crests._Fitter.kfield), in place."""
    cdef Py_ssize_t r, i, j, start, k
    cdef int K, a, it, field, most
    most = largest_ball(indptr, rows)
    cdef double *buf = <double *> malloc(max(most, 1) * 5 * sizeof(double))
    if buf == NULL:
        raise MemoryError()
    cdef double *wd = buf
    cdef double *w = buf + most
    cdef double *u = buf + 2 * most
    cdef double *v = buf + 3 * most
    cdef double *y = buf + 4 * most
    cdef double c[6]
    cdef double X[3]
    cdef double S[15]
    cdef double b[6]
    cdef double dd, q, wsum, rms, res
    try:
        with nogil:
            for r in range(rows.shape[0]):
                i = rows[r]
                start = indptr[i]
                K = <int>(indptr[i + 1] - start)
                wsum = 0.0
                for k in range(K):
                    j = indices[start + k]
                    dd = 0.0
                    for a in range(3):
                        q = P[j, a] - P[i, a]
                        dd += q * q
                        X[a] = foot[j, a] - foot[i, a]
                    q = 1.0 - dd * wd_scale
                    wd[k] = q * q if (q > 0.0 and keep[start + k]) else 0.0
                    wsum += wd[k]
                    u[k] = d1[i, 0] * X[0] + d1[i, 1] * X[1] + d1[i, 2] * X[2]
                    v[k] = d2[i, 0] * X[0] + d2[i, 1] * X[1] + d2[i, 2] * X[2]
                if wsum < 1e-30:
                    wsum = 1e-30
                moments(K, wd, u, v, S)  # the plain fit's system, the same for both fields
                for field in range(2):
                    for k in range(K):
                        j = indices[start + k]
                        y[k] = k1[j] if field == 0 else k2[j]
                    rhs(K, wd, u, v, y, b)
                    solve(S, b, ridge, c)
                    for it in range(rounds):
                        rms = 0.0
                        for k in range(K):
                            res = y[k] - value(c, u[k], v[k])
                            w[k] = res  # the residual, for the weights below
                            rms += wd[k] * res * res
                        rms = sqrt(rms / wsum)
                        for k in range(K):
                            w[k] = wd[k] * tukey(w[k], tukey_cut * rms + 1e-30)
                        fit(K, w, u, v, y, ridge, c)
                    if field == 0:
                        e1[i] = c[1]
                        k1ss[i] = c[3]
                    else:
                        e2[i] = c[2]
                        k2ss[i] = c[5]
    finally:
        free(buf)


def ball_rows(const int32_t[:, ::1] pairs, Py_ssize_t n, int64_t[::1] indptr,
              int32_t[::1] indices) -> None:
    """CSR rows of every point's ball from its pairs, the point itself included, in place
    (crests._ball's sparse-matrix pass): row ``i`` lists the partners of the pairs
    ``(i, j)``, then of the pairs ``(j, i)``, in pair order, then ``i``. ``indptr`` has
    ``n + 1`` entries, ``indices`` ``2 len(pairs) + n``."""
    cdef Py_ssize_t k, i, m = pairs.shape[0]
    cdef int64_t *fill = <int64_t *> malloc(max(n, 1) * sizeof(int64_t))
    if fill == NULL:
        raise MemoryError()
    try:
        with nogil:
            for i in range(n + 1):
                indptr[i] = 0
            for k in range(m):
                indptr[pairs[k, 0] + 1] += 1
                indptr[pairs[k, 1] + 1] += 1
            for i in range(n):
                indptr[i + 1] += indptr[i] + 1  # + 1: the point itself
                fill[i] = indptr[i]
            for k in range(m):
                indices[fill[pairs[k, 0]]] = pairs[k, 1]
                fill[pairs[k, 0]] += 1
            for k in range(m):
                indices[fill[pairs[k, 1]]] = pairs[k, 0]
                fill[pairs[k, 1]] += 1
            for i in range(n):
                indices[fill[i]] = <int32_t>i
    finally:
        free(fill)
