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
  of the given ``edges``, in OpenMesh's order: :mod:`voroskel.topology`).
* **Strength** (per vertex, dimensionless): the anisotropy ``(k1 - k2) / sigma_k``,
  ``sigma_k = C_K max(sigma, SIGMA_FLOOR h) h / rho³`` the curvature noise of one fit.
  It says how well a crest direction is defined there; 0 on an umbilic.
* **Lengths** are in ``h``, the noise-corrected mean edge length, and ``sigma`` is the
  noise level per coordinate, both from :func:`voroskel.noise.estimate_noise`; every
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
   the crest goes (:func:`voroskel.curves.break_triangles`); at junctions, the incident
   edges running across it by more than ``ACROSS_COS`` go, for ``THIN_ROUNDS`` rounds,
   when their other end keeps two edges (ladder rungs); spurs up to ``SPUR h``
   (:func:`voroskel.curves.prune_spurs`); chain ends at most ``max(GAP_H h, GAP_RHO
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
Cholesky vectorized over the chunk, chunks spread over two threads.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from voroskel import curves
from voroskel.orientation import vertex_normals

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
#: Relative Tikhonov term of the 6 × 6 systems (centres with too few neighbours).
RIDGE = 1e-7
_KF_ROUNDS = 1
_Q_EXTRA = 0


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
        In OpenMesh's order (:func:`voroskel.topology.edge_topology`); the masks refer
        to these rows.
    noise : NoiseEstimate
        ``sigma`` and ``h`` (and ``h_c``, the noise-corrected edge length, if given;
        otherwise it is derived from ``h`` and ``sigma``), as
        :func:`voroskel.noise.estimate_noise` returns.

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
    fld = _fields(V, vertex_normals(V, F), rho, KFIELD_RATIO * rho,
                  float(np.hypot(sigma, ROBUST_FLOOR * h)))
    sigma_k = C_K * max(sigma, SIGMA_FLOOR * h) * h / rho**3
    strength = (fld.k1 - fld.k2) / sigma_k
    face_edges = _face_edges(edge_faces, len(F))
    lookup = _EdgeLookup(edges, n)
    masks = []
    for kind in ("ridge", "ravine"):
        masks.append(_select(V, edges, edge_faces, face_edges, lookup, fld, strength,
                             kind, h, rho))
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
    p = tree.query_pairs(radius, output_type="ndarray")
    own = np.arange(n)
    a = sp.coo_matrix((np.ones(2 * len(p) + n, dtype=np.int8),
                       (np.concatenate([p[:, 0], p[:, 1], own]),
                        np.concatenate([p[:, 1], p[:, 0], own]))), shape=(n, n))
    # no pair repeats, so the bucket pass of coo -> csr is all that is needed: skip the
    # canonical sort of every row (ten times the cost, and unordered rows serve as well)
    a.has_canonical_format = True
    a = a.tocsr()
    return a.indptr.astype(np.intp), a.indices.astype(np.intp)


def _frame(nx: np.ndarray, ny: np.ndarray, nz: np.ndarray
           ) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Tangent directions ``t1``, ``t2`` (``t2 = n × t1``) of unit normals, as components."""
    use_x = np.abs(nx) < 0.9  # the helper axis least parallel to n
    # t1 = n × helper, helper = x or y
    ax = np.where(use_x, 0.0, -nz)
    ay = np.where(use_x, nz, 0.0)
    az = np.where(use_x, -ny, nx)
    s = 1.0 / np.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax * s, ay * s, az * s
    bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax
    return (ax, ay, az), (bx, by, bz)


def _es(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column sums of ``a * b`` over the pairs (axis 0), without the temporary."""
    return np.einsum("kc,kc->c", a, b)


class _Design:
    """Monomials of one frame, ``phi = [1, u, v, u²/2, uv, v²/2]``, and their moments."""

    __slots__ = ("u", "uu", "uv", "v", "vv")

    def __init__(self, u: np.ndarray, v: np.ndarray) -> None:
        self.u, self.v = u, v
        self.uu, self.uv, self.vv = u * u, u * v, v * v

    def normal_matrix(self, w: np.ndarray) -> list[list[np.ndarray]]:
        """``sum w phi phiᵀ`` per centre, as a 6 × 6 nested list of (c,) float64 arrays."""
        u, v, uu, uv, vv = self.u, self.v, self.uu, self.uv, self.vv
        wuu, wvv = w * uu, w * vv
        s = {(0, 0): w.sum(axis=0), (1, 0): _es(w, u), (0, 1): _es(w, v),
             (2, 0): wuu.sum(axis=0), (1, 1): _es(w, uv), (0, 2): wvv.sum(axis=0),
             (3, 0): _es(wuu, u), (2, 1): _es(wuu, v), (1, 2): _es(wvv, u),
             (0, 3): _es(wvv, v), (4, 0): _es(wuu, uu), (3, 1): _es(wuu, uv),
             (2, 2): _es(wuu, vv), (1, 3): _es(wvv, uv), (0, 4): _es(wvv, vv)}
        s = {k: x.astype(np.float64) for k, x in s.items()}
        M = [[s[(_EXP[a][0] + _EXP[b][0], _EXP[a][1] + _EXP[b][1])] * (_FAC[a] * _FAC[b])
              for b in range(6)] for a in range(6)]
        return M

    def rhs(self, w: np.ndarray, y: np.ndarray) -> list[np.ndarray]:
        """``sum w y phi`` per centre (6 float64 arrays)."""
        wy = w * y
        out = [wy.sum(axis=0), _es(wy, self.u), _es(wy, self.v), 0.5 * _es(wy, self.uu),
               _es(wy, self.uv), 0.5 * _es(wy, self.vv)]
        return [x.astype(np.float64) for x in out]

    def value(self, c: list[np.ndarray]) -> np.ndarray:
        """``phi · c`` at every pair (``c``: 6 float32 (c,) arrays)."""
        out = c[0] + c[1] * self.u
        out += c[2] * self.v
        out += (0.5 * c[3]) * self.uu
        out += c[4] * self.uv
        out += (0.5 * c[5]) * self.vv
        return out


_EXP = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))  # exponents of phi
_FAC = (1.0, 1.0, 1.0, 0.5, 1.0, 0.5)


