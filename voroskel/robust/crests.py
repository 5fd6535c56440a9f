"""Smooth crests: ridges and ravines as curvature extrema, at a scale set by the noise.

Conventions
-----------
* **What is measured**: the principal curvatures ``k1 >= k2`` (1 / mesh length) of a
  robust quadric fitted around every vertex over a ball of radius ``rho``, and their
  derivatives along their own principal directions ``d1``, ``d2``. **Signs**: on an
  outward-oriented mesh convex is positive (a sphere of radius ``R``:
  ``k1 = k2 = 1/R``; the inside of a bowl is negative).
* A **ridge** is where ``k1`` is maximal along ``d1`` and dominates, ``k1 > |k2|``: a
  convex crest. A **ravine** is where ``k2`` is minimal along ``d2`` and dominates,
  ``k2 < -|k1|``: a concave crest. Both come as mesh edges (bool masks over the rows
  of the given ``edges``, in OpenMesh's order: :mod:`voroskel.mesh.topology`).
* **Strength** (per vertex, dimensionless): the anisotropy ``(k1 - k2) / sigma_k``,
  ``sigma_k = C_K max(sigma, SIGMA_FLOOR h) h / rho³`` the curvature noise of one fit.
  It says how well a crest direction is defined there; 0 on an umbilic.
* **Lengths** are in ``h``, the noise-corrected mean edge length, and ``sigma`` is the
  noise level per coordinate, both from :func:`voroskel.robust.noise.estimate_noise`; every
  parameter below is relative to them, so one set serves every mesh and noise level.

Method (:func:`detect_crests`)
------------------------------
1. **Scale**: ``rho = clip(RHO_COEF (sigma/h)^RHO_POWER, RHO_MIN, RHO_MAX) h``. The
   crest's position error from noise falls like ``sigma h / rho⁴`` while the shape's
   bias grows like ``rho²``; the quarter power balances them on the study's shapes.
2. **Curvature**: per vertex, over the ball (biweight kernel; the same sheet only: the
   neighbours whose normal agrees with the averaged normal), a quadric height fit with
   intercept in the frame of the averaged normal, then a refit in the frame of the
   fitted normal with Tukey weights of the first fit's residuals at ``TUKEY
   sqrt(sigma² + (ROBUST_FLOOR h)²)``: the far side of a crease, which no quadric
   follows, drops out. ``k1``, ``k2``, ``d1``, ``d2`` from the shape operator.
3. **Crest field**: a weighted quadratic fit of the ``k1`` and ``k2`` fields over the
   pairs the curvature fit kept (kernel radius ``KFIELD_RATIO rho``), with one Tukey
   round at ``KFIELD_TUKEY`` times its own RMS residual. It gives ``e = dk/ds`` along
   the principal direction and the second derivative ``k_ss``.
4. **Crossings**: on edge ``(i, j)``, ``d_j`` flipped to agree with ``d_i`` and ``s``
   the edge's projection on their mean, the peak offsets ``o = -e / k_ss`` of both ends
   place the crest at ``p = (o_i + s + o_j) / 2``; the edge is crossed when
   ``-T_TOL <= p / s < 1 + T_TOL`` and both ends are dominant peaks (``k_ss < 0`` and
   ``k1 > |k2|`` for ridges, the mirror image for ravines). Unlike a sign test of
   ``e``, this keeps crests running through vertices (where ``e`` is rounding noise).
   Crossings are snapped to the nearer end and joined inside each triangle.
5. **Decision**: crest edges need a strength of ``Z_WEAK`` at both ends; after the
   clean-up a line is kept when it holds an edge of ``Z_STRONG`` and is at least
   ``MIN_LENGTH rho`` long. No quota: a clean sphere gives nothing.
6. **Clean curves**: in triangles with three crest edges the one running most across
   the crest goes (:func:`voroskel.robust.curves.break_triangles`); at junctions, the incident
   edges running across it by more than ``ACROSS_COS`` go, for ``THIN_ROUNDS`` rounds,
   when their other end keeps two edges (ladder rungs); spurs up to ``SPUR h``
   (:func:`voroskel.robust.curves.prune_spurs`); chain ends at most ``max(GAP_H h, GAP_RHO
   rho)`` apart whose crest directions point at each other (cosine ``GAP_COS``) are
   joined by the mesh edges under the straight segment.

This is the study's detector (issue 12, ``smoothcrest.FINAL``) with the same
parameters. It changes two things for speed that measurably change nothing (checked
on the study's 60 held-out and tuning cases): one Tukey round per fit instead of two
(the first fit's frame is the averaged mesh normal rather than a PCA normal) and the
crest field fitted in the tangent coordinates of the curvature fit (rotated to
``d1``, ``d2`` afterwards, which a full quadratic allows exactly).

Cost: the per-vertex fits are sums over ball pairs (about 67 per vertex at
``rho = 4h``), taken in float32 over chunks of vertices with similar neighbour counts
(rectangular ``(K, c)`` arrays, sums by ``einsum``), the 6 × 6 systems solved by a
Cholesky vectorized over the chunk, chunks spread over two threads. Where the compiled
kernels are built (:mod:`voroskel._native.kernels`) the same fits run in C, eight centres at a
time, bit for bit the numpy ones. For that the numpy code uses only arithmetic and
square roots in the fits: the PCA's smallest eigenvalue is found by Newton steps
(:func:`_chebyshev_root`) and the principal direction by a half-angle formula
(:func:`_half_angle`), where numpy's SIMD ``arccos`` and ``arctan2`` round differently
from the C library's; its sums run over the pairs in order (no operand of one column,
whose sum numpy would take pairwise). These replaced ``arccos``/``arctan2`` at the
rounding level: the robust lines of the seven meshes checked are unchanged.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from voroskel._native import kernels
from voroskel.mesh.orientation import row_norms, vertex_normals
from voroskel.robust import curves

#: Fit radius coefficient, in h: ``rho = RHO_COEF (sigma/h)^RHO_POWER h`` (calibrated in
#: the study on its tuning subset: 4h clean, about 6h at 0.25 %, 8h at 1 %).
RHO_COEF = 9.5
#: Power of the noise in the fit radius: noise error ~ rho^-4 against bias ~ rho^2.
RHO_POWER = 0.25
#: Smallest fit radius, in h: below 4h creases fragment on clean meshes (twin 0.73).
RHO_MIN = 4.0
#: Largest fit radius, in h: beyond it nearby creases bias the crests more than noise.
RHO_MAX = 9.0
#: Kernel radius of the crest-field fit over the fit radius: a wider, flatter weight
#: for the derivative of k (two scales helped the noisy twin).
KFIELD_RATIO = 1.6
#: Tukey constant of the curvature fit's robust weights (95 % efficiency).
TUKEY = 4.685
#: Floor of the robust scale, in h: a clean mesh still has rounding and model error.
ROBUST_FLOOR = 0.1
#: Tukey cut of the crest-field fit, in local RMS residuals.
KFIELD_TUKEY = 3.0
#: Tukey rounds of the curvature fit after its plain fit (the study had two: a second
#: one moves the study's results less than a 1 % change of rho does, for 10 % of the time).
QUADRIC_ROUNDS = 1
#: Tukey rounds of the crest-field fit (the study had two; likewise).
KFIELD_ROUNDS = 1
#: Curvature noise of one fit: ``std(k) = C_K sigma h / rho³`` (measured: 8.5-9.4 on the
#: ellipsoid, 7-8 on the twin).
C_K = 9.0
#: Noise floor, in h: clean meshes still have discretization noise.
SIGMA_FLOOR = 0.02
#: Strength both ends of a crest edge need.
Z_WEAK = 2.0
#: Strength some edge of a kept line needs.
Z_STRONG = 4.0
#: Shortest kept line, in rho: shorter ones are noise at the fit's own scale.
MIN_LENGTH = 2.0
#: Slack of the crossing test, in edge projections: a crest through a vertex counts on
#: both of its sides (the peanut's neck lies exactly on a vertex ring).
T_TOL = 0.1
#: Spurs up to this long are pruned, in h.
SPUR = 3.0
#: Gaps up to ``max(GAP_H h, GAP_RHO rho)`` between chain ends are closed.
GAP_H = 3.0
#: See :data:`GAP_H`.
GAP_RHO = 1.0
#: Two chain ends are joined when both crest directions point at the other end within
#: this cosine (about 45 degrees).
GAP_COS = 0.7
#: Samples of the straight segment of a closed gap, snapped to vertices.
GAP_SAMPLES = 12
#: Thinning rounds at junctions (each removes one layer of rungs).
THIN_ROUNDS = 3
#: Edges at a junction running across the crest by more than this cosine (30 degrees
#: off the crest line) may go.
ACROSS_COS = 0.5
#: Centres per chunk of the fits: about 10 MB of float32 pair arrays at 67 pairs each.
CHUNK = 2048
#: Threads over the chunks (numpy releases the GIL in its loops).
THREADS = 2
#: Relative Tikhonov term of the 6 × 6 systems (near-degenerate neighbourhoods).
RIDGE = 1e-7
#: Fewest points a curvature fit needs: the quadric has six terms.
MIN_POINTS = 6
#: Newton steps of the PCA's smallest eigenvalue (:func:`_chebyshev_root`): exact to
#: 1e-14 unless the two smallest eigenvalues agree to 1e-6 (no plane to find there).
NEWTON_STEPS = 16


@dataclass(frozen=True)
class Crests:
    """Ridges and ravines of smooth crests (see the module conventions).

    Attributes
    ----------
    ridge, ravine : (m,) bool arrays
        Clean crest curves over the rows of the given ``edges``.
    strength : (n,) float array
        The anisotropy ``(k1 - k2) / sigma_k`` per vertex (dimensionless).
    k1, k2 : (n,) float arrays
        Principal curvatures at the fit scale (1 / mesh length, convex positive).
    rho : float
        Fit radius, mesh units.
    h : float
        The edge length the parameters are relative to (the noise-corrected one).
    sigma : float
        Noise level used, mesh units (before the floor of :data:`SIGMA_FLOOR`).
    """

    ridge: np.ndarray
    ravine: np.ndarray
    strength: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    rho: float
    h: float
    sigma: float


def fit_radius(sigma: float, h: float) -> float:
    """The fit radius ``clip(RHO_COEF (sigma/h)^RHO_POWER, RHO_MIN, RHO_MAX) h``.

    Parameters
    ----------
    sigma : float
        Noise level, mesh units.
    h : float
        Noise-corrected mean edge length, mesh units.

    Returns
    -------
    float
        Mesh units.
    """
    ratio = max(float(sigma), 0.0) / h
    return float(np.clip(RHO_COEF * ratio**RHO_POWER, RHO_MIN, RHO_MAX) * h)


def detect_crests(V: np.ndarray, F: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray,
                  noise: Any) -> Crests:
    """Smooth ridges and ravines of an outward-oriented mesh (see the module conventions).

    Parameters
    ----------
    V : (n, 3) float array
    F : (f, 3) int array
        Consistently oriented triangles (outward: ridges convex).
    edges, edge_faces : (m, 2) int arrays
        In OpenMesh's order (:func:`voroskel.mesh.topology.edge_topology`); the masks refer
        to these rows.
    noise : NoiseEstimate
        ``sigma`` and ``h`` (and ``h_c``, the noise-corrected edge length, if given;
        otherwise it is derived from ``h`` and ``sigma``), as
        :func:`voroskel.robust.noise.estimate_noise` returns.

    Returns
    -------
    Crests
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    edges = np.asarray(edges, dtype=np.int64)
    edge_faces = np.asarray(edge_faces, dtype=np.int64)
    n, m = len(V), len(edges)
    sigma = float(noise.sigma)
    h = _corrected_h(V, edges, noise)
    empty = np.zeros(m, dtype=bool)
    if n == 0 or m == 0 or not h > 0:
        z = np.zeros(n)
        return Crests(empty, empty.copy(), z, z.copy(), z.copy(), 0.0, float(h), sigma)
    rho = fit_radius(sigma, h)
    fitter = _Fitter(V, vertex_normals(V, F), rho, KFIELD_RATIO * rho,
                     float(np.hypot(sigma, ROBUST_FLOOR * h)))
    fld = fitter.run()
    sigma_k = C_K * max(sigma, SIGMA_FLOOR * h) * h / rho**3
    strength = (fld.k1 - fld.k2) / sigma_k
    mesh = _Mesh(V, F, edges, edge_faces, fitter.tree)
    masks = [_select(mesh, fld, strength, kind, h, rho) for kind in ("ridge", "ravine")]
    return Crests(ridge=masks[0], ravine=masks[1], strength=strength, k1=fld.k1, k2=fld.k2,
                  rho=rho, h=h, sigma=sigma)


