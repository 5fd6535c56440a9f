"""Sharp creases of a point cloud, labelled per point, without reconstructing a surface.

The robust crease method of :mod:`voroskel.robust.creases` on points: its normal
voting, its band and its wedge fits are that module's functions, run on KD-tree balls of
the points instead of mesh rings; only what a mesh gave is replaced here.

Conventions
-----------
* **Input**: positions only (never given normals: on CAD samples they reveal the
  creases). Output: per point, in input order.
* **Units**: every length is a multiple of ``h_c``, the noise-corrected **median
  nearest-neighbour spacing** (:func:`point_noise`); positions are processed as
  ``(P - centre) / h_c``. So the method is scale-free and translation-free. On an
  i.i.d. (not blue-noise) sample the median nearest-neighbour distance is about 0.44
  of the lattice spacing of the same density, so every ball holds fewer points there.
* **Ridge / ravine**: relative to outward normals found from the points
  (:func:`oriented_normals`): a ridge is convex (a box's edges), a ravine concave.
* **Sharp point**: a point whose distance to its fitted crease line, measured along the
  fitted sheet, is at most ``half_width`` (see :class:`PointCreaseParams`).

Method
------
What a mesh gave, and what stands in for it:

* **vertex areas** -> point weights: uniform (1 per point, in ``h_c²``) by default, or
  the area a point stands for, ``(d_k / median d_k)²`` from its ``k``-th neighbour
  distance (``density_neighbors``), for uneven samples.
* **vertex normals** (the outward side) -> the PCA normals of the points
  (:func:`voroskel.robust.creases.pca_votes` with no triangles) oriented by the
  minimum spanning tree of :func:`voroskel.points.orient.orientation_signs`, seeded on
  the convex hull.
* **mean edge length and its noise correction** (:mod:`voroskel.robust.noise`) ->
  :func:`point_noise`: ``sigma`` from the residuals of quadric fits
  (:func:`voroskel.robust.noise.quadric_residuals`) over the outward PCA tangent
  planes, a low percentile with the chi-square correction, as the mesh estimate does;
  points of the facing sheet of a thin wall are left out of every ball
  (:func:`same_side`: without that, the 1.3 h walls of the PCED model 7038 read as
  noise of 0.77 h on the clean cloud). ``h_c`` is the median nearest-neighbour offset
  projected on the tangent plane: the noise along the normal drops out.
* **radii under noise**: the mesh method keeps its radii at fixed multiples of ``h_c``;
  here every radius (PCA, voting, fit, offset range) is multiplied by ``1 + noise_gain
  sigma / h_c``, at most ``max_scale``, so that noisy clouds get larger balls (the
  half-width is not scaled: the truth's width does not grow with the noise).
* **crease edges and chains** -> per-point labels: a band point (``m₂ >
  band_strength``) whose best wedge (:func:`voroskel.robust.creases.fit_wedges`, over
  the same-side points of its ball) fits better than the quadric and is not planar is
  *support*; it is sharp when it places the crease within ``half_width`` of the point
  (``|δ| sqrt(1 + c2²)``: the offset across, turned into a distance along a sheet of
  slope ``c2``). Hysteresis through the support (linked within ``link_radius``, as
  the mesh method's runs through its band): a piece must reach ``m₂ > seed_strength``
  and hold ``min_points`` sharp points.
* **corners**: a cube's corner has no band (three equal normals: ``m₂ = 0``) and the
  wedges next to it follow the wrong crease. Points whose voting tensor shows a third
  normal (``λ0 > band_strength Σλ``) take twice their distance to the fitted crease
  lines of the sharp points within ``1.25 link_radius`` where that is smaller
  (extrapolated lines count double: measured, at full weight they cost 0.05 of the
  benchmark's clean MCC).
* **types**: ridge where the wedge slope ``c2``, averaged once over the sharp points
  within ``link_radius``, is negative (the mesh method averages along its curves).

Per point the result carries the crease measure ``m₂`` (``strength``), the crease's
exterior angle from the wedge (``angle``, ``2 atan|c2|`` degrees, 0 off the band) and
the score ``half_width / distance`` (``ridge | ravine`` is ``score >= 1``).

Measured on the 9 development models of the PCED benchmark (ABC, per-point truth;
median over models): clean P 0.80 / R 0.85 / MCC 0.845, noise4 P 0.27 / R 0.30 / MCC
0.217 (VCM on the points 0.762 / 0.082). The link radius, the hysteresis through the
support and the corner rule were chosen looking at those models and the analytic
shapes; the other values are the mesh method's or a priori.

Examples
--------
>>> from voroskel.datasets.point_shapes import box_points
>>> box = box_points(6000, seed=1, blue_noise=True)
>>> found = detect_point_creases(box.points)
>>> near = box.feature_distance <= 0.5 * found.noise.h_c  # the 12 edges' points
>>> bool(found.ridge[near].mean() > 0.7), int(found.ravine.sum())  # all convex
(True, 0)
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree
from scipy.special import gammaincinv

from voroskel.errors import DegenerateInputError, InputError
from voroskel.mesh.orientation import row_norms
from voroskel.params import CreaseParams, PointCreaseParams  # kept importable from here
from voroskel.points.orient import orientation_signs
from voroskel.robust.creases import (
    WedgeFits,
    ball_sums,
    crease_frames,
    crease_strength,
    fit_wedges,
    pairs_within,
    pca_votes,
    wedge_fits,
)
from voroskel.robust.linalg import sym3_eigenvalues
from voroskel.robust.noise import quadric_residuals

_MESH = CreaseParams()
_NO_FACES = np.zeros((0, 3), dtype=np.int64)


@dataclass(frozen=True)
class PointNoise:
    """Noise level and scale of a cloud (:func:`point_noise`).

    Attributes
    ----------
    sigma : float
        Noise along the normal (cloud units).
    h : float
        Median nearest-neighbour spacing as measured.
    h_c : float
        The same with the noise's share removed.
    """

    sigma: float
    h: float
    h_c: float


@dataclass(frozen=True)
class PointCreases:
    """Sharp points of one cloud (see the module conventions); arrays per input point.

    Attributes
    ----------
    ridge, ravine : (n,) bool arrays
        Sharp points on convex and concave creases.
    strength : (n,) float array
        The crease measure m₂ (0 … 1).
    normals : (n, 3) float array
        Outward PCA unit normals (zero where a ball spans no plane).
    angle : (n,) float array
        Exterior crease angle (degrees) of each band point's wedge, 0 elsewhere.
    distance : (n,) float array
        Distance to the fitted crease line along the sheet (``h_c``; inf off the band).
    score : (n,) float array
        ``half_width / distance`` on the pieces the hysteresis keeps (at most
        ``max_score``), 0 elsewhere: ``ridge | ravine`` is ``score >= 1``, and a
        threshold ``x`` of it labels the points within ``half_width / x``.
    band : (n,) bool array
        ``strength > band_strength``.
    noise : PointNoise
    scale : float
        The radii's noise factor.
    timings : dict
        Seconds per step.
    """

    ridge: np.ndarray
    ravine: np.ndarray
    strength: np.ndarray
    normals: np.ndarray
    angle: np.ndarray
    distance: np.ndarray
    score: np.ndarray
    band: np.ndarray
    noise: PointNoise
    scale: float
    timings: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def sharp(self) -> np.ndarray:
        """Ridge or ravine."""
        return self.ridge | self.ravine


def check_cloud(P: object, minimum: int = 10) -> np.ndarray:
    """``P`` as an (n, 3) float64 array, or an :class:`InputError` naming what is wrong."""
    A = np.asarray(P)
    if A.ndim != 2 or A.shape[1] != 3:
        raise InputError(f"points must be an (n, 3) array, got shape {A.shape}")
    if not np.issubdtype(A.dtype, np.number):
        raise InputError(f"points must be numbers, got dtype {A.dtype}")
    A = A.astype(np.float64, copy=False)
    if not np.isfinite(A).all():
        raise InputError("points must be finite (NaN or infinity found)")
    if len(A) < minimum:
        raise DegenerateInputError(f"{len(A)} points: at least {minimum} are needed")
    return A


def density_spacing(r_k: np.ndarray, k: int) -> float:
    """The edge length of the triangular lattice with the density of a sample whose
    points have their ``k``-th neighbour at ``r_k``: ``k`` points in ``π r_k²`` is an
    area ``π r_k² / k`` per point, which the lattice gives an edge ``sqrt(2 a / √3)``;
    the median over the points (0.95 on a unit triangular lattice with ``k = 12``,
    1.10 on a unit square grid, whose lattice equivalent is 1.07)."""
    r = r_k[np.isfinite(r_k) & (r_k > 0)]
    if len(r) == 0:
        return 0.0
    return float(np.median(r) * np.sqrt(2.0 * np.pi / (np.sqrt(3.0) * k)))


def nearest_neighbours(P: np.ndarray, tree: cKDTree, k: int = 9,
                       found: tuple[np.ndarray, np.ndarray] | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Each point's distance to its nearest other point and that point's index
    (coincident copies skipped; distance 0 for a point with more than ``k - 1``
    copies); ``found``: the ``(dist, index)`` of a ``k``-nearest query already made."""
    dist, nb = found if found is not None else tree.query(P, k=min(len(P), k))
    first = np.argmax(dist > 0, axis=1)
    rows = np.arange(len(P))
    return dist[rows, first], nb[rows, first]