def _solve6(M: list[list[np.ndarray]], rhs: list[list[np.ndarray]]) -> list[list[np.ndarray]]:
    """Solve the symmetric positive 6 × 6 systems ``M x = b`` of every centre at once.

    A Cholesky factorization written out over the (c,) arrays of the entries: about 100
    vector operations for the whole chunk instead of one LAPACK call per centre.
    """
    tr = sum(M[a][a] for a in range(6))
    reg = RIDGE * tr + 1e-300
    L: list[list[np.ndarray]] = [[np.zeros(0)] * 6 for _ in range(6)]
    inv = [np.zeros(0)] * 6
    for a in range(6):
        for b in range(a + 1):
            s = M[a][b] + (reg if a == b else 0.0)
            for k in range(b):
                s = s - L[a][k] * L[b][k]
            if a == b:
                d = np.sqrt(np.maximum(s, reg))
                L[a][a], inv[a] = d, 1.0 / d
            else:
                L[a][b] = s * inv[b]
    out = []
    for b in rhs:
        y = [np.zeros(0)] * 6
        for a in range(6):
            s = b[a]
            for k in range(a):
                s = s - L[a][k] * y[k]
            y[a] = s * inv[a]
        x = [np.zeros(0)] * 6
        for a in range(5, -1, -1):
            s = y[a]
            for k in range(a + 1, 6):
                s = s - L[k][a] * x[k]
            x[a] = s * inv[a]
        out.append(x)
    return out


def _tukey(r: np.ndarray, cut: np.ndarray | float) -> np.ndarray:
    """Tukey's biweight ``(1 - (r/cut)²)²`` on ``|r| < cut``, else 0."""
    q = r * (1.0 / cut)
    q *= q
    np.subtract(1.0, q, out=q)
    np.maximum(q, 0.0, out=q)
    q *= q
    return q