def _corrected_h(V: np.ndarray, edges: np.ndarray, noise: Any) -> float:
    """The noise's ``h_c`` if it has one, else ``mean sqrt(max(L² - 6 sigma², L²/9))``."""
    h_c = getattr(noise, "h_c", None)
    if h_c is not None:
        return float(h_c)
    L2 = np.sum((V[edges[:, 1]] - V[edges[:, 0]]) ** 2, axis=1)
    s2 = float(noise.sigma) ** 2
    return float(np.mean(np.sqrt(np.maximum(L2 - 6.0 * s2, L2 / 9.0)))) if len(L2) else 0.0


# --------------------------------------------------------------------------- fields


@dataclass(frozen=True)
class _Field:
    """Per-vertex curvature and crest derivatives."""

    k1: np.ndarray
    k2: np.ndarray
    d1: np.ndarray  # (n, 3) unit, tangent
    d2: np.ndarray
    e1: np.ndarray  # dk1/ds along d1
    e2: np.ndarray  # dk2/ds along d2
    k1ss: np.ndarray  # d²k1/ds² along d1
    k2ss: np.ndarray


def _ball(tree: cKDTree, n: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """CSR rows (``indptr``, ``indices``) of every vertex's ball, itself included."""
    p = tree.query_pairs(radius, output_type="ndarray").astype(np.int32)
    if kernels.AVAILABLE:
        return kernels.ball_rows(p, n)
    own = np.arange(n, dtype=np.int32)
    a = sp.coo_matrix((np.ones(2 * len(p) + n, dtype=np.int8),
                       (np.concatenate([p[:, 0], p[:, 1], own]),
                        np.concatenate([p[:, 1], p[:, 0], own]))), shape=(n, n))
    # no pair repeats, so the bucket pass of coo -> csr is all that is needed: skip the
    # canonical sort of every row (ten times the cost, and unordered rows serve as well)
    a.has_canonical_format = True
    a = a.tocsr()
    return a.indptr.astype(np.intp), a.indices


def _es(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column sums of ``a * b`` over the pairs (axis 0), without the temporary."""
    return np.einsum("kc,kc->c", a, b)


class _Design:
    """Monomials of one frame, ``phi = [1, u, v, u²/2, uv, v²/2]``, and their moments."""

    __slots__ = ("u", "uu", "uv", "v", "vv")

    def __init__(self, u: np.ndarray, v: np.ndarray) -> None:
        self.u, self.v = u, v
        self.uu, self.uv, self.vv = u * u, u * v, v * v

    def normal_matrix(self, w: np.ndarray) -> np.ndarray:
        """(6, 6, c) float64 ``sum w phi phiᵀ`` per centre, from the 15 moments."""
        u, v, uu, uv, vv = self.u, self.v, self.uu, self.uv, self.vv
        wuu, wvv = w * uu, w * vv
        s = np.stack([w.sum(axis=0), _es(w, u), _es(w, v), wuu.sum(axis=0), _es(w, uv),
                      wvv.sum(axis=0), _es(wuu, u), _es(wuu, v), _es(wvv, u), _es(wvv, v),
                      _es(wuu, uu), _es(wuu, uv), _es(wuu, vv), _es(wvv, uv), _es(wvv, vv)])
        return s.astype(np.float64)[_MOMENT] * _FACTOR

    def rhs(self, w: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(6, c) float64 ``sum w y phi`` per centre."""
        wy = w * y
        out = np.stack([wy.sum(axis=0), _es(wy, self.u), _es(wy, self.v), _es(wy, self.uu),
                        _es(wy, self.uv), _es(wy, self.vv)]).astype(np.float64)
        out[3] *= 0.5
        out[5] *= 0.5
        return out

    def value(self, c: np.ndarray) -> np.ndarray:
        """``phi · c`` at every pair (``c``: (6, c) coefficients)."""
        c = c.astype(np.float32)
        out = c[0] + c[1] * self.u
        out += c[2] * self.v
        out += (0.5 * c[3]) * self.uu
        out += c[4] * self.uv
        out += (0.5 * c[5]) * self.vv
        return out


def _moment_tables() -> tuple[np.ndarray, np.ndarray]:
    """Which of the 15 moments ``sum w u^a v^b`` (in :meth:`_Design.normal_matrix`'s
    order) each entry of ``phi phiᵀ`` is, and its factor."""
    order = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3),
             (4, 0), (3, 1), (2, 2), (1, 3), (0, 4)]
    exp = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))  # of phi
    fac = (1.0, 1.0, 1.0, 0.5, 1.0, 0.5)
    idx = np.array([[order.index((exp[a][0] + exp[b][0], exp[a][1] + exp[b][1]))
                     for b in range(6)] for a in range(6)])
    return idx, (np.outer(fac, fac))[:, :, None]


