"""Voronoi covariance measure (VCM) of a point set (Mérigot, Ovsjanikov, Guibas 2011).

Our own implementation, written from the paper and checked against CGAL's documented
behaviour (``compute_vcm``); it does not call CGAL.

Conventions
-----------
* The **Voronoi covariance** of a sample ``p`` with offset radius ``R`` is the
  second-moment tensor ``∫_{Vor(p) ∩ B(p, R)} (x - p)(x - p)ᵀ dx`` of its Voronoi cell
  cut by the ball of radius ``R`` around it, a symmetric positive semi-definite 3×3
  matrix in units of length⁵ (an isolated point gives ``(4π R⁵/15) I``).
  :func:`convolve` then sums these tensors over the samples within the convolution
  radius ``r`` (CGAL's ``compute_vcm`` sums too, although its manual says "average";
  the eigen-ratios below do not care).
* Eigenvalues are in increasing order ``λ0 <= λ1 <= λ2``. For a sample of a smooth
  surface the cell is a thin needle along the normal, so the eigenvector of ``λ2`` is a
  normal estimate (:func:`vcm_normals`, unsigned); on a sharp edge the cell is a wedge,
  so ``λ1`` grows, and :func:`feature_measure` ``λ1 / (λ0 + λ1 + λ2)`` (CGAL's
  ``vcm_is_on_feature_edge`` ratio, at most 1/2) is large.
* Coincident samples are one Voronoi site: they share its cell, each getting an equal
  share of its tensor (so the sum over all samples stays the integral over the union
  of the balls). Degenerate, cospherical or grid-regular samples need no special care
  (no Delaunay is built), and nothing returns NaN.

Quadrature
----------
The integral is taken on a regular grid of step ``s`` (default ``R/8``, i.e. ``h/4``
for ``R = 2h``, ``h`` the sample spacing): every grid point ``x`` goes to its nearest
sample ``p`` and, when ``|x - p| <= R``, adds ``s³ (x - p)(x - p)ᵀ`` to ``p``. The grid
is turned by a fixed generic rotation and shifted by fixed irrational fractions of
``s`` from the centroid of the samples, so that its points never line up with the
bisector planes of axis-aligned, grid-regular CAD vertices (where a point exactly on a
bisector would go to an arbitrary side), and so that translating the input, or scaling
it together with ``R`` and ``s``, reproduces the same grid exactly. Grid points are
made only in blocks of ``k³`` (about ``R/2`` on a side) that a ball can meet, and
compared by brute force with the few samples that can be nearest to a point of their
block (a float32 distance table, batched to ``chunk`` entries, so memory stays
bounded: 85 MB above the input for the 50k vertices of venus); the result equals a
KD-tree nearest-sample query of every grid point (tested).

Error, as the relative Frobenius error of one sample's tensor, ``R = 2h``, measured
against closed forms (``tests/test_covariance.py``) and, on an icosphere (642
vertices), against a grid of step ``h/16``; at ``s = h/3``, ``h/4`` (the default) and
``h/8``:

* an isolated point (the ball) and two points (half a ball): 2 %, 0.7-0.9 %, 0.1-0.2 %;
* a planar grid of step ``h`` (each cell an ``h × h`` column), mean: 4.0 %, 2.0 %,
  0.4 %; worst sample: 8.8 %, 4.4 %, 1.1 %;
* the icosphere, median: 4.4 %, 2.3 %, 0.5 %; 95th percentile: 11 %, 5.7 %, 1.6 %;
  worst sample: 18 %, 12 %, 6 %; after :func:`convolve` with ``r = h``, worst: 14 %,
  7 %, 2 %; and :func:`feature_measure` of that, worst absolute error: 0.008, 0.006,
  0.0013 (against values of 0.06 on flat parts and 0.16 for CGAL's feature threshold).

The error comes from the cell walls and the sphere cutting grid cubes; it grows with
``s`` over the width of the cell, so it is largest for samples whose cells are thin
(dense spots of the sampling: the tangential eigenvalues of the column, which
:func:`feature_measure` reads, err about 1.5 times as much as the tensor). A sample
whose cell catches no grid point at all gets a zero tensor and is flagged
(``return_empty``); after :func:`convolve` it carries its neighbours' tensors.

Speed (``R = 2h``, ``s = h/4``, ``r = h``; one core, numpy): covariance, convolution and
eigen-analysis together take 0.95-1.15 s on 10k-vertex meshes (lens, ellipsoid), 0.53 s
on fandisk and mechpart (6.5k, 7.6k vertices) and 7 s on venus (50k), nearly all in
:func:`voronoi_covariance`.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from voroskel.errors import InputError


def _rotation(axis: tuple[float, float, float], angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=np.float64)
    a /= np.linalg.norm(a)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


#: Orientation of the quadrature grid: a generic rotation (irrational axis, 1 radian),
#: fixed so that results are reproducible.
GRID_ROTATION = _rotation((1.0, 2.0**0.5, 3.0**0.5), 1.0)
#: Shift of the grid from the centroid, in grid steps (irrational fractions).
GRID_SHIFT = np.array([2.0**0.5 - 1.0, 3.0**0.5 - 1.0, 5.0**0.5 - 2.0])
_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def voronoi_covariance(points: np.ndarray, offset_radius: float, spacing: float | None = None,
                       *, chunk: int = 1 << 22,
                       return_empty: bool = False
                       ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Covariance tensor of the Voronoi cell of every sample cut by the ball ``B(p, R)``.

    ``∫_{Vor(p) ∩ B(p, R)} (x - p)(x - p)ᵀ dx``, in length⁵, by the rotated-grid
    quadrature of the module docstring (error there). Coincident samples share one
    cell equally; a sample whose cell catches no grid point gets zeros (never NaN).

    Parameters
    ----------
    points : (n, 3) float array
    offset_radius : float
        ``R``, in the units of ``points``; must be positive.
    spacing : float, optional
        Grid step ``s``; defaults to ``R / 8`` (``h / 4`` for ``R = 2h``).
    chunk : int
        Entries of the distance table of one batch (memory: about 10 bytes each).
    return_empty : bool
        Also return the samples whose cell held no grid point.

    Returns
    -------
    cov : (n, 3, 3) float array
        Symmetric, positive semi-definite.
    empty : (n,) bool array
        Only with ``return_empty``.
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    R = float(offset_radius)
    if not R > 0:
        raise InputError(f"offset_radius must be positive, got {offset_radius}")
    s = R / 8.0 if spacing is None else float(spacing)
    if not s > 0:
        raise InputError(f"spacing must be positive, got {spacing}")
    n = len(P)
    if n == 0:
        out = np.zeros((0, 3, 3))
        return (out, np.zeros(0, dtype=bool)) if return_empty else out
    if not np.isfinite(P).all():
        raise InputError("points must be finite")
    sites, inv, mult = _unique_rows(P)
    m = len(sites)
    tree = cKDTree(sites)
    origin = sites.mean(axis=0)
    Y = (sites - origin) @ GRID_ROTATION  # sites in the grid frame
    # grid points (g + GRID_SHIFT) s, g integer, in blocks of k×k×k, about R/2 on a side
    k = int(np.clip(np.ceil(R / (2 * s)), 1, 16))
    B = k * s
    # the blocks a ball may meet: those of the sites dilated by ceil(R/B) blocks, one
    # axis at a time (sorted, so that consecutive blocks are neighbours)
    blocks = _unique_blocks(np.floor(Y / B - GRID_SHIFT / k).astype(np.int64))
    w = int(np.ceil(R / B))
    for axis in range(3):
        step = np.zeros(3, dtype=np.int64)
        step[axis] = 1
        blocks = _unique_blocks(np.concatenate([blocks + o * step for o in range(-w, w + 1)]))
    centre = ((blocks * k + 0.5 * (k - 1) + GRID_SHIFT) * s) @ GRID_ROTATION.T + origin
    local = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    U = ((local - 0.5 * (k - 1)) * s) @ GRID_ROTATION.T  # block points from their centre
    rb = 0.5 * 3.0**0.5 * (k - 1) * s  # half the diagonal of a block's points

    acc = np.zeros((6, m))
    count = np.zeros(m, dtype=np.int64)
    per = max(1, chunk // (len(U) * 32))
    for b0 in range(0, len(blocks), per):  # bounded memory: a batch of blocks at a time
        j, D = _nearest_in_blocks(centre[b0:b0 + per], U, sites, tree, R, rb, chunk)
        count += np.bincount(j, minlength=m)
        for c, (a, b) in enumerate(_UPPER):
            acc[c] += np.bincount(j, weights=D[:, a] * D[:, b], minlength=m)
    acc *= s**3 / mult  # coincident samples share their cell
    cov = np.empty((m, 3, 3))
    for c, (a, b) in enumerate(_UPPER):
        cov[:, a, b] = cov[:, b, a] = acc[c]
    cov = cov[inv]
    if return_empty:
        return cov, count[inv] == 0
    return cov


def _unique_blocks(b: np.ndarray) -> np.ndarray:
    """Distinct rows of an (N, 3) int array, in lexicographic order."""
    base = b.min(axis=0)
    dims = b.max(axis=0) - base + 1
    if float(np.prod(dims.astype(np.float64))) >= 2.0**62:  # keys would overflow
        return _unique_rows(b)[0]
    c = b - base
    key = np.sort((c[:, 0] * dims[1] + c[:, 1]) * dims[2] + c[:, 2])
    key = key[np.r_[True, key[1:] != key[:-1]]]  # sort-based: np.unique hashes, far slower
    return np.stack([key // (dims[1] * dims[2]), (key // dims[2]) % dims[1],
                     key % dims[2]], axis=1) + base


def _unique_rows(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distinct rows of ``A`` (lexicographic order), the inverse map and multiplicities."""
    order = np.lexsort(A.T[::-1])
    S = A[order]
    first = np.r_[True, (S[1:] != S[:-1]).any(axis=1)]
    group = np.cumsum(first) - 1
    inv = np.empty(len(A), dtype=np.int64)
    inv[order] = group
    return S[first], inv, np.bincount(group)


