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
  ``sigma_k = c_k max(sigma, sigma_floor h) h / rho³`` the curvature noise of one fit.
  It says how well a crest direction is defined there; 0 on an umbilic.
* **Lengths** are in ``h``, the noise-corrected mean edge length, and ``sigma`` is the
  noise level per coordinate, both from :func:`voroskel.robust.noise.estimate_noise`; every
  parameter (:class:`voroskel.params.CrestParams`, named in ``code`` below) is relative
  to them, so one set serves every mesh and noise level.

Method (:func:`detect_crests`)
------------------------------
1. **Scale**: ``rho = clip(rho_coef (sigma/h)^rho_power, rho_min, rho_max) h``. The
   crest's position error from noise falls like ``sigma h / rho⁴`` while the shape's
   bias grows like ``rho²``; the quarter power balances them on the study's shapes.
2. **Curvature**: per vertex, over the ball (biweight kernel; the same sheet only: the
   neighbours whose normal agrees with the averaged normal), a quadric height fit with
   intercept in the frame of the averaged normal, then a refit in the frame of the
   fitted normal with Tukey weights of the first fit's residuals at ``tukey
   sqrt(sigma² + (robust_floor h)²)``: the far side of a crease, which no quadric
   follows, drops out. ``k1``, ``k2``, ``d1``, ``d2`` from the shape operator.
3. **Crest field**: a weighted quadratic fit of the ``k1`` and ``k2`` fields over the
   pairs the curvature fit kept (kernel radius ``kfield_ratio rho``), with Tukey rounds
   at ``kfield_tukey`` times its own RMS residual. It gives ``e = dk/ds`` along
   the principal direction and the second derivative ``k_ss``.
4. **Crossings**: on edge ``(i, j)``, ``d_j`` flipped to agree with ``d_i`` and ``s``
   the edge's projection on their mean, the peak offsets ``o = -e / k_ss`` of both ends
   place the crest at ``p = (o_i + s + o_j) / 2``; the edge is crossed when
   ``-t_tol <= p / s < 1 + t_tol`` and both ends are dominant peaks (``k_ss < 0`` and
   ``k1 > |k2|`` for ridges, the mirror image for ravines). Unlike a sign test of
   ``e``, this keeps crests running through vertices (where ``e`` is rounding noise).
   Crossings are snapped to the nearer end and joined inside each triangle.
5. **Decision**: crest edges need a strength of ``weak_strength`` at both ends; after the
   clean-up a line is kept when it holds an edge of ``strong_strength`` and is at least
   ``min_length rho`` long. No quota: a clean sphere gives nothing.
6. **Clean curves**: in triangles with three crest edges the one running most across
   the crest goes (:func:`voroskel.robust.curves.break_triangles`); at junctions, the incident
   edges running across it by more than ``across_cos`` go, for ``thin_rounds`` rounds,
   when their other end keeps two edges (ladder rungs); spurs up to ``spur h``
   (:func:`voroskel.robust.curves.prune_spurs`); chain ends at most ``max(gap_h h, gap_rho
   rho)`` apart whose crest directions point at each other (cosine ``gap_cos``) are
   joined by the mesh edges under the straight segment.