_MOMENT, _FACTOR = _moment_tables()


def _solve6(M: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Solve the symmetric positive 6 × 6 systems ``M x = b`` of every centre at once.

    ``M`` (6, 6, c), ``B`` (6, r, c); returns (6, r, c). A Cholesky factorization
    written out entry by entry over the (c,) arrays (about 150 vector operations for a
    chunk, where ``np.linalg.solve`` makes one LAPACK call per centre).
    """
    reg = RIDGE * np.einsum("aac->c", M) + 1e-300
    L = [[M[0, 0]] * 6 for _ in range(6)]
    inv = [reg] * 6
    for a in range(6):
        for b in range(a + 1):
            s = M[a, b] + reg if a == b else M[a, b]
            for k in range(b):
                s = s - L[a][k] * L[b][k]
            if a == b:
                L[a][a] = np.sqrt(np.maximum(s, reg))
                inv[a] = 1.0 / L[a][a]
            else:
                L[a][b] = s * inv[b]
    y = [B[0]] * 6
    for a in range(6):
        s = B[a]
        for k in range(a):
            s = s - L[a][k] * y[k]
        y[a] = s * inv[a]
    x = [B[0]] * 6
    for a in range(5, -1, -1):
        s = y[a]
        for k in range(a + 1, 6):
            s = s - L[k][a] * x[k]
        x[a] = s * inv[a]
    return np.stack(x)


def _smallest_eigenvector(C: np.ndarray) -> np.ndarray:
    """(3, c) unit eigenvectors of the smallest eigenvalues of symmetric 3 × 3 matrices
    ``C`` (3, 3, c), in closed form (the trigonometric solution of the cubic)."""
    q = np.einsum("aac->c", C) / 3.0
    B = C - q * np.eye(3)[:, :, None]
    p = np.sqrt(np.maximum(np.einsum("abc,abc->c", B, B) / 6.0, 1e-300))
    det = (B[0, 0] * (B[1, 1] * B[2, 2] - B[1, 2] * B[2, 1])
           - B[0, 1] * (B[1, 0] * B[2, 2] - B[1, 2] * B[2, 0])
           + B[0, 2] * (B[1, 0] * B[2, 1] - B[1, 1] * B[2, 0]))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        r = np.nan_to_num(np.clip(det / (2.0 * (p * p * p)), -1.0, 1.0))
    lam = q + 2.0 * p * _chebyshev_root(r)
    # the eigenvector is orthogonal to the rows of C - lam I: their longest cross product
    A = C - lam * np.eye(3)[:, :, None]
    cand = np.stack([np.cross(A[0], A[1], axis=0), np.cross(A[0], A[2], axis=0),
                     np.cross(A[1], A[2], axis=0)])  # (3 candidates, 3, c)
    size = np.einsum("kac,kac->kc", cand, cand)
    best = np.argmax(size, axis=0)
    cols = np.arange(C.shape[2])
    v = cand[best, :, cols].T
    return v / np.sqrt(np.maximum(size[best, cols], 1e-300))


def _chebyshev_root(r: np.ndarray) -> np.ndarray:
    """The smallest root of ``4x³ - 3x = r`` (``cos(arccos(r)/3 + 2π/3)``, in [-1, -1/2]).

    By :data:`NEWTON_STEPS` Newton steps from -1 rather than by ``arccos`` and ``cos``:
    numpy's SIMD ``arccos`` rounds differently from the C library's, and with only
    arithmetic and ``sqrt`` the compiled fitter (:mod:`voroskel._native.kernels`) repeats this
    bit for bit. The cubic is increasing and concave there, so the steps rise
    monotonically to the root.
    """
    x = np.full_like(r, -1.0)
    for _ in range(NEWTON_STEPS):
        x2 = x * x
        f = (4.0 * x2 - 3.0) * x - r
        fp = 12.0 * x2 - 3.0
        with np.errstate(divide="ignore", invalid="ignore"):
            x = x - np.where(fp > 0.0, f / fp, 0.0)
    return x


def _half_angle(q: np.ndarray, off: np.ndarray, rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``cos θ``, ``sin θ`` of ``θ = atan2(off, q) / 2`` with ``rad = hypot(q, off)``.

    From the double angle with square roots only (the larger of the two from its square,
    the other from ``sin 2θ``), for the reason of :func:`_chebyshev_root`; ``θ = 0``
    where ``rad`` is 0.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        cos2 = np.where(rad > 0.0, q / rad, 1.0)
        sin2 = np.where(rad > 0.0, off / rad, 0.0)
        hc = np.sqrt(np.maximum(0.5 * (1.0 + cos2), 0.0))
        hs = np.copysign(np.sqrt(np.maximum(0.5 * (1.0 - cos2), 0.0)), sin2)
        wide = cos2 >= 0.0
        cs = np.where(wide, hc, sin2 / (2.0 * hs))
        sn = np.where(wide, sin2 / (2.0 * hc), hs)
    return cs, sn


def _tukey(r: np.ndarray, cut: np.ndarray | float) -> np.ndarray:
    """Tukey's biweight ``(1 - (r/cut)²)²`` on ``|r| < cut``, else 0."""
    q = r * (1.0 / cut)
    with np.errstate(over="ignore"):  # a far outlier squares to inf: weight 0, as meant
        q *= q
    np.subtract(1.0, q, out=q)
    np.maximum(q, 0.0, out=q)
    q *= q
    return q


class _Fitter:
    """The per-chunk fits of steps 2-3 (see the module doc); chunks write disjoint rows."""

    def __init__(self, V: np.ndarray, N: np.ndarray, rho: float, rho_d: float,
                 robust: float) -> None:
        n = self.n = len(V)
        self.rho = rho
        self.tree = cKDTree(V)
        self.indptr, self.indices = _ball(self.tree, n, rho)
        self.count = np.diff(self.indptr)
        # float32 coordinates relative to the centroid, in units of rho: pair differences
        # need ~1e-5 h, float32 keeps ~1e-7 of the mesh's extent
        self.P = np.ascontiguousarray(((V - V.mean(axis=0)) / rho).T.astype(np.float32))
        self.N = np.ascontiguousarray(N.T.astype(np.float32))
        self.cut = np.float32(TUKEY * robust / rho)
        self.wd_scale = np.float32((rho / rho_d) ** 2)
        self.k1, self.k2 = np.zeros(n), np.zeros(n)
        self.d1, self.d2 = np.zeros((n, 3)), np.zeros((n, 3))
        self.foot = np.zeros((3, n), dtype=np.float32)
        self.e1, self.e2 = np.zeros(n), np.zeros(n)
        self.k1ss, self.k2ss = np.zeros(n), np.zeros(n)
        self.pairs: dict[int, tuple[np.ndarray, ...]] = {}
        self.k32 = np.zeros((2, n), dtype=np.float32)

    def chunks(self) -> list[np.ndarray]:
        """Centres in chunks of similar neighbour counts (little padding)."""
        order = np.argsort(self.count, kind="stable")
        out = [order[a:a + CHUNK] for a in range(0, self.n, CHUNK)]
        if len(out) > 1 and len(out[-1]) == 1:  # no chunk of one centre: see _columns
            out[-2:] = [np.concatenate(out[-2:])]
        return out

    def neighbours(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, c) neighbour indices (padded with the last one) and the valid mask."""
        cnt = self.count[rows]
        kk = np.arange(int(cnt.max()))[:, None]
        pos = self.indptr[rows] + np.minimum(kk, cnt - 1)
        return self.indices[pos].astype(np.intp), kk < cnt

    def quadric(self, key: int, rows: np.ndarray) -> None:
        """Robust quadric fits at the centres ``rows``; keeps their pairs for the k-field."""
        j, valid = self.neighbours(rows)
        D = np.take(self.P, j, axis=1)  # (3, K, c) offsets, units of rho
        D -= self.P[:, rows][:, None, :]
        d2 = np.einsum("akc,akc->kc", D, D)
        w0 = np.maximum(1.0 - d2, 0.0)
        w0 *= w0
        w0 *= valid
        # the same sheet only: neighbours whose normal agrees with the ball's PCA normal,
        # oriented like the centre's own normal or, if most of the weight disagrees with
        # that (a flipped noisy normal), like the majority
        ref = self.N[:, rows]
        nrm = _pca(w0, D, ref)
        agree = np.einsum("akc,ac->kc", np.take(self.N, j, axis=1), nrm) > 0
        flip = 2.0 * np.einsum("kc,kc->c", w0, agree.astype(np.float32)) < w0.sum(axis=0)
        nrm[:, flip] *= -1.0
        agree[:, flip] = ~agree[:, flip]
        ref[:, flip] *= -1.0
        other = ~agree & (w0 > 0)
        w0[other] = 0.0
        redo = _columns(np.flatnonzero(other.any(axis=0)))  # elsewhere the PCA would not change
        if len(redo):
            nrm[:, redo] = _pca(np.ascontiguousarray(w0[:, redo]),
                                np.ascontiguousarray(D[:, :, redo]), ref[:, redo])
        # a plain fit in the PCA frame, then Tukey rounds in the fitted normal's frame
        frame = _frame(nrm)
        U = np.einsum("bac,akc->bkc", frame, D)  # u, v, z
        design = _Design(U[0], U[1])
        c = _solve6(design.normal_matrix(w0), design.rhs(w0, U[2])[:, None])[:, 0]
        w = w0
        for it in range(QUADRIC_ROUNDS):
            w = w0 * _tukey(U[2] - design.value(c), self.cut)
            if it == 0:
                frame = _frame(_tilt(frame, c))
                U = np.einsum("bac,akc->bkc", frame, D)
                design = _Design(U[0], U[1])
            c = _solve6(design.normal_matrix(w), design.rhs(w, U[2])[:, None])[:, 0]
        self._curvature(rows, c, frame)
        # too few points for the six terms: no curvature (and so no crest) there
        few = rows[(w > 0).sum(axis=0) < MIN_POINTS]
        self.k1[few] = self.k2[few] = 0.0
        # the foot point on the fitted surface, where the crest field is sampled
        self.foot[:, rows] = self.P[:, rows] + c[0].astype(np.float32) * frame[2]
        # the crest field's pairs: those the fit kept, with its own wider kernel
        wd = np.maximum(1.0 - d2 * self.wd_scale, 0.0)
        wd *= wd
        wd *= w > 0
        self.pairs[key] = (j, wd)

    def _curvature(self, rows: np.ndarray, c: np.ndarray, frame: np.ndarray) -> None:
        """Principal curvatures and directions of the height quadric ``c`` (units of rho)."""
        rho = self.rho
        c1, c2 = c[1], c[2]
        a, b, d = c[3] / rho, c[4] / rho, c[5] / rho
        g = np.sqrt(1.0 + c1 * c1 + c2 * c2)
        E, Fm, G = 1.0 + c1 * c1, c1 * c2, 1.0 + c2 * c2
        # second fundamental form of the outward normal: convex positive
        L, Mm, N = -a / g, -b / g, -d / g
        det = E * G - Fm * Fm
        w11 = (G * L - Fm * Mm) / det
        w12 = (G * Mm - Fm * N) / det
        w21 = (E * Mm - Fm * L) / det
        w22 = (E * N - Fm * Mm) / det
        # eigen-decomposition of the symmetrized shape operator, in closed form
        p, q = 0.5 * (w11 + w22), 0.5 * (w11 - w22)
        off = 0.5 * (w12 + w21)
        rad = np.sqrt(q * q + off * off)
        cs, sn = _half_angle(q, off, rad)  # d1 at angle atan2(off, q) / 2 from t1
        self.k1[rows], self.k2[rows] = p + rad, p - rad
        # d1, d2 in the tangent plane of the fitted normal
        t1, t2 = frame[0].T.astype(np.float64), frame[1].T.astype(np.float64)
        f = _tilt(frame, c).T.astype(np.float64)
        d1 = cs[:, None] * t1 + sn[:, None] * t2
        # sums written out: einsum's order over a short contiguous axis follows the SIMD
        d1 -= (d1[:, 0] * f[:, 0] + d1[:, 1] * f[:, 1] + d1[:, 2] * f[:, 2])[:, None] * f
        d1 /= np.sqrt(d1[:, 0] * d1[:, 0] + d1[:, 1] * d1[:, 1] + d1[:, 2] * d1[:, 2])[:, None]
        self.d1[rows] = d1
        self.d2[rows] = np.cross(f, d1)

    def kfield(self, key: int, rows: np.ndarray) -> None:
        """Robust quadratic fits of the k1 and k2 fields at the centres ``rows``, over the
        foot points in the (d1, d2) frame."""
        j, wd = self.pairs.pop(key)
        X = np.take(self.foot, j, axis=1)
        X -= self.foot[:, rows][:, None, :]
        R = np.stack([self.d1[rows].T, self.d2[rows].T]).astype(np.float32)
        U = np.einsum("bac,akc->bkc", R, X)
        design = _Design(U[0], U[1])
        K = np.take(self.k32, j, axis=1)
        M = design.normal_matrix(wd)
        coef = _solve6(M, np.stack([design.rhs(wd, K[0]), design.rhs(wd, K[1])], axis=1))
        wsum = np.maximum(M[0, 0], 1e-30).astype(np.float32)
        for col in range(2):  # k1, k2: each with its own robust weights
            y, c = K[col], coef[:, col]
            for _ in range(KFIELD_ROUNDS):
                r = y - design.value(c)
                rms = np.sqrt(_es(wd, r * r) / wsum)
                w = wd * _tukey(r, np.float32(KFIELD_TUKEY) * rms + np.float32(1e-30))
                c = _solve6(design.normal_matrix(w), design.rhs(w, y)[:, None])[:, 0]
            coef[:, col] = c
        rho = self.rho
        # d/du along d1 of k1, d/dv along d2 of k2 (u, v in units of rho)
        self.e1[rows], self.k1ss[rows] = coef[1, 0] / rho, coef[3, 0] / rho**2
        self.e2[rows], self.k2ss[rows] = coef[2, 1] / rho, coef[5, 1] / rho**2

    def run(self) -> _Field:
        """Both passes over all chunks, in :data:`THREADS` threads."""
        if kernels.AVAILABLE and QUADRIC_ROUNDS == 1 and KFIELD_ROUNDS == 1:
            return self.run_compiled()
        chunks = self.chunks()
        keys = range(len(chunks))
        with ThreadPoolExecutor(THREADS) as pool:
            list(pool.map(self.quadric, keys, chunks))
            self.k32[0], self.k32[1] = self.k1, self.k2
            list(pool.map(self.kfield, keys, chunks))
        return _Field(self.k1, self.k2, self.d1, self.d2, self.e1, self.e2, self.k1ss,
                      self.k2ss)


    def run_compiled(self) -> _Field:
        """:meth:`run` by :func:`voroskel._native.kernels.crest_fit` (the same bits), the centres
        in :data:`THREADS` runs of about equal pair counts."""
        fit = {"P": self.P, "N": self.N, "indptr": self.indptr.astype(np.int64, copy=False),
               "indices": self.indices.astype(np.int32, copy=False),
               "keep": np.zeros(len(self.indices), dtype=np.uint8), "k1": self.k1,
               "k2": self.k2, "d1": self.d1, "d2": self.d2, "foot": self.foot,
               "k32": self.k32, "e1": self.e1, "e2": self.e2, "k1ss": self.k1ss,
               "k2ss": self.k2ss, "cut": self.cut, "wd_scale": self.wd_scale,
               "rho": self.rho, "rho2": self.rho**2}
        # centres of similar ball sizes side by side (the kernel fits eight at once)
        order = np.argsort(self.count, kind="stable")
        work = np.cumsum(self.count[order])
        runs = np.split(order, np.searchsorted(work, np.arange(1, THREADS) * (work[-1] / THREADS)))
        with ThreadPoolExecutor(THREADS) as pool:
            list(pool.map(lambda rows: kernels.crest_fit(0, fit, rows), runs))
            self.k32[0], self.k32[1] = self.k1, self.k2
            list(pool.map(lambda rows: kernels.crest_fit(1, fit, rows), runs))
        return _Field(self.k1, self.k2, self.d1, self.d2, self.e1, self.e2, self.k1ss,
                      self.k2ss)


def _columns(idx: np.ndarray) -> np.ndarray:
    """``idx``, its one entry twice if it has one.

    numpy sums a ``(K, c)`` array over ``K`` row by row, the order the compiled fitter
    repeats, only while ``c > 1`` and ``c`` is the contiguous axis: one column makes
    the sum over ``K`` contiguous, and numpy then sums it pairwise. So the fits take
    contiguous operands of at least two columns.
    """
    return np.repeat(idx, 2) if len(idx) == 1 else idx


def _pca(w: np.ndarray, D: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """(3, c) float32 weighted PCA normals of the offsets ``D`` (3, K, c), oriented like
    ``ref`` (3, c)."""
    W = np.maximum(w.sum(axis=0, dtype=np.float64), 1e-30)
    wD = D * w
    mu = wD.sum(axis=1, dtype=np.float64) / W
    S = np.einsum("akc,bkc->abc", wD, D).astype(np.float64) / W
    v = _smallest_eigenvector(S - mu[:, None] * mu[None, :])
    v *= np.where(np.einsum("ac,ac->c", v, ref) < 0, -1.0, 1.0)
    # a ball of one point (or of a line) has no plane: the vertex normal stands in, and
    # z for a vertex without one (unreferenced)
    flat = ~(np.einsum("ac,ac->c", v, v) > 0.5)
    v[:, flat] = ref[:, flat]
    none = ~(np.einsum("ac,ac->c", v, v) > 0.5)
    v[:, none] = [[0.0], [0.0], [1.0]]
    return v.astype(np.float32)


def _frame(nrm: np.ndarray) -> np.ndarray:
    """(3, 3, c) float32 frames, rows ``t1``, ``t2 = n × t1``, ``n``, of unit normals
    (3, c)."""
    nx, ny, nz = nrm
    use_x = np.abs(nx) < 0.9  # the helper axis least parallel to n: t1 = n × helper
    t1 = np.stack([np.where(use_x, 0.0, -nz), np.where(use_x, nz, 0.0),
                   np.where(use_x, -ny, nx)]).astype(np.float32)
    t1 /= np.sqrt(np.einsum("ac,ac->c", t1, t1))
    return np.stack([t1, np.cross(nrm, t1, axis=0), nrm])


def _tilt(frame: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(3, c) float32 unit normal of the quadric ``c`` at the centre, in space."""
    g1, g2 = c[1].astype(np.float32), c[2].astype(np.float32)
    m = frame[2] - g1 * frame[0] - g2 * frame[1]
    return m / np.sqrt(np.einsum("ac,ac->c", m, m))


# ---------------------------------------------------------------------- selection


class _Mesh:
    """What the selection needs of the mesh: edges, their faces and vectors, a lookup of
    the edge between two vertices, the triangles' edges, a KD-tree of the vertices."""

    def __init__(self, V: np.ndarray, F: np.ndarray, edges: np.ndarray,
                 edge_faces: np.ndarray, tree: cKDTree) -> None:
        self.V, self.edges, self.edge_faces, self.tree = V, edges, edge_faces, tree
        self.n, self.m = len(V), len(edges)
        self.i, self.j = edges[:, 0], edges[:, 1]
        key = np.minimum(self.i, self.j) * self.n + np.maximum(self.i, self.j)
        self.order = np.argsort(key)
        self.key = key[self.order]
        rows = kernels.face_edge_rows(edge_faces, len(F)) if kernels.AVAILABLE else None
        if rows is None:
            face = edge_faces.ravel()
            edge = np.repeat(np.arange(self.m), 2)
            ok = face >= 0
            rows = edge[ok][np.argsort(face[ok], kind="stable")].reshape(len(F), 3)
        self.face_edges = rows  # the edges of every face, ascending

    def lookup(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Row of the edge joining ``a[k]`` and ``b[k]`` (-1 if none or the same vertex)."""
        q = np.minimum(a, b) * self.n + np.maximum(a, b)
        pos = np.minimum(np.searchsorted(self.key, q), len(self.key) - 1)
        return np.where((self.key[pos] == q) & (a != b), self.order[pos], -1)

    def cross_direction(self, sub: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For the edges ``sub``: the sign that aligns ``d_j`` with ``d_i``, and the
        projection of the edge on their unit mean."""
        i, j = self.i[sub], self.j[sub]
        di, dj = d[i], d[j]
        flip = np.where(np.einsum("ij,ij->i", di, dj) < 0, -1.0, 1.0)
        dbar = di + flip[:, None] * dj
        s = np.einsum("ij,ij->i", dbar, self.V[j] - self.V[i])
        return flip, s / np.maximum(row_norms(dbar), 1e-300)


def _crest_edges(mesh: _Mesh, k: np.ndarray, k_other: np.ndarray, e: np.ndarray,
                 kss: np.ndarray, d: np.ndarray, ridge: bool) -> np.ndarray:
    """Rows of the snapped crest segments of one kind (step 4 of the module doc)."""
    peak = (k > np.abs(k_other)) & (kss < 0) if ridge else (k < -np.abs(k_other)) & (kss > 0)
    cand = np.flatnonzero(peak[mesh.i] & peak[mesh.j])
    flip, s = mesh.cross_direction(cand, d)
    i, j = mesh.i[cand], mesh.j[cand]
    with np.errstate(divide="ignore", invalid="ignore"):
        o = -e / kss
        t = 0.5 * (o[i] + s + flip * o[j]) / s
        ok = (t >= -T_TOL) & (t < 1 + T_TOL) & np.isfinite(t)
    crossed = np.zeros(mesh.m, dtype=bool)
    crossed[cand[ok]] = True
    snap = np.zeros(mesh.m, dtype=np.int64)
    snap[cand[ok]] = np.where(t[ok] < 0.5, i[ok], j[ok])
    touched = np.zeros(len(mesh.face_edges) + 1, dtype=bool)  # the last slot: no face
    touched[mesh.edge_faces[cand[ok]]] = True
    fe = mesh.face_edges[np.flatnonzero(touched[:-1])]  # each once, ascending
    c = crossed[fe]
    fe, c = fe[c.sum(axis=1) >= 2], c[c.sum(axis=1) >= 2]
    seg = [mesh.lookup(snap[fe[c[:, a] & c[:, b], a]], snap[fe[c[:, a] & c[:, b], b]])
           for a, b in ((0, 1), (1, 2), (2, 0))]
    seg = np.concatenate(seg)
    found = np.zeros(mesh.m + 1, dtype=bool)  # the last slot: no edge (-1)
    found[seg] = True
    return np.flatnonzero(found[:-1])  # each once, ascending


def _thin(mask: np.ndarray, mesh: _Mesh, d: np.ndarray) -> np.ndarray:
    """Triangles and ladder rungs out, by how much each edge runs across the crest."""
    n = mesh.n
    sel = np.flatnonzero(mask)
    across = np.zeros(mesh.m)
    i, j = mesh.i[sel], mesh.j[sel]
    across[sel] = np.abs(mesh.cross_direction(sel, d)[1]) / np.maximum(
        row_norms(mesh.V[j] - mesh.V[i]), 1e-300)
    out = curves.break_triangles(mask, mesh.edges, mesh.edge_faces, across)
    for _ in range(THIN_ROUNDS):
        sel = np.flatnonzero(out)
        i, j = mesh.i[sel], mesh.j[sel]
        deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
        di, dj = deg[i], deg[j]
        cand = ((di > 2) | (dj > 2)) & (np.minimum(di, dj) >= 2)
        if not cand.any():
            break
        # at every junction, its incident candidate running most across the crest
        ce, di, dj, i, j = sel[cand], di[cand], dj[cand], i[cand], j[cand]
        key = across[ce]
        best = np.full(n, -1.0)
        np.maximum.at(best, i, np.where(di > 2, key, -1.0))
        np.maximum.at(best, j, np.where(dj > 2, key, -1.0))
        drop = ce[(((di > 2) & (key == best[i])) | ((dj > 2) & (key == best[j])))
                  & (key > ACROSS_COS)]
        if len(drop) == 0:
            break
        out[drop] = False
    return out


def _close_gaps(mask: np.ndarray, mesh: _Mesh, along: np.ndarray, gap: float) -> np.ndarray:
    """Join chain ends at most ``gap`` apart whose crest directions point at each other,
    by the mesh edges under the straight segment (all of it on edges, else not)."""
    V = mesh.V
    e = mesh.edges[mask]
    deg = np.bincount(e.ravel(), minlength=mesh.n)
    ends = np.flatnonzero(deg == 1)
    if len(ends) < 2:
        return mask
    nb = np.full(mesh.n, -1)
    nb[e[:, 0]], nb[e[:, 1]] = e[:, 1], e[:, 0]
    out_dir = V[ends] - V[nb[ends]]
    tan = along[ends] * np.where(np.einsum("ij,ij->i", along[ends], out_dir) < 0,
                                 -1.0, 1.0)[:, None]
    pr = cKDTree(V[ends]).query_pairs(gap, output_type="ndarray")
    if len(pr) == 0:
        return mask
    a, b = pr[:, 0], pr[:, 1]
    g = V[ends[b]] - V[ends[a]]
    dist = row_norms(g)
    g /= np.maximum(dist[:, None], 1e-300)
    ok = (np.einsum("ij,ij->i", tan[a], g) > GAP_COS) & (np.einsum("ij,ij->i", tan[b], -g)
                                                          > GAP_COS)
    a, b, dist = a[ok], b[ok], dist[ok]
    if len(a) == 0:
        return mask
    # every end joined at most once, closest pairs first: a pair is taken when it is
    # the first of both its ends
    o = np.argsort(dist, kind="stable")
    a, b = a[o], b[o]
    k = np.arange(len(a))
    first = np.full(len(ends), len(a))
    np.minimum.at(first, a, k)
    np.minimum.at(first, b, k)
    sel = (first[a] == k) & (first[b] == k)
    a, b = ends[a[sel]], ends[b[sel]]
    if len(a) == 0:
        return mask
    t = (np.arange(GAP_SAMPLES + 1) / GAP_SAMPLES)[None, :, None]
    pts = V[a][:, None] + t * (V[b] - V[a])[:, None]
    _, idx = mesh.tree.query(pts.reshape(-1, 3))
    idx = idx.reshape(len(a), GAP_SAMPLES + 1)
    s0, s1 = idx[:, :-1].ravel(), idx[:, 1:].ravel()
    row = mesh.lookup(s0, s1)
    good = ((row >= 0) | (s0 == s1)).reshape(len(a), GAP_SAMPLES).all(axis=1)
    row = row.reshape(len(a), GAP_SAMPLES)[good]
    out = mask.copy()
    out[row[row >= 0]] = True
    return out


def _select(mesh: _Mesh, fld: _Field, strength: np.ndarray, kind: str, h: float,
            rho: float) -> np.ndarray:
    """The clean crest curves of one kind (steps 4-6 of the module doc)."""
    ridge = kind == "ridge"
    if ridge:
        k, ko, e, kss, d, along = fld.k1, fld.k2, fld.e1, fld.k1ss, fld.d1, fld.d2
    else:
        k, ko, e, kss, d, along = fld.k2, fld.k1, fld.e2, fld.k2ss, fld.d2, fld.d1
    mask = np.zeros(mesh.m, dtype=bool)
    seg = _crest_edges(mesh, k, ko, e, kss, d, ridge)
    seg = seg[np.minimum(strength[mesh.i[seg]], strength[mesh.j[seg]]) >= Z_WEAK]
    if len(seg) == 0:
        return mask
    mask[seg] = True
    mask = _thin(mask, mesh, d)
    mask = curves.prune_spurs(mask, mesh.V, mesh.edges, SPUR * h)
    mask = _close_gaps(mask, mesh, along, max(GAP_H * h, GAP_RHO * rho))
    return _keep_lines(mask, mesh.V, mesh.edges, strength, rho)


def _keep_lines(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, strength: np.ndarray,
                rho: float) -> np.ndarray:
    """Lines with an edge of strength ``Z_STRONG`` at least ``MIN_LENGTH rho`` long."""
    n = len(V)
    se = np.flatnonzero(mask)
    out = np.zeros(len(edges), dtype=bool)
    if len(se) == 0:
        return out
    a, b = edges[se, 0], edges[se, 1]
    g = sp.coo_matrix((np.ones(len(se), dtype=np.int8), (a, b)), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    line = lab[a]
    nl = int(lab.max()) + 1
    length = np.bincount(line, row_norms(V[a] - V[b]), nl)
    z = np.minimum(strength[a], strength[b])
    strong = np.bincount(line, z >= Z_STRONG, nl) > 0
    out[se[strong[line] & (length[line] >= MIN_LENGTH * rho)]] = True
    return out