def _nearest_in_blocks(centre: np.ndarray, U: np.ndarray, sites: np.ndarray, tree: cKDTree,
                       R: float, rb: float, chunk: int) -> tuple[np.ndarray, np.ndarray]:
    """Nearest site ``j`` and offset ``x - sites[j]`` of the block points within ``R`` of it.

    The points of a block are ``centre + U``. A site nearest to one of them within ``R``
    lies within ``R + rb`` of the centre, and within ``d0 + 2 rb``, ``d0`` the distance
    from the centre to its nearest site: only these candidates are compared, by brute
    force in batches of blocks with similar numbers of candidates.
    """
    pr = cKDTree(centre).sparse_distance_matrix(tree, R + rb, output_type="ndarray")
    bi, sj, dist = pr["i"], pr["j"], pr["v"]
    d0 = np.full(len(centre), np.inf)
    np.minimum.at(d0, bi, dist)
    ok = dist <= d0[bi] + 2 * rb
    bi, sj = bi[ok], sj[ok]
    cnt = np.bincount(bi, minlength=len(centre))
    order = np.argsort(cnt, kind="stable")
    order = order[cnt[order] > 0]  # blocks by increasing number of candidates
    rank = np.empty(len(centre), dtype=np.int64)
    rank[order] = np.arange(len(order))
    o = np.argsort(rank[bi], kind="stable")
    bi, sj = rank[bi[o]], sj[o]
    cnt, centre = cnt[order], centre[order]
    slot = np.arange(len(bi)) - np.r_[0, np.cumsum(cnt)[:-1]][bi]
    U32 = U.astype(np.float32)
    U2 = (U32 * U32).sum(axis=1)
    R2 = np.float32(R * R * (1 + 1e-4))
    js, Ds = [], []
    a0, nb = 0, len(order)
    while a0 < nb:
        # the longest run of blocks whose padded distance table fits in chunk entries
        fits = np.arange(1, nb - a0 + 1) * cnt[a0:] * len(U) <= chunk
        a1 = a0 + max(1, int(np.count_nonzero(fits)))
        sel = slice(np.searchsorted(bi, a0), np.searchsorted(bi, a1))
        cand = np.zeros((a1 - a0, int(cnt[a1 - 1])), dtype=np.int64)
        cand[bi[sel] - a0, slot[sel]] = sj[sel]
        W = sites[cand] - centre[a0:a1, None, :]  # candidates from their block's centre
        # nearest candidate in float32 (|x - q|² - |x - c|², relative coordinates: no
        # cancellation worth a wrong choice); the kept offsets are recomputed in float64
        W32 = W.astype(np.float32)
        w2 = (W32 * W32).sum(axis=2)
        w2[np.arange(cand.shape[1]) >= cnt[a0:a1, None]] = np.inf  # padding
        d2 = np.matmul(U32, W32.transpose(0, 2, 1))  # (blocks, points, candidates)
        d2 *= -2.0
        d2 += w2[:, None, :]
        arg = d2.argmin(axis=2)
        near = np.take_along_axis(d2, arg[:, :, None], axis=2)[:, :, 0] + U2
        bb, pp = np.nonzero(near <= R2)  # a float32 superset of the points within R
        aa = arg[bb, pp]
        D = U[pp] - W[bb, aa]
        keep = (D * D).sum(axis=1) <= R * R
        js.append(cand[bb[keep], aa[keep]])
        Ds.append(D[keep])
        a0 = a1
    if not js:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    return np.concatenate(js), np.concatenate(Ds)