This is the study's detector (issue 12, ``smoothcrest.FINAL``) with the same
parameters. It changes two things for speed that measurably change nothing (checked
on the study's 60 held-out and tuning cases): one Tukey round per fit instead of two
(the first fit's frame is the averaged mesh normal rather than a PCA normal) and the
crest field fitted in the tangent coordinates of the curvature fit (rotated to
``d1``, ``d2`` afterwards, which a full quadratic allows exactly).

Cost: the per-vertex fits are sums over ball pairs (about 67 per vertex at
``rho = 4h``). Here they are taken over chunks of vertices with similar neighbour
counts (rectangular ``(K, c)`` arrays), the 6 x 6 systems solved by a Cholesky
vectorized over the chunk (:func:`voroskel.robust.linalg.solve_spd`), chunks spread
over two threads. Where the compiled kernel is built (``voroskel/_native/_crests.pyx``)
the same fits run in Cython, one centre after another, without the GIL; both paths
take every parameter from :class:`voroskel.params.CrestParams` and agree to rounding.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from voroskel import _native
from voroskel.mesh.orientation import row_norms
from voroskel.params import CrestParams
from voroskel.robust import curves
from voroskel.robust.linalg import solve_spd, sym3_eigenvalues, sym3_eigenvector

if TYPE_CHECKING:
    from voroskel.mesh.adjacency import Topology

#: Centres per chunk of the numpy fits (the size of their temporaries, not the result).
_CHUNK = 2048
#: Threads over the chunks (numpy and the compiled kernel release the GIL).
_THREADS = 2


@dataclass(frozen=True)
class Crests:
    """Ridges and ravines of smooth crests (see the module conventions).

    Attributes
    ----------
    ridge, ravine : (m,) bool arrays
        Clean crest curves over the rows of the mesh's edges.
    strength : (n,) float array
        The anisotropy ``(k1 - k2) / sigma_k`` per vertex (dimensionless).
    k1, k2 : (n,) float arrays
        Principal curvatures at the fit scale (1 / mesh length, convex positive).
    rho : float
        Fit radius, mesh units.
    h : float
        The edge length the parameters are relative to (the noise-corrected one).
    sigma : float
        Noise level used, mesh units (before the floor ``sigma_floor``).
    shift_ridge, shift_ravine : (n, 3) float arrays, optional
        Per vertex, the step ``-e / k_ss`` along its principal direction (``d1`` for
        ridges, ``d2`` for ravines) to the crest field's zero crossing of ``e``: where
        a crest through that vertex really lies (0 where the field has no peak).
    """

    ridge: np.ndarray
    ravine: np.ndarray
    strength: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    rho: float
    h: float
    sigma: float
    shift_ridge: np.ndarray | None = None
    shift_ravine: np.ndarray | None = None


def fit_radius(sigma: float, h: float, params: CrestParams) -> float:
    """The fit radius ``clip(rho_coef (sigma/h)^rho_power, rho_min, rho_max) h``.

    Parameters
    ----------
    sigma : float
        Noise level, mesh units.
    h : float
        Noise-corrected mean edge length, mesh units.
    params : CrestParams

    Returns
    -------
    float
        Mesh units.
    """
    p = params
    ratio = max(float(sigma), 0.0) / h
    return float(np.clip(p.rho_coef * ratio**p.rho_power, p.rho_min, p.rho_max) * h)


def detect_crests(mesh: Topology, noise: Any, params: CrestParams | None = None) -> Crests:
    """Smooth ridges and ravines of an outward-oriented mesh (see the module conventions).

    Parameters
    ----------
    mesh : Topology
        Consistently oriented triangles (outward: ridges convex); the masks index
        ``mesh.ev`` (OpenMesh's order).
    noise : NoiseEstimate
        ``sigma`` and ``h_c``, the noise-corrected edge length, as
        :func:`voroskel.robust.noise.estimate_noise` returns.
    params : CrestParams, optional
        Default: ``CrestParams()``. Thresholds are used as given (the sensitivity is
        applied by :meth:`voroskel.params.RobustParams.scaled`).

    Returns
    -------
    Crests
    """
    p = params or CrestParams()
    V = mesh.V
    n, m = len(V), len(mesh.ev)
    sigma, h = float(noise.sigma), float(noise.h_c)
    empty = np.zeros(m, dtype=bool)
    if n == 0 or m == 0 or not h > 0:
        z = np.zeros(n)
        return Crests(empty, empty.copy(), z, z.copy(), z.copy(), 0.0, h, sigma)
    rho = fit_radius(sigma, h, p)
    tree = cKDTree(V)
    robust = float(np.hypot(sigma, p.robust_floor * h))
    fld = crest_field(V, mesh.vertex_normals, tree, rho, robust, p)
    sigma_k = p.c_k * max(sigma, p.sigma_floor * h) * h / rho**3
    strength = (fld.k1 - fld.k2) / sigma_k
    masks = [_select(mesh, tree, fld, strength, kind, h, rho, p) for kind in ("ridge", "ravine")]
    return Crests(ridge=masks[0], ravine=masks[1], strength=strength, k1=fld.k1, k2=fld.k2,
                  rho=rho, h=h, sigma=sigma, shift_ridge=peak_shift(fld.e1, fld.k1ss, fld.d1),
                  shift_ravine=peak_shift(fld.e2, fld.k2ss, fld.d2))


def peak_shift(e: np.ndarray, kss: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The Newton step ``-e / k_ss`` along ``d`` to the zero of ``e`` (0 where
    ``k_ss`` vanishes or the step is not finite)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        o = -e / kss
    o = np.where(np.isfinite(o), o, 0.0)
    return o[:, None] * d


# --------------------------------------------------------------------------- fields


@dataclass(frozen=True)
class CrestField:
    """Per-vertex curvature and crest derivatives (:func:`crest_field`), mesh units.

    Attributes
    ----------
    k1, k2 : (n,) float arrays
        Principal curvatures, ``k1 >= k2`` (0 where the fit had too few points).
    d1, d2 : (n, 3) float arrays
        Their unit tangent directions.
    e1, e2 : (n,) float arrays
        ``dk1/ds`` along ``d1`` and ``dk2/ds`` along ``d2``.
    k1ss, k2ss : (n,) float arrays
        The second derivatives along the same directions.
    """

    k1: np.ndarray
    k2: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    k1ss: np.ndarray
    k2ss: np.ndarray


def crest_field(V: np.ndarray, N: np.ndarray, tree: cKDTree, rho: float, robust: float,
                params: CrestParams) -> CrestField:
    """Steps 2 and 3 of the method: curvature fits and crest-field fits at every vertex.

    Parameters
    ----------
    V, N : (n, 3) float arrays
        Vertices and unit vertex normals (zero: none).
    tree : cKDTree
        Of ``V``.
    rho : float
        Fit radius.
    robust : float
        Residual scale of the curvature fit's Tukey weights, mesh units (their cut is
        ``tukey`` times it).
    params : CrestParams

    Returns
    -------
    CrestField
        From the compiled kernel where it is built, else from numpy; the two agree to
        rounding.
    """
    n = len(V)
    indptr, indices = _ball(tree, n, rho)
    P = np.ascontiguousarray((V - V.mean(axis=0)) / rho)  # units of rho: scaled moments
    N = np.ascontiguousarray(N, dtype=np.float64)
    cut = params.tukey * robust / rho
    wd_scale = (1.0 / params.kfield_ratio) ** 2
    out = CrestField(np.zeros(n), np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3)),
                     np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))
    foot = np.zeros((n, 3))
    keep = np.zeros(len(indices), dtype=np.uint8)  # the pairs the curvature fit kept
    native = _native.compiled("_crests")
    count = np.diff(indptr)
    p = params
    if native is not None:
        def quadric(rows: np.ndarray) -> None:
            native.fit_quadrics(P, N, indptr, indices, rows, cut, p.quadric_rounds,
                                p.min_points, p.ridge, out.k1, out.k2, out.d1, out.d2,
                                foot, keep)

        def kfield(rows: np.ndarray) -> None:
            native.fit_kfields(P, foot, out.d1, out.d2, out.k1, out.k2, indptr, indices,
                               keep, rows, wd_scale, p.kfield_tukey, p.kfield_rounds,
                               p.ridge, out.e1, out.e2, out.k1ss, out.k2ss)

        parts = _balanced_runs(count, _THREADS)
    else:
        fitter = _Fitter(P, N, indptr, indices, cut, wd_scale, p, out, foot, keep)
        quadric, kfield = fitter.quadric, fitter.kfield
        parts = _chunks(count)
    with ThreadPoolExecutor(_THREADS) as pool:
        list(pool.map(quadric, parts))
        list(pool.map(kfield, parts))  # reads the k1, k2 and foot points of every vertex
    # the fits work in units of rho: curvatures and their derivatives to mesh units
    for a, power in ((out.k1, 1), (out.k2, 1), (out.e1, 2), (out.e2, 2), (out.k1ss, 3),
                     (out.k2ss, 3)):
        a /= rho**power
    return out