def _pca_normals(X: np.ndarray, tree: cKDTree, w: np.ndarray, radius: float,
                 pairs: np.ndarray | None, collinear: float) -> tuple[np.ndarray, np.ndarray]:
    """Unoriented PCA normals and votes of :func:`voroskel.robust.creases.pca_votes`
    without triangles: balls that span no plane get a zero normal and no vote."""
    return pca_votes(X, _NO_FACES, w, np.zeros_like(X), tree, radius, pairs, collinear)


def same_side(normals: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Pairs whose outward normals face the same way (``n_i . n_j > 0``): the facing
    sheet of a thin wall, often within a ball of a few spacings on CAD parts (measured:
    walls 1.3 h thick on the PCED model 7038), is left out; either sheet of a crease up
    to 180 degrees stays in."""
    return np.einsum("ij,ij->i", normals[i], normals[j]) > 0


def _tangents(nrm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents orthogonal to each unit normal."""
    helper = np.where(np.abs(nrm[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    a = np.cross(nrm, helper)
    a /= np.maximum(row_norms(a), 1e-300)[:, None]
    return a, np.cross(nrm, a)


def cloud_noise(X: np.ndarray, tree: cKDTree, normals: np.ndarray, nearest: np.ndarray,
                p: PointCreaseParams) -> tuple[float, float]:
    """``sigma`` and ``h_c`` (both in units of the scale ``X`` is in) of a cloud whose
    outward normals are known (see :func:`point_noise`)."""
    centres = np.flatnonzero(np.any(normals != 0, axis=1) & (nearest >= 0))
    if len(centres) > p.noise_centres:
        pick = np.random.default_rng(0).choice(len(centres), size=p.noise_centres,
                                               replace=False)
        centres = centres[np.sort(pick)]
    k = len(centres)
    if k == 0:
        return 0.0, 1.0
    nrm = normals[centres]
    a, b = _tangents(nrm)
    # the spacing from the density of the neighbours' offsets in the tangent plane: the
    # noise along the normal, which lengthens the 3D distances, drops out
    kk = min(p.spacing_neighbors, len(X) - 1)
    _, nb = tree.query(X[centres], k=kk + 1)
    e = X[nb[:, 1:]] - X[centres][:, None, :]
    e -= np.einsum("ijk,ik->ij", e, nrm)[:, :, None] * nrm[:, None, :]
    h_c = density_spacing(np.sort(np.linalg.norm(e, axis=2), axis=1)[:, -1], kk)
    if not h_c > 0:
        return 0.0, 1.0
    sub = cKDTree(X[centres])
    scale, sigma = 1.0, 0.0
    for _ in range(p.noise_rounds):
        pairs = sub.sparse_distance_matrix(tree, p.noise_fit_radius * scale,
                                           output_type="ndarray")
        row, col = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
        keep = same_side(normals, centres[row], col)
        row, col = row[keep], col[keep]
        D = (X[col] - X[centres[row]]) / scale  # units of the scale: well-conditioned
        t = np.einsum("ij,ij->i", D, a[row])
        s = np.einsum("ij,ij->i", D, b[row])
        z = np.einsum("ij,ij->i", D, nrm[row])
        rss, count = quadric_residuals(row, t, s, z, k, None, 1e-9)
        ok = count >= p.noise_min_points
        if not ok.any():
            break
        dof = count[ok] - 6
        var = rss[ok] / dof * scale * scale
        k_dof = float(np.median(dof))
        # the quantile-th percentile of chi2_k / k: 2 P^-1(k/2, q) / k
        shrink = 2.0 * gammaincinv(k_dof / 2.0, p.noise_quantile / 100.0) / k_dof
        sigma = float(np.sqrt(np.percentile(var, p.noise_quantile) / shrink))
        scale = h_c
    return sigma, h_c


def _start(P: np.ndarray, p: PointCreaseParams
           ) -> tuple[float, np.ndarray, cKDTree, np.ndarray, np.ndarray]:
    """The median spacing ``h``, ``X = (P - centre) / h`` and its tree, the nearest
    neighbours, and outward PCA normals at ``pca_radius h``."""
    tree0 = cKDTree(P)
    kk = min(p.spacing_neighbors, len(P) - 1)
    knn = tree0.query(P, k=kk + 1)  # one query for the nearest and the density
    d, nearest = nearest_neighbours(P, tree0, found=knn)
    if not (d > 0).any():
        raise DegenerateInputError("all points coincide")
    h = density_spacing(knn[0][:, -1], kk)
    if not h > 0:
        h = float(np.median(d[d > 0]))
    nearest = np.where(d > 0, nearest, -1)
    X = (P - P.mean(axis=0)) / h
    tree = cKDTree(X, balanced_tree=False, compact_nodes=False)
    _, normals = _pca_normals(X, tree, np.ones(len(X)), p.pca_radius, None, p.collinear)
    return h, X, tree, nearest, oriented_normals(X, normals, p.orient_neighbors)


def point_noise(P: object, params: PointCreaseParams | None = None) -> PointNoise:
    """Noise along the normal and the noise-corrected median spacing of a cloud.

    ``sigma``: the ``noise_quantile``-th percentile of ``RSS / (N - 6)`` of quadric fits
    (:func:`voroskel.robust.noise.quadric_residuals`) within ``noise_fit_radius`` over
    each centre's tangent plane (outward PCA normals; points of the facing sheet of a
    thin wall left out, :func:`same_side`), divided by the same percentile of
    ``χ²_k / k`` (pure noise gives back itself), as the mesh estimate does. ``h_c``: the
    median length of each point's nearest-neighbour offset projected on its tangent
    plane, free of the noise along the normal. The second round fits at ``h_c``.

    Parameters
    ----------
    P : (n, 3) array
    params : PointCreaseParams, optional

    Returns
    -------
    PointNoise
    """
    p = params or PointCreaseParams()
    h, X, tree, nearest, normals = _start(check_cloud(P), p)
    sigma, h_c = cloud_noise(X, tree, normals, nearest, p)
    return PointNoise(sigma=sigma * h, h=h, h_c=h_c * h)


def oriented_normals(X: np.ndarray, normals: np.ndarray, neighbors: int) -> np.ndarray:
    """``normals`` flipped to point outward: seeded on the convex hull (each hull point's
    normal on the side of its facets' outward normals), propagated by
    :func:`voroskel.points.orient.orientation_signs` (Hoppe's tree, the edge rule)."""
    n = len(X)
    on_hull = np.zeros(n, dtype=bool)
    N = normals.copy()
    try:
        hull = ConvexHull(X)
    except (QhullError, ValueError):  # flat or degenerate clouds: no hull, extreme seeds
        hull = None
    if hull is not None:
        out = np.zeros((n, 3))
        for c in range(3):
            for k in range(hull.simplices.shape[1]):
                out[:, c] += np.bincount(hull.simplices[:, k], hull.equations[:, c],
                                         minlength=n)
        on_hull[hull.vertices] = True
        flip = on_hull & (np.einsum("ij,ij->i", N, out) < 0)
        N[flip] *= -1.0
        on_hull &= np.any(N != 0, axis=1)
    signs, _ = orientation_signs(X, N, on_hull, neighbors=neighbors, rule="edge")
    return N * signs[:, None]


def detect_point_creases(points: object, params: PointCreaseParams | None = None
                         ) -> PointCreases:
    """Sharp points of a cloud, typed ridge or ravine (see the module's method).

    Parameters
    ----------
    points : (n, 3) array
        Positions only, n >= 10.
    params : PointCreaseParams, optional

    Returns
    -------
    PointCreases
        Timings (s) under ``"orientation"`` (spacing, first normals, their orientation),
        ``"noise"``, ``"normals"``, ``"voting"``, ``"wedge"``, ``"labels"``.

    Raises
    ------
    InputError
        Not an (n, 3) array of finite numbers, or too few distinct points.
    """
    p = params or PointCreaseParams()
    P = check_cloud(points)
    laps: dict[str, float] = {}
    t0 = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t0
        now = time.perf_counter()
        laps[name] = now - t0
        t0 = now

    n = len(P)
    h, X, tree, nearest, first = _start(P, p)
    lap("orientation")
    sigma, h_c = cloud_noise(X, tree, first, nearest, p)  # in h
    noise = PointNoise(sigma=sigma * h, h=h, h_c=h_c * h)
    X = X / h_c  # units of h_c from here on
    tree = cKDTree(X, balanced_tree=False, compact_nodes=False)
    scale = float(min(1.0 + p.noise_gain * sigma / h_c, p.max_scale))
    if p.density_neighbors > 0:
        dk, _ = tree.query(X, k=min(n, p.density_neighbors + 1))
        area = dk[:, -1] ** 2
        w = area / max(float(np.median(area)), 1e-300)
    else:
        w = np.ones(n)
    lap("noise")
    r_pca, r_vote = p.pca_radius * scale, p.vote_radius * scale
    wide = max(r_pca, r_vote)
    pairs = tree.query_pairs(wide, output_type="ndarray")

    def ball(radius: float) -> np.ndarray:
        return pairs if radius == wide else pairs_within(X, pairs, radius)

    votes, normals = _pca_normals(X, tree, w, r_pca, ball(r_pca), p.collinear)
    # the side of the first, oriented normals (the same line at another radius)
    normals *= np.where(np.einsum("ij,ij->i", normals, first) < 0, -1.0, 1.0)[:, None]
    lap("normals")
    vp = ball(r_vote)
    vp = vp[same_side(normals, vp[:, 0], vp[:, 1])]
    sums = ball_sums(tree, r_vote, np.concatenate([votes, w[:, None] * normals], axis=1), vp)
    C, mean_normal = sums[:, :6], sums[:, 6:]
    strength = crease_strength(C)
    band = strength > p.band_strength
    bidx = np.flatnonzero(band)
    frame = crease_frames(C[bidx], mean_normal[bidx], normals[bidx])
    lap("voting")
    cp = dataclasses.replace(_MESH, fit_radius=p.fit_radius * scale,
                             offset_range=p.offset_range * scale, offset_step=p.offset_step,
                             ridge=p.ridge)
    fits = _wedge_fits(X, frame, w, tree, bidx, normals, cp)
    lap("wedge")
    slope = np.zeros(n)
    slope[bidx] = fits.slope
    distance = np.full(n, np.inf)
    distance[bidx] = np.abs(fits.offset) * np.sqrt(1.0 + fits.slope**2)
    few = fits.count < p.min_fit_points  # nothing to test: on the crease, as the band says
    distance[bidx[few]] = 0.0
    support = np.zeros(n, dtype=bool)
    support[bidx] = few | ((fits.rss_wedge < fits.rss_quadric)
                           & (fits.rss_quadric > p.planar_rss * fits.weight))
    kept = _hysteresis(X, support & (distance <= p.half_width), support, strength, p)
    # the other points take their distance to the crease lines of the sharp points near
    # them where that is smaller: corners and junctions (more than two sheets, no wedge
    # of their own; a cube's corner has no band, m2 = 0) and single misses along a crease
    offset = np.zeros(n)
    offset[bidx] = fits.offset
    full = np.zeros((n, 3, 3))
    full[bidx] = frame
    source = kept & (distance <= p.half_width)
    lam = np.maximum(sym3_eigenvalues(C), 0.0)
    # a third normal in the ball (lambda0 above the band's floor): a corner's wedges
    # follow the wrong one of its creases
    corner = lam[:, 0] > p.band_strength * np.maximum(lam.sum(axis=1), 1e-300)
    ext = _line_distance(X, full, offset, slope, source, ~source & corner,
                         p.link_radius * 1.25)
    # an extrapolated line is less sure than a point's own fit: its distance counts double
    ext *= 2.0
    closer = ext < np.where(kept, distance, np.inf)
    distance[closer] = ext[closer]
    kept |= closer
    # the score: half-width over distance on the kept pieces, so that sharp = score >= 1
    score = np.zeros(n)
    score[kept] = p.half_width / np.maximum(distance[kept], p.half_width / p.max_score)
    sharp = score >= 1.0
    angle = np.zeros(n)
    angle[bidx] = np.degrees(2.0 * np.arctan(np.abs(fits.slope)))
    # types: the slope averaged over the sharp neighbours (and the point itself)
    convex = np.zeros(n, dtype=bool)
    convex[sharp] = _neighbour_mean(X, sharp, slope, p.link_radius) < 0
    lap("labels")
    return PointCreases(ridge=sharp & convex, ravine=sharp & ~convex, strength=strength,
                        normals=normals, angle=angle, distance=distance, score=score,
                        band=band,
                        noise=noise, scale=scale, timings=laps)


def _wedge_fits(X: np.ndarray, frame: np.ndarray, w: np.ndarray, tree: cKDTree,
                centres: np.ndarray, normals: np.ndarray, params: CreaseParams) -> WedgeFits:
    """:func:`voroskel.robust.creases.wedge_fits` over the points on the centre's side
    (:func:`same_side`; the fit itself is :func:`voroskel.robust.creases.fit_wedges`)."""
    k = len(centres)
    if k == 0:
        return wedge_fits(X, frame, w, tree, centres, params)
    pairs = cKDTree(X[centres]).sparse_distance_matrix(tree, params.fit_radius,
                                                       output_type="ndarray")
    row, col = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    keep = same_side(normals, centres[row], col)
    row, col = row[keep], col[keep]
    d = X[col] - X[centres[row]]
    s, t, z = (np.einsum("ij,ij->i", d, frame[row, :, c]) for c in range(3))
    return fit_wedges(row, t, s, z, w[col], k, params)


def _hysteresis(X: np.ndarray, sharp: np.ndarray, support: np.ndarray,
                strength: np.ndarray, p: PointCreaseParams) -> np.ndarray:
    """The points of ``support`` (the band points whose wedge is a crease, ``sharp``
    among them; linked within ``link_radius``) in pieces that reach ``seed_strength`` and
    hold at least ``min_points`` sharp points. Linked through the support, as the mesh
    method's hysteresis runs through its band: the sharp points alone are too sparse
    along a crease on irregular samples (a strip one spacing wide)."""
    idx = np.flatnonzero(support)
    k = len(idx)
    if k == 0:
        return np.zeros(len(X), dtype=bool)
    pairs = cKDTree(X[idx]).query_pairs(p.link_radius, output_type="ndarray")
    A = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(k, k))
    _, label = connected_components(A, directed=False)
    count = np.bincount(label, sharp[idx].astype(float))
    seeded = np.zeros(len(count), dtype=bool)
    seeded[label[strength[idx] > p.seed_strength]] = True
    out = np.zeros(len(X), dtype=bool)
    out[idx[seeded[label] & (count[label] >= p.min_points)]] = True
    return out


def _line_distance(X: np.ndarray, frame: np.ndarray, offset: np.ndarray, slope: np.ndarray,
                   source: np.ndarray, target: np.ndarray, radius: float) -> np.ndarray:
    """Distance of each ``target`` point to the nearest fitted crease line of the
    ``source`` points within ``radius`` (inf where none; only at the targets).

    The line of a source point runs along its frame's first column through its crease
    point: the offset ``δ`` across, lowered by the wedge slope to the sheet the point lies
    on (``-sign(δ) c2 δ`` along the normal).
    """
    out = np.full(len(X), np.inf)
    src, tgt = np.flatnonzero(source), np.flatnonzero(target)
    if len(src) == 0 or len(tgt) == 0:
        return out
    pairs = cKDTree(X[tgt]).sparse_distance_matrix(cKDTree(X[src]), radius,
                                                   output_type="ndarray")
    a, b = tgt[pairs["i"]], src[pairs["j"]]
    d = offset[b]
    c = X[b] + d[:, None] * (frame[b, :, 1] - (np.sign(d) * slope[b])[:, None] * frame[b, :, 2])
    v = X[a] - c
    u = frame[b, :, 0]
    v -= np.einsum("ij,ij->i", v, u)[:, None] * u
    dist = row_norms(v)
    np.minimum.at(out, a, dist)
    return out


def _neighbour_mean(X: np.ndarray, mask: np.ndarray, x: np.ndarray, radius: float
                    ) -> np.ndarray:
    """Mean of ``x`` over the points of ``mask`` within ``radius`` of each (itself
    included), at the points of ``mask``."""
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return np.zeros(0)
    pairs = cKDTree(X[idx]).query_pairs(radius, output_type="ndarray")
    k = len(idx)
    A = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(k, k))
    v = x[idx]
    deg = A @ np.ones(k) + A.T @ np.ones(k) + 1.0
    return (A @ v + A.T @ v + v) / deg


__all__ = ["PointCreaseParams", "PointCreases", "PointNoise", "check_cloud", "cloud_noise",
           "detect_point_creases", "nearest_neighbours", "oriented_normals", "point_noise",
           "same_side"]