def convolve(cov: np.ndarray, points: np.ndarray, radius: float) -> np.ndarray:
    """Sum of the tensors of the samples within ``radius`` of each sample (itself included).

    Parameters
    ----------
    cov : (n, 3, 3) float array
    points : (n, 3) float array
    radius : float
        ``r``, inclusive; ``0`` keeps each sample's own tensor (and its coincident
        copies').

    Returns
    -------
    (n, 3, 3) float array
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = len(P)
    pairs = cKDTree(P).query_pairs(float(radius), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    A = sp.coo_matrix((np.ones(2 * len(i) + n), (np.r_[i, j, np.arange(n)],
                                                  np.r_[j, i, np.arange(n)])),
                      shape=(n, n)).tocsr()
    return (A @ np.asarray(cov, dtype=np.float64).reshape(n, 9)).reshape(n, 3, 3)


def vcm(points: np.ndarray, offset_radius: float, convolution_radius: float,
        spacing: float | None = None) -> np.ndarray:
    """:func:`voronoi_covariance` then :func:`convolve`, like CGAL's ``compute_vcm``, (n, 3, 3)."""
    cov = voronoi_covariance(points, offset_radius, spacing)
    return convolve(cov, points, convolution_radius)


def timed_vcm(points: np.ndarray, offset_radius: float, convolution_radius: float,
              spacing: float, timings: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`vcm` with the samples whose cell caught no grid point, (n, 3, 3) and (n,)
    bool; the seconds of its two steps go to ``timings`` (``"covariance"``,
    ``"convolution"``)."""
    t0 = time.perf_counter()
    cov, empty = voronoi_covariance(points, offset_radius, spacing, return_empty=True)
    t1 = time.perf_counter()
    timings["covariance"] = t1 - t0
    cov = convolve(cov, points, convolution_radius)
    timings["convolution"] = time.perf_counter() - t1
    return cov, empty


def feature_measure(cov: np.ndarray) -> np.ndarray:
    """``λ1 / (λ0 + λ1 + λ2)`` per tensor, eigenvalues in increasing order; 0 where the trace is 0.

    Parameters
    ----------
    cov : (n, 3, 3) float array
        Symmetric positive semi-definite (e.g. from :func:`vcm`).

    Returns
    -------
    (n,) float array
        In ``[0, 1/2]``: about ``0.06`` on a flat, evenly sampled surface with
        ``R = 2h``, large on a sharp edge (CGAL's ``vcm_is_on_feature_edge`` tests
        it against a threshold).
    """
    lam = np.linalg.eigvalsh(np.asarray(cov, dtype=np.float64))
    lam = np.maximum(lam, 0.0)  # rounding can make a zero eigenvalue slightly negative
    tr = lam.sum(axis=1)
    return np.divide(lam[:, 1], tr, out=np.zeros(len(tr)), where=tr > 0)


def vcm_normals(cov: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """Unit eigenvector of the largest eigenvalue (a normal estimate), zeros where the trace is 0.

    Parameters
    ----------
    cov : (n, 3, 3) float array
    reference : (n, 3) float array, optional
        The sign of each normal is arbitrary; with ``reference`` it is flipped to
        agree with it (a positive dot product; left as is where the dot is 0).

    Returns
    -------
    (n, 3) float array
    """
    cov = np.asarray(cov, dtype=np.float64)
    _, vec = np.linalg.eigh(cov)
    N = vec[:, :, 2].copy()
    N[np.trace(cov, axis1=1, axis2=2) <= 0] = 0.0
    if reference is not None:
        N *= np.where((N * reference).sum(axis=1) < 0, -1.0, 1.0)[:, None]
    return N
