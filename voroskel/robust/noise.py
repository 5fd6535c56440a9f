"""The noise level and the edge-length scale of a mesh, estimated from the mesh alone.

Conventions
-----------
* **Noise model**: the mesh samples a piecewise smooth surface, each vertex displaced
  by independent Gaussian noise of standard deviation ``sigma`` per coordinate
  (isotropic, mesh units). Nothing but the mesh is known: no clean copy, no scan
  parameters.
* **sigma** is measured along the surface normal, where noise and surface cannot
  trade places: around a centre vertex the vertices within :data:`FIT_RADIUS` ``h``
  are expressed as heights ``z`` over the tangent plane of the centre's area-weighted
  normal, and a full quadric ``z = c0 + c1 t + c2 t² + c3 s² + c4 s + c5 s t`` is
  fitted by unweighted least squares. ``RSS / (N - 6)`` (``N`` points, 6 terms)
  estimates the variance of the normal noise component, which is ``sigma²`` for
  isotropic noise, plus the model error where the quadric cannot follow the surface
  (creases, corners, tight curvature), which only adds. The :data:`QUANTILE`-th
  percentile over the centres ignores those; as that percentile of a ``χ²_k / k``
  variable lies below 1, it is divided by the ``χ²_k`` quantile (``k`` the median
  number of degrees of freedom), so that pure noise gives back ``sigma``.
* **h** is the mean edge length as measured. Noise lengthens edges: it adds
  ``6 sigma²`` (two end points, three coordinates) to the expected squared length, so
  the noise-corrected scale is ``h_c = mean sqrt(max(L² - 6 sigma², L² / 9))``, an
  estimate of the clean mesh's mean edge length (the floor keeps a third of every
  edge, so an overestimated ``sigma`` cannot collapse it). Detectors state their
  radii in ``h_c``, so that they do not grow with the noise.
* The fit radius is a multiple of the scale, which ``sigma`` corrects: the estimate
  runs once at ``FIT_RADIUS h`` and once more at ``FIT_RADIUS h_c``
  (:data:`ROUNDS`).
* At most :data:`MAX_CENTRES` vertices, drawn with a fixed seed, serve as centres (the
  fits still use every vertex), so the cost is bounded and the result deterministic;
  a percentile of 10,000 fits is as good as one of all of them (measured on the
  comparison shapes: ``sigma`` within 1 % of the all-vertex estimate).

Measured on the comparison shapes (lens, twin spheroids, stepped block regular and
uneven, mechpart, fandisk; Gaussian noise of 0.1-1 % of the bounding-box diagonal):
``sigma`` within 0.86-1.2 of the true one, ``h_c`` within 0.84-1.17 of the clean mean
edge length (the measured ``h`` is up to 1.8 times it at 1 %).

Examples
--------
>>> from voroskel.datasets import shapes
>>> from voroskel.mesh.topology import edge_topology
>>> V, F = shapes.icosphere(4)
>>> edges = edge_topology(F, len(V)).edges
>>> clean = estimate_noise(V, F, edges)
>>> bool(clean.sigma < 0.01 * clean.h)
True
>>> rng = np.random.default_rng(0)
>>> noisy = estimate_noise(V + rng.normal(scale=0.2 * clean.h, size=V.shape), F, edges)
>>> bool(abs(noisy.sigma / (0.2 * clean.h) - 1) < 0.2), bool(abs(noisy.h_c / clean.h - 1) < 0.1)
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import gammaincinv

from voroskel._native import kernels
from voroskel.mesh.orientation import row_norms, vertex_normals

#: Quadric fit radius, in edge lengths: about two rings, enough points (≈ 11) for six
#: terms, small enough that curvature barely shows.
FIT_RADIUS = 1.75
#: Percentile of the per-centre variances: a low one skips creases and corners.
QUANTILE = 25.0
#: Fits with fewer points (3 degrees of freedom) are too noisy to use.
MIN_POINTS = 9
#: Estimation rounds: the second uses the fit radius of the corrected scale.
ROUNDS = 2
#: Largest number of fit centres (a fixed-seed sample beyond it).
MAX_CENTRES = 10_000
#: Seed of that sample.
SEED = 0
#: Relative Tikhonov term of the 6 × 6 normal equations (degenerate neighbourhoods).
RIDGE = 1e-9


@dataclass(frozen=True)
class NoiseEstimate:
    """Noise level and scales of a mesh (see the module conventions).

    Attributes
    ----------
    sigma : float
        Estimated noise standard deviation per coordinate, mesh units.
    h : float
        Mean edge length as measured (noise included), mesh units.
    h_c : float
        Noise-corrected mean edge length, mesh units: the scale to state radii in;
        ``sigma / h_c`` is the noise relative to the clean edge length.
    """

    sigma: float
    h: float
    h_c: float


def estimate_noise(V: np.ndarray, F: np.ndarray, edges: np.ndarray) -> NoiseEstimate:
    """Estimate the noise level and the noise-corrected edge length of a mesh.

    Parameters
    ----------
    V : (n, 3) float array
    F : (f, 3) int array
        Triangles, consistently oriented (the sign of the normals does not matter).
    edges : (m, 2) int array
        The unique edges of the mesh.

    Returns
    -------
    NoiseEstimate
        Deterministic for a given mesh.
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    edges = np.asarray(edges, dtype=np.int64)
    D = V[edges[:, 1]] - V[edges[:, 0]]
    L2 = np.einsum("ij,ij->i", D, D)
    h = float(np.sqrt(L2).mean()) if len(L2) else 0.0
    if h == 0.0:
        return NoiseEstimate(0.0, h, h)
    normals = vertex_normals(V, F)
    centres = _centres(normals)
    tree = cKDTree(V, balanced_tree=False, compact_nodes=False)  # faster to build, same answers
    frames = _tangent_frames(normals[centres])
    scale, sigma = h, 0.0
    for _ in range(ROUNDS):
        sigma = _sigma(V, tree, centres, frames, scale)
        scale = corrected_scale(L2, sigma)
    return NoiseEstimate(sigma=sigma, h=h, h_c=scale)