class _Fitter:
    """The per-chunk fits of :func:`_fields` (shared read-only state)."""

    def __init__(self, V: np.ndarray, N: np.ndarray, rho: float, rho_d: float,
                 robust: float) -> None:
        self.n = len(V)
        self.rho, self.rho_d = rho, rho_d
        self.tree = cKDTree(V)
        self.indptr, self.indices = _ball(self.tree, self.n, rho)
        self.count = np.diff(self.indptr)
        # float32 coordinates relative to the centroid, in units of rho: the pair
        # differences need ~1e-5 h, float32 gives ~1e-7 of the mesh's extent
        c = V.mean(axis=0)
        P = ((V - c) / rho).astype(np.float32)
        self.P = [np.ascontiguousarray(P[:, k]) for k in range(3)]
        self.N = [np.ascontiguousarray(N[:, k].astype(np.float32)) for k in range(3)]
        self.robust = np.float32(robust / rho)  # in units of rho
        self.wd_scale = np.float32((rho / rho_d) ** 2)
        n = self.n
        self.k1, self.k2 = np.zeros(n), np.zeros(n)
        self.d1, self.d2 = np.zeros((n, 3)), np.zeros((n, 3))
        self.cos, self.sin = np.zeros(n, np.float32), np.zeros(n, np.float32)
        self.e1, self.e2 = np.zeros(n), np.zeros(n)
        self.k1ss, self.k2ss = np.zeros(n), np.zeros(n)
        self.pairs: dict[int, tuple[np.ndarray, ...]] = {}

    def chunks(self) -> list[np.ndarray]:
        """Centres in chunks of similar neighbour counts (little padding)."""
        order = np.argsort(self.count, kind="stable")
        return [order[a:a + CHUNK] for a in range(0, self.n, CHUNK)]

    def neighbours(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, c) neighbour indices (padded with the centre) and the valid mask."""
        cnt = self.count[rows]
        kk = np.arange(int(cnt.max()))[:, None]
        valid = kk < cnt
        return self.indices[self.indptr[rows] + np.minimum(kk, cnt - 1)], valid

    def quadric(self, key: int, rows: np.ndarray) -> None:
        """Robust quadric fits at the centres ``rows``; keeps their pairs for the k-field."""
        j, valid = self.neighbours(rows)
        px, py, pz = self.P
        dx, dy, dz = px[j] - px[rows], py[j] - py[rows], pz[j] - pz[rows]
        d2 = dx * dx
        d2 += dy * dy
        d2 += dz * dz
        w0 = np.maximum(1.0 - d2, 0.0)
        w0 *= w0
        w0 *= valid
        # same sheet: neighbours whose normal agrees with the average of those that
        # agree with the centre's own (the other side of a thin part drops out)
        Nx, Ny, Nz = self.N
        nx, ny, nz = Nx[j], Ny[j], Nz[j]
        own = nx * Nx[rows] + ny * Ny[rows] + nz * Nz[rows] > 0
        wa = w0 * own
        ax, ay, az = _es(wa, nx), _es(wa, ny), _es(wa, nz)
        s = 1.0 / np.maximum(np.sqrt(ax * ax + ay * ay + az * az), 1e-30)
        ax, ay, az = ax * s, ay * s, az * s
        w0 *= (nx * ax + ny * ay + nz * az) > 0
        # pass 1: the averaged normal's frame, kernel weights
        (t1, t2) = _frame(ax, ay, az)
        design, z = self._project(dx, dy, dz, t1, t2, (ax, ay, az))
        c = _solve6(design.normal_matrix(w0), [design.rhs(w0, z)])[0]
        c32 = [x.astype(np.float32) for x in c]
        r = z - design.value(c32)
        # pass 2: the fitted normal's frame, Tukey weights of pass 1's residuals
        g1, g2 = c32[1], c32[2]
        mx = ax - g1 * t1[0] - g2 * t2[0]
        my = ay - g1 * t1[1] - g2 * t2[1]
        mz = az - g1 * t1[2] - g2 * t2[2]
        s = 1.0 / np.sqrt(mx * mx + my * my + mz * mz)
        mx, my, mz = mx * s, my * s, mz * s
        (t1, t2) = _frame(mx, my, mz)
        design, z = self._project(dx, dy, dz, t1, t2, (mx, my, mz))
        w = w0 * _tukey(r, self.robust * np.float32(TUKEY))
        c = _solve6(design.normal_matrix(w), [design.rhs(w, z)])[0]
        for _ in range(_Q_EXTRA):
            r = z - design.value([x.astype(np.float32) for x in c])
            w = w0 * _tukey(r, self.robust * np.float32(TUKEY))
            c = _solve6(design.normal_matrix(w), [design.rhs(w, z)])[0]
        self._curvature(rows, c, t1, t2, (mx, my, mz))
        # the crest field's pairs: those the fit kept, its own wider kernel
        wd = np.maximum(1.0 - d2 * self.wd_scale, 0.0)
        wd *= wd
        wd *= w > 0
        self.pairs[key] = (j, design.u, design.v, wd)

    def _project(self, dx: np.ndarray, dy: np.ndarray, dz: np.ndarray,
                 t1: tuple[np.ndarray, ...], t2: tuple[np.ndarray, ...],
                 nrm: tuple[np.ndarray, ...]) -> tuple[_Design, np.ndarray]:
        t1 = [x.astype(np.float32) for x in t1]
        t2 = [x.astype(np.float32) for x in t2]
        nrm = [x.astype(np.float32) for x in nrm]
        u = dx * t1[0] + dy * t1[1] + dz * t1[2]
        v = dx * t2[0] + dy * t2[1] + dz * t2[2]
        z = dx * nrm[0] + dy * nrm[1] + dz * nrm[2]
        return _Design(u, v), z

    def _curvature(self, rows: np.ndarray, c: list[np.ndarray], t1: tuple[np.ndarray, ...],
                   t2: tuple[np.ndarray, ...], nrm: tuple[np.ndarray, ...]) -> None:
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
        theta = 0.5 * np.arctan2(off, q)  # d1 at angle theta from t1
        cs, sn = np.cos(theta), np.sin(theta)
        self.k1[rows], self.k2[rows] = p + rad, p - rad
        self.cos[rows], self.sin[rows] = cs, sn
        # d1, d2 in the plane of the fitted normal (the normal of this quadric)
        fx = nrm[0] - c1 * t1[0] - c2 * t2[0]
        fy = nrm[1] - c1 * t1[1] - c2 * t2[1]
        fz = nrm[2] - c1 * t1[2] - c2 * t2[2]
        s = 1.0 / np.sqrt(fx * fx + fy * fy + fz * fz)
        f = np.stack([fx * s, fy * s, fz * s], axis=1)
        d1 = np.stack([cs * t1[k] + sn * t2[k] for k in range(3)], axis=1)
        d1 -= np.einsum("ij,ij->i", d1, f)[:, None] * f
        d1 /= np.linalg.norm(d1, axis=1, keepdims=True)
        self.d1[rows] = d1
        self.d2[rows] = np.cross(f, d1)

    def kfield(self, key: int, rows: np.ndarray) -> None:
        """Robust quadratic fits of the k1 and k2 fields at the centres ``rows``."""
        j, u, v, wd = self.pairs.pop(key)
        design = _Design(u, v)
        k1 = self._k32[0][j]
        k2 = self._k32[1][j]
        M = design.normal_matrix(wd)
        c1, c2 = _solve6(M, [design.rhs(wd, k1), design.rhs(wd, k2)])
        wsum = M[0][0].astype(np.float32)
        coef = []
        for y, c in ((k1, c1), (k2, c2)):
            for _ in range(_KF_ROUNDS):
                r = y - design.value([x.astype(np.float32) for x in c])
                rms = np.sqrt(_es(wd, r * r) / np.maximum(wsum, 1e-30))
                w = wd * _tukey(r, np.float32(KFIELD_TUKEY) * rms + np.float32(1e-30))
                c = _solve6(design.normal_matrix(w), [design.rhs(w, y)])[0]
            coef.append(c)
        cs, sn = self.cos[rows].astype(np.float64), self.sin[rows].astype(np.float64)
        rho = self.rho
        a = coef[0]  # k1 along d1 = (cos, sin)
        self.e1[rows] = (a[1] * cs + a[2] * sn) / rho
        self.k1ss[rows] = (a[3] * cs * cs + 2.0 * a[4] * cs * sn + a[5] * sn * sn) / rho**2
        b = coef[1]  # k2 along d2 = (-sin, cos)
        self.e2[rows] = (-b[1] * sn + b[2] * cs) / rho
        self.k2ss[rows] = (b[3] * sn * sn - 2.0 * b[4] * cs * sn + b[5] * cs * cs) / rho**2

    def run(self) -> _Field:
        chunks = self.chunks()
        keys = range(len(chunks))
        with ThreadPoolExecutor(THREADS) as pool:
            list(pool.map(self.quadric, keys, chunks))
            self._k32 = (self.k1.astype(np.float32), self.k2.astype(np.float32))
            list(pool.map(self.kfield, keys, chunks))
        return _Field(self.k1, self.k2, self.d1, self.d2, self.e1, self.e2, self.k1ss,
                      self.k2ss)


def _fields(V: np.ndarray, N: np.ndarray, rho: float, rho_d: float, robust: float) -> _Field:
    """Curvature and crest derivatives of every vertex (steps 2-3 of the module doc)."""
    return _Fitter(V, N, rho, rho_d, robust).run()


# ---------------------------------------------------------------------- selection


class _EdgeLookup:
    """Row of the edge joining two vertices (-1 if none or the same vertex)."""

    def __init__(self, edges: np.ndarray, n: int) -> None:
        self.n = n
        key = np.minimum(edges[:, 0], edges[:, 1]) * n + np.maximum(edges[:, 0], edges[:, 1])
        self.order = np.argsort(key)
        self.key = key[self.order]

    def __call__(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        q = np.minimum(a, b) * self.n + np.maximum(a, b)
        pos = np.minimum(np.searchsorted(self.key, q), len(self.key) - 1)
        return np.where((self.key[pos] == q) & (a != b), self.order[pos], -1)


def _face_edges(edge_faces: np.ndarray, n_faces: int) -> np.ndarray:
    """(f, 3) rows of the edges of every triangle (from the edge faces)."""
    face = edge_faces.ravel()
    edge = np.repeat(np.arange(len(edge_faces)), 2)
    ok = face >= 0
    o = np.argsort(face[ok], kind="stable")
    return edge[ok][o].reshape(n_faces, 3)


def _cross_direction(V: np.ndarray, edges: np.ndarray, d: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per edge: the sign that aligns ``d_j`` with ``d_i``, their unit mean, and the
    projection of the edge on it."""
    i, j = edges[:, 0], edges[:, 1]
    flip = np.where(np.einsum("ij,ij->i", d[i], d[j]) < 0, -1.0, 1.0)
    dbar = d[i] + flip[:, None] * d[j]
    dbar /= np.maximum(np.linalg.norm(dbar, axis=1, keepdims=True), 1e-300)
    s = np.einsum("ij,ij->i", dbar, V[j] - V[i])
    return flip, dbar, s