def _ball(tree: cKDTree, n: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """CSR rows (``indptr`` int64, ``indices`` int32) of every vertex's ball, itself
    included (the order within a row is that of the pairs)."""
    p = tree.query_pairs(radius, output_type="ndarray").astype(np.int32)
    native = _native.compiled("_crests")
    if native is not None:  # the same rows in one counting pass, without the COO arrays
        indptr = np.empty(n + 1, dtype=np.int64)
        indices = np.empty(2 * len(p) + n, dtype=np.int32)
        native.ball_rows(p, n, indptr, indices)
        return indptr, indices
    own = np.arange(n, dtype=np.int32)
    a = sp.coo_matrix((np.ones(2 * len(p) + n, dtype=np.int8),
                       (np.concatenate([p[:, 0], p[:, 1], own]),
                        np.concatenate([p[:, 1], p[:, 0], own]))), shape=(n, n))
    # no pair repeats, so the bucket pass of coo -> csr is all that is needed: skip the
    # canonical sort of every row (ten times the cost, and unordered rows serve as well)
    a.has_canonical_format = True
    a = a.tocsr()
    return a.indptr.astype(np.int64), a.indices.astype(np.int32, copy=False)


def _chunks(count: np.ndarray) -> list[np.ndarray]:
    """Centres in chunks of similar neighbour counts (little padding)."""
    order = np.argsort(count, kind="stable")
    return [order[a:a + _CHUNK] for a in range(0, len(count), _CHUNK)]


def _balanced_runs(count: np.ndarray, parts: int) -> list[np.ndarray]:
    """The centres in ``parts`` runs of about equal pair counts."""
    work = np.cumsum(count)
    cuts = np.searchsorted(work, np.arange(1, parts) * (work[-1] / parts))
    return np.split(np.arange(len(count), dtype=np.int64), cuts)


class _Design:
    """Monomials of one frame, ``phi = [1, u, v, u²/2, uv, v²/2]``, over (K, c) pairs."""

    def __init__(self, u: np.ndarray, v: np.ndarray) -> None:
        self.phi = np.stack([np.ones_like(u), u, v, 0.5 * u * u, u * v, 0.5 * v * v])

    def normal_matrix(self, w: np.ndarray) -> np.ndarray:
        """(6, 6, c) ``sum w phi phiᵀ`` per centre."""
        wphi = self.phi * w
        return np.einsum("akc,bkc->abc", wphi, self.phi)

    def rhs(self, w: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(6, c) ``sum w y phi`` per centre."""
        return np.einsum("akc,kc->ac", self.phi, w * y)

    def value(self, c: np.ndarray) -> np.ndarray:
        """``phi · c`` at every pair (``c``: (6, c) coefficients)."""
        return np.einsum("akc,ac->kc", self.phi, c)


def _solve(M: np.ndarray, b: np.ndarray, ridge: float) -> np.ndarray:
    """(6, c) solutions of ``M x = b`` (``b`` (6, c)), with the fits' Tikhonov term
    (``ridge`` times the trace)."""
    return solve_spd(M, b[:, None], ridge * np.einsum("aac->c", M))[:, 0]


def _pca_normal(w: np.ndarray, D: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """(3, c) weighted PCA normals of the offsets ``D`` (3, K, c), oriented like ``ref``.

    A ball without a plane (one point, or points on a line: the smallest eigenvalue is
    not simple) takes ``ref``, and ``z`` where that is zero too.
    """
    W = np.maximum(w.sum(axis=0), 1e-30)
    mu = np.einsum("akc,kc->ac", D, w) / W
    wD = D * w
    S = np.einsum("akc,bkc->abc", wD, D) / W - mu[:, None] * mu[None, :]
    six = np.stack([S[0, 0], S[1, 1], S[2, 2], S[0, 1], S[0, 2], S[1, 2]], axis=1)
    v = sym3_eigenvector(six, sym3_eigenvalues(six)[:, 0]).T
    v *= np.where(np.einsum("ac,ac->c", v, ref) < 0, -1.0, 1.0)
    flat = ~(np.einsum("ac,ac->c", v, v) > 0.5)
    v[:, flat] = ref[:, flat]
    none = ~(np.einsum("ac,ac->c", v, v) > 0.5)
    v[:, none] = [[0.0], [0.0], [1.0]]
    return v


def _frame(nrm: np.ndarray) -> np.ndarray:
    """(3, 3, c) frames, rows ``t1``, ``t2 = n × t1``, ``n``, of unit normals (3, c)."""
    nx, ny, nz = nrm
    use_x = np.abs(nx) < 0.9  # the helper axis least parallel to n: t1 = n × helper
    t1 = np.stack([np.where(use_x, 0.0, -nz), np.where(use_x, nz, 0.0),
                   np.where(use_x, -ny, nx)])
    t1 /= np.sqrt(np.einsum("ac,ac->c", t1, t1))
    return np.stack([t1, np.cross(nrm, t1, axis=0), nrm])


def _tilt(frame: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(3, c) unit normal of the quadric ``c`` at the centre, in space."""
    m = frame[2] - c[1] * frame[0] - c[2] * frame[1]
    return m / np.sqrt(np.einsum("ac,ac->c", m, m))


def _tukey(r: np.ndarray, cut: np.ndarray | float) -> np.ndarray:
    """Tukey's biweight ``(1 - (r/cut)²)²`` on ``|r| < cut``, else 0."""
    with np.errstate(over="ignore"):  # a far outlier squares to inf: weight 0, as meant
        q = (r / cut) ** 2
    return np.maximum(1.0 - q, 0.0) ** 2


def principal(c: np.ndarray, frame: np.ndarray) -> tuple[np.ndarray, ...]:
    """Principal curvatures and directions of height quadrics ``c`` (6, c) in ``frame``.

    The height is ``z = c0 + c1 u + c2 v + c3 u²/2 + c4 uv + c5 v²/2`` over the frame's
    tangent plane (rows ``t1``, ``t2``, ``n`` of ``frame``, (3, 3, c)); the curvatures
    are those of the outward normal (convex positive), in units of the frame's length.

    Returns
    -------
    k1, k2 : (c,) arrays
    d1, d2 : (c, 3) arrays
        Unit directions in the tangent plane of the fitted normal (``d2 = n × d1``).
    """
    c1, c2 = c[1], c[2]
    a, b, d = c[3], c[4], c[5]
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
    rad = np.hypot(q, off)
    theta = 0.5 * np.arctan2(off, q)  # d1's angle from t1
    f = _tilt(frame, c).T
    d1 = np.cos(theta)[:, None] * frame[0].T + np.sin(theta)[:, None] * frame[1].T
    d1 -= np.einsum("ij,ij->i", d1, f)[:, None] * f  # into the fitted tangent plane
    d1 /= row_norms(d1)[:, None]
    return p + rad, p - rad, d1, np.cross(f, d1)


class _Fitter:
    """The numpy fits of :func:`crest_field`, chunk by chunk; chunks write disjoint rows.

    Positions and normals are kept as (3, n) so that the pairs of a chunk are gathered
    along the last axis into (3, K, c) arrays.
    """

    def __init__(self, P: np.ndarray, N: np.ndarray, indptr: np.ndarray, indices: np.ndarray,
                 cut: float, wd_scale: float, params: CrestParams, out: CrestField,
                 foot: np.ndarray, keep: np.ndarray) -> None:
        self.P, self.N = np.ascontiguousarray(P.T), np.ascontiguousarray(N.T)
        self.indptr, self.indices = indptr, indices
        self.count = np.diff(indptr)
        self.cut, self.wd_scale, self.p, self.out = cut, wd_scale, params, out
        self.foot, self.keep = foot, keep

    def neighbours(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K, c) neighbour indices (padded with the last one), their CSR positions and
        the valid mask."""
        cnt = self.count[rows]
        kk = np.arange(int(cnt.max()))[:, None]
        pos = self.indptr[rows] + np.minimum(kk, cnt - 1)
        return self.indices[pos].astype(np.intp), pos, kk < cnt

    def quadric(self, rows: np.ndarray) -> None:
        """Robust quadric fits at the centres ``rows`` (step 2)."""
        p, o = self.p, self.out
        j, pos, valid = self.neighbours(rows)
        D = np.take(self.P, j, axis=1) - self.P[:, rows][:, None, :]  # units of rho
        w0 = np.maximum(1.0 - np.einsum("akc,akc->kc", D, D), 0.0) ** 2 * valid
        # the same sheet only: neighbours whose normal agrees with the ball's PCA normal,
        # oriented like the centre's own normal or, if most of the weight disagrees with
        # that (a flipped noisy normal), like the majority
        ref = self.N[:, rows].copy()
        nrm = _pca_normal(w0, D, ref)
        agree = np.einsum("akc,ac->kc", np.take(self.N, j, axis=1), nrm) > 0
        flip = 2.0 * np.einsum("kc,kc->c", w0, agree) < w0.sum(axis=0)
        nrm[:, flip] *= -1.0
        agree[:, flip] = ~agree[:, flip]
        ref[:, flip] *= -1.0
        other = ~agree & (w0 > 0)
        w0[other] = 0.0
        redo = np.flatnonzero(other.any(axis=0))  # elsewhere the PCA would not change
        if len(redo):
            nrm[:, redo] = _pca_normal(w0[:, redo], D[:, :, redo], ref[:, redo])
        # a plain fit in the PCA frame, then Tukey rounds in the fitted normal's frame
        frame = _frame(nrm)
        U = np.einsum("bac,akc->bkc", frame, D)  # u, v, z
        design = _Design(U[0], U[1])
        c = _solve(design.normal_matrix(w0), design.rhs(w0, U[2]), p.ridge)
        w = w0
        for it in range(p.quadric_rounds):
            w = w0 * _tukey(U[2] - design.value(c), self.cut)
            if it == 0:
                frame = _frame(_tilt(frame, c))
                U = np.einsum("bac,akc->bkc", frame, D)
                design = _Design(U[0], U[1])
            c = _solve(design.normal_matrix(w), design.rhs(w, U[2]), p.ridge)
        o.k1[rows], o.k2[rows], o.d1[rows], o.d2[rows] = principal(c, frame)
        # too few points for the six terms: no curvature (and so no crest) there
        few = rows[(w > 0).sum(axis=0) < p.min_points]
        o.k1[few] = o.k2[few] = 0.0
        # the foot point on the fitted surface, where the crest field is sampled
        self.foot[rows] = (self.P[:, rows] + c[0] * frame[2]).T
        self.keep[pos[w > 0]] = 1  # the crest field's pairs: those the fit kept

    def kfield(self, rows: np.ndarray) -> None:
        """Robust quadratic fits of the k1 and k2 fields at the centres ``rows``, over the
        foot points in the (d1, d2) frame (step 3)."""
        p, o = self.p, self.out
        j, pos, valid = self.neighbours(rows)
        D = np.take(self.P, j, axis=1) - self.P[:, rows][:, None, :]
        wd = np.maximum(1.0 - np.einsum("akc,akc->kc", D, D) * self.wd_scale, 0.0) ** 2
        wd *= valid & (self.keep[pos] > 0)
        X = (self.foot[j] - self.foot[rows][None, :, :]).transpose(2, 0, 1)  # (3, K, c)
        R = np.stack([o.d1[rows].T, o.d2[rows].T])
        U = np.einsum("bac,akc->bkc", R, X)
        design = _Design(U[0], U[1])
        M = design.normal_matrix(wd)
        wsum = np.maximum(M[0, 0], 1e-30)
        coef = []
        for k in (o.k1, o.k2):  # each field with its own robust weights
            y = k[j]
            c = _solve(M, design.rhs(wd, y), p.ridge)
            for _ in range(p.kfield_rounds):
                r = y - design.value(c)
                rms = np.sqrt(np.einsum("kc,kc->c", wd, r * r) / wsum)
                w = wd * _tukey(r, p.kfield_tukey * rms + 1e-30)
                c = _solve(design.normal_matrix(w), design.rhs(w, y), p.ridge)
            coef.append(c)
        # d/du along d1 of k1, d/dv along d2 of k2, and their second derivatives
        o.e1[rows], o.k1ss[rows] = coef[0][1], coef[0][3]
        o.e2[rows], o.k2ss[rows] = coef[1][2], coef[1][5]


# ---------------------------------------------------------------------- selection


def _cross_direction(mesh: Topology, sub: np.ndarray, d: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """For the edges ``sub``: the sign that aligns ``d_j`` with ``d_i``, and the
    projection of the edge on their unit mean."""
    i, j = mesh.ev[sub, 0], mesh.ev[sub, 1]
    di, dj = d[i], d[j]
    flip = np.where(np.einsum("ij,ij->i", di, dj) < 0, -1.0, 1.0)
    dbar = di + flip[:, None] * dj
    s = np.einsum("ij,ij->i", dbar, mesh.V[j] - mesh.V[i])
    return flip, s / np.maximum(row_norms(dbar), 1e-300)


def _crest_edges(mesh: Topology, k: np.ndarray, k_other: np.ndarray, e: np.ndarray,
                 kss: np.ndarray, d: np.ndarray, ridge: bool, t_tol: float) -> np.ndarray:
    """Rows of the snapped crest segments of one kind (step 4 of the module doc)."""
    peak = (k > np.abs(k_other)) & (kss < 0) if ridge else (k < -np.abs(k_other)) & (kss > 0)
    m = len(mesh.ev)
    cand = np.flatnonzero(peak[mesh.ev[:, 0]] & peak[mesh.ev[:, 1]])
    flip, s = _cross_direction(mesh, cand, d)
    i, j = mesh.ev[cand, 0], mesh.ev[cand, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        o = -e / kss
        t = 0.5 * (o[i] + s + flip * o[j]) / s
        ok = (t >= -t_tol) & (t < 1 + t_tol) & np.isfinite(t)
    crossed = np.zeros(m, dtype=bool)
    crossed[cand[ok]] = True
    snap = np.zeros(m, dtype=np.int64)
    snap[cand[ok]] = np.where(t[ok] < 0.5, i[ok], j[ok])
    touched = np.zeros(len(mesh.face_edges) + 1, dtype=bool)  # the last slot: no face
    touched[mesh.ef[cand[ok]]] = True
    fe = mesh.face_edges[np.flatnonzero(touched[:-1])]  # each once, ascending
    c = crossed[fe]
    fe, c = fe[c.sum(axis=1) >= 2], c[c.sum(axis=1) >= 2]
    seg = [mesh.edge_between(snap[fe[c[:, a] & c[:, b], a]], snap[fe[c[:, a] & c[:, b], b]])
           for a, b in ((0, 1), (1, 2), (2, 0))]
    seg = np.concatenate(seg)
    found = np.zeros(m + 1, dtype=bool)  # the last slot: no edge (-1)
    found[seg] = True
    return np.flatnonzero(found[:-1])  # each once, ascending


def _thin(mask: np.ndarray, mesh: Topology, d: np.ndarray, p: CrestParams) -> np.ndarray:
    """Triangles and ladder rungs out, by how much each edge runs across the crest."""
    n = len(mesh.V)
    sel = np.flatnonzero(mask)
    across = np.zeros(len(mesh.ev))
    across[sel] = np.abs(_cross_direction(mesh, sel, d)[1]) / np.maximum(
        mesh.edge_lengths[sel], 1e-300)
    out = curves.break_triangles(mask, mesh.face_edges, across)
    for _ in range(p.thin_rounds):
        sel = np.flatnonzero(out)
        i, j = mesh.ev[sel, 0], mesh.ev[sel, 1]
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
                  & (key > p.across_cos)]
        if len(drop) == 0:
            break
        out[drop] = False
    return out


def _close_gaps(mask: np.ndarray, mesh: Topology, tree: cKDTree, along: np.ndarray,
                gap: float, p: CrestParams) -> np.ndarray:
    """Join chain ends at most ``gap`` apart whose crest directions point at each other,
    by the mesh edges under the straight segment (all of it on edges, else not)."""
    V = mesh.V
    e = mesh.ev[mask]
    deg = np.bincount(e.ravel(), minlength=len(V))
    ends = np.flatnonzero(deg == 1)
    if len(ends) < 2:
        return mask
    nb = np.full(len(V), -1)
    nb[e[:, 0]], nb[e[:, 1]] = e[:, 1], e[:, 0]
    out_dir = V[ends] - V[nb[ends]]
    tan = along[ends] * np.where(np.einsum("ij,ij->i", along[ends], out_dir) < 0,
                                 -1.0, 1.0)[:, None]
    a, b = curves.facing_pairs(V[ends], tan, gap, p.gap_cos)
    a, b = ends[a], ends[b]
    if len(a) == 0:
        return mask
    t = (np.arange(p.gap_samples + 1) / p.gap_samples)[None, :, None]
    pts = V[a][:, None] + t * (V[b] - V[a])[:, None]
    _, idx = tree.query(pts.reshape(-1, 3))
    idx = idx.reshape(len(a), p.gap_samples + 1)
    s0, s1 = idx[:, :-1].ravel(), idx[:, 1:].ravel()
    row = mesh.edge_between(s0, s1)
    good = ((row >= 0) | (s0 == s1)).reshape(len(a), p.gap_samples).all(axis=1)
    row = row.reshape(len(a), p.gap_samples)[good]
    out = mask.copy()
    out[row[row >= 0]] = True
    return out


def _select(mesh: Topology, tree: cKDTree, fld: CrestField, strength: np.ndarray, kind: str,
            h: float, rho: float, p: CrestParams) -> np.ndarray:
    """The clean crest curves of one kind (steps 4-6 of the module doc)."""
    ridge = kind == "ridge"
    if ridge:
        k, ko, e, kss, d, along = fld.k1, fld.k2, fld.e1, fld.k1ss, fld.d1, fld.d2
    else:
        k, ko, e, kss, d, along = fld.k2, fld.k1, fld.e2, fld.k2ss, fld.d2, fld.d1
    mask = np.zeros(len(mesh.ev), dtype=bool)
    seg = _crest_edges(mesh, k, ko, e, kss, d, ridge, p.t_tol)
    seg = seg[np.minimum(strength[mesh.ev[seg, 0]], strength[mesh.ev[seg, 1]])
              >= p.weak_strength]
    if len(seg) == 0:
        return mask
    mask[seg] = True
    mask = _thin(mask, mesh, d, p)
    mask = curves.prune_spurs(mask, mesh.V, mesh.ev, p.spur * h, p.spur_rounds)
    mask = _close_gaps(mask, mesh, tree, along, max(p.gap_h * h, p.gap_rho * rho), p)
    return _keep_lines(mask, mesh.V, mesh.ev, strength, rho, p)


def _keep_lines(mask: np.ndarray, V: np.ndarray, edges: np.ndarray, strength: np.ndarray,
                rho: float, p: CrestParams) -> np.ndarray:
    """Lines with an edge of strength ``strong_strength``, at least ``min_length rho``
    long."""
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
    strong = np.bincount(line, z >= p.strong_strength, nl) > 0
    out[se[strong[line] & (length[line] >= p.min_length * rho)]] = True
    return out