def corrected_scale(L2: np.ndarray, sigma: float) -> float:
    """The noise-corrected mean edge length ``mean sqrt(max(L² - 6 sigma², L² / 9))``.

    Parameters
    ----------
    L2 : (m,) float array
        Squared edge lengths.
    sigma : float
        Noise standard deviation per coordinate.

    Returns
    -------
    float
    """
    return float(np.mean(np.sqrt(np.maximum(L2 - 6.0 * sigma * sigma, L2 / 9.0))))


def _centres(normals: np.ndarray) -> np.ndarray:
    """Indices of the fit centres: vertices with a normal, at most MAX_CENTRES, sorted."""
    ok = np.flatnonzero(np.any(normals != 0.0, axis=1))  # unreferenced vertices have none
    if len(ok) <= MAX_CENTRES:
        return ok
    pick = np.random.default_rng(SEED).choice(len(ok), size=MAX_CENTRES, replace=False)
    return ok[np.sort(pick)]


def _tangent_frames(normals: np.ndarray) -> np.ndarray:
    """(k, 3, 3) frames, rows: two tangent directions and the normal."""
    helper = np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    a = np.cross(normals, helper)
    a /= row_norms(a)[:, None]
    return np.stack([a, np.cross(normals, a), normals], axis=1)


def _sigma(V: np.ndarray, tree: cKDTree, centres: np.ndarray, frames: np.ndarray,
           scale: float) -> float:
    """The noise level from the quadric fits around ``centres`` at ``FIT_RADIUS scale``."""
    k = len(centres)
    pairs = cKDTree(V[centres]).sparse_distance_matrix(tree, FIT_RADIUS * scale,
                                                       output_type="ndarray")
    row, col = pairs["i"], pairs["j"]
    # heights and tangent coordinates in units of the scale: well-conditioned moments
    d = (V[col] - V[centres[row]]) / scale
    t, s, z = (np.einsum("ij,ij->i", d, frames[row, c]) for c in range(3))
    rss, count = quadric_residuals(row, t, s, z, k)
    ok = count >= MIN_POINTS
    if not ok.any():
        return 0.0
    dof = count[ok] - 6
    variance = rss[ok] / dof * scale * scale
    k_dof = float(np.median(dof))
    # the QUANTILE-th percentile of chi2_k / k: 2 P^-1(k/2, q) / k
    shrink = 2.0 * gammaincinv(k_dof / 2.0, QUANTILE / 100.0) / k_dof
    return float(np.sqrt(np.percentile(variance, QUANTILE) / shrink))


def quadric_residuals(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray,
                      k: int, weight: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Residual sums of squares of per-centre least-squares quadrics ``z(t, s)``.

    Parameters
    ----------
    row : (p,) int array
        The centre (0 .. k-1) each point belongs to.
    t, s, z : (p,) float arrays
        Tangent coordinates and height of each point over its centre's tangent plane.
    k : int
        Number of centres.
    weight : (p,) float array, optional
        Point weights (default 1).

    Returns
    -------
    rss : (k,) float array
        Weighted residual sum of squares of ``z = c0 + c1 t + c2 t² + c3 s² + c4 s +
        c5 s t`` (0 for centres without points).
    count : (k,) int array
        Points per centre.
    """
    w = np.ones_like(t) if weight is None else weight
    if kernels.AVAILABLE:  # the same sums in one pass over the points
        G, rhs, zz, count = kernels.quadric_sums(row, t, s, z, w, k)
    else:
        G, rhs, zz, count = _quadric_sums(row, t, s, z, w, k)
    trace = np.trace(G, axis1=1, axis2=2) / 6.0
    G += (RIDGE * np.maximum(trace, 1e-300))[:, None, None] * np.eye(6)
    c = np.linalg.solve(G, rhs[..., None])[..., 0]
    rss = np.maximum(zz - np.einsum("ka,ka->k", c, rhs), 0.0)
    return rss, count


def _quadric_sums(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray,
                  w: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
    """The sums of :func:`quadric_residuals` by numpy bincounts (the reference of
    ``voroskel._native.kernels.quadric_sums``, which documents them)."""
    basis = (np.ones_like(t), t, t * t, s * s, s, s * t)
    G = np.empty((k, 6, 6))
    for a in range(6):
        wa = w * basis[a]
        for b in range(a, 6):
            G[:, a, b] = G[:, b, a] = np.bincount(row, wa * basis[b], minlength=k)
    rhs = np.stack([np.bincount(row, w * f * z, minlength=k) for f in basis], axis=1)
    zz = np.bincount(row, w * z * z, minlength=k)
    return G, rhs, zz, np.bincount(row, minlength=k)