def _crest_edges(V: np.ndarray, edges: np.ndarray, face_edges: np.ndarray,
                 lookup: _EdgeLookup, k: np.ndarray, k_other: np.ndarray, e: np.ndarray,
                 kss: np.ndarray, d: np.ndarray, ridge: bool) -> np.ndarray:
    """Rows of the snapped crest segments of one kind (step 4 of the module doc)."""
    i, j = edges[:, 0], edges[:, 1]
    flip, _, s = _cross_direction(V, edges, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        o = -e / kss
        t = 0.5 * (o[i] + s + flip * o[j]) / s
    peak = (k > np.abs(k_other)) & (kss < 0) if ridge else (k < -np.abs(k_other)) & (kss > 0)
    with np.errstate(invalid="ignore"):
        crossed = peak[i] & peak[j] & (t >= -T_TOL) & (t < 1 + T_TOL) & np.isfinite(t)
    snap = np.where(np.where(crossed, t, 0.0) < 0.5, i, j)
    c = crossed[face_edges]
    two = np.flatnonzero(c.sum(axis=1) >= 2)
    seg = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        ok = two[c[two, a] & c[two, b]]
        seg.append(lookup(snap[face_edges[ok, a]], snap[face_edges[ok, b]]))
    seg = np.concatenate(seg)
    return np.unique(seg[seg >= 0])


def _thin(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray,
          d: np.ndarray) -> np.ndarray:
    """Triangles and ladder rungs out, by how much each edge runs across the crest."""
    n = len(V)
    i, j = edges[:, 0], edges[:, 1]
    s = _cross_direction(V, edges, d)[2]
    across = np.abs(s) / np.maximum(np.linalg.norm(V[j] - V[i], axis=1), 1e-300)
    out = curves.break_triangles(mask, edges, edge_faces, across)
    for _ in range(THIN_ROUNDS):
        deg = np.bincount(edges[out].ravel(), minlength=n)
        di, dj = deg[i], deg[j]
        ce = np.flatnonzero(out & ((di > 2) | (dj > 2)) & (np.minimum(di, dj) >= 2))
        if len(ce) == 0:
            break
        # at every junction, its incident candidate running most across the crest
        key = across[ce]
        best = np.full(n, -1.0)
        np.maximum.at(best, i[ce], np.where(di[ce] > 2, key, -1.0))
        np.maximum.at(best, j[ce], np.where(dj[ce] > 2, key, -1.0))
        drop = ce[((di[ce] > 2) & (key == best[i[ce]])) | ((dj[ce] > 2) & (key == best[j[ce]]))]
        drop = drop[across[drop] > ACROSS_COS]
        if len(drop) == 0:
            break
        out[drop] = False
    return out


def _close_gaps(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, lookup: _EdgeLookup,
                tree: cKDTree, along: np.ndarray, gap: float) -> np.ndarray:
    """Join chain ends at most ``gap`` apart whose crest directions point at each other,
    by the mesh edges under the straight segment (all of it on edges, else not)."""
    n = len(V)
    e = edges[mask]
    deg = np.bincount(e.ravel(), minlength=n)
    ends = np.flatnonzero(deg == 1)
    if len(ends) < 2:
        return mask
    nb = np.full(n, -1)
    nb[e[:, 0]], nb[e[:, 1]] = e[:, 1], e[:, 0]
    out_dir = V[ends] - V[nb[ends]]
    tan = along[ends] * np.where(np.einsum("ij,ij->i", along[ends], out_dir) < 0,
                                 -1.0, 1.0)[:, None]
    pr = cKDTree(V[ends]).query_pairs(gap, output_type="ndarray")
    if len(pr) == 0:
        return mask
    a, b = pr[:, 0], pr[:, 1]
    g = V[ends[b]] - V[ends[a]]
    dist = np.linalg.norm(g, axis=1)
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
    _, idx = tree.query(pts.reshape(-1, 3))
    idx = idx.reshape(len(a), GAP_SAMPLES + 1)
    s0, s1 = idx[:, :-1].ravel(), idx[:, 1:].ravel()
    row = lookup(s0, s1)
    good = ((row >= 0) | (s0 == s1)).reshape(len(a), GAP_SAMPLES).all(axis=1)
    row = row.reshape(len(a), GAP_SAMPLES)[good]
    out = mask.copy()
    out[row[row >= 0]] = True
    return out


def _select(V: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray, face_edges: np.ndarray,
            lookup: _EdgeLookup, fld: _Field, strength: np.ndarray, kind: str, h: float,
            rho: float) -> np.ndarray:
    """The clean crest curves of one kind (steps 4-6 of the module doc)."""
    m = len(edges)
    ridge = kind == "ridge"
    if ridge:
        k, ko, e, kss, d, along = fld.k1, fld.k2, fld.e1, fld.k1ss, fld.d1, fld.d2
    else:
        k, ko, e, kss, d, along = fld.k2, fld.k1, fld.e2, fld.k2ss, fld.d2, fld.d1
    mask = np.zeros(m, dtype=bool)
    seg = _crest_edges(V, edges, face_edges, lookup, k, ko, e, kss, d, ridge)
    seg = seg[np.minimum(strength[edges[seg, 0]], strength[edges[seg, 1]]) >= Z_WEAK]
    if len(seg) == 0:
        return mask
    mask[seg] = True
    mask = _thin(mask, V, edges, edge_faces, d)
    mask = curves.prune_spurs(mask, V, edges, SPUR * h)
    mask = _close_gaps(mask, V, edges, lookup, cKDTree(V), along, max(GAP_H * h, GAP_RHO * rho))
    return _keep_lines(mask, V, edges, strength, rho)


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
    length = np.bincount(line, np.linalg.norm(V[a] - V[b], axis=1), nl)
    z = np.minimum(strength[a], strength[b])
    strong = np.bincount(line, z >= Z_STRONG, nl) > 0
    out[se[strong[line] & (length[line] >= MIN_LENGTH * rho)]] = True
    return out

