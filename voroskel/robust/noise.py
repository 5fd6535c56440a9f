"""The noise level and the edge-length scale of a mesh, estimated from the mesh alone.

Conventions
-----------
* **Noise model**: the mesh samples a piecewise smooth surface, each vertex displaced
  by independent Gaussian noise of standard deviation ``sigma`` per coordinate
  (isotropic, mesh units). Nothing but the mesh is known: no clean copy, no scan
  parameters.
* **Parameters**: :class:`voroskel.params.NoiseParams` (named in ``code`` below).
* **sigma** is measured along the surface normal, where noise and surface cannot
  trade places: around a centre vertex the vertices within ``fit_radius`` ``h``
  are expressed as heights ``z`` over the tangent plane of the centre's area-weighted
  normal, and a full quadric ``z = c0 + c1 t + c2 t² + c3 s² + c4 s + c5 s t`` is
  fitted by unweighted least squares. ``RSS / (N - 6)`` (``N`` points, 6 terms)
  estimates the variance of the normal noise component, which is ``sigma²`` for
  isotropic noise, plus the model error where the quadric cannot follow the surface
  (creases, corners, tight curvature), which only adds. The ``quantile``-th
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
  runs once at ``fit_radius h`` and again at ``fit_radius h_c``
  (``rounds`` in all).
* At most ``max_centres`` vertices, drawn with a fixed ``seed``, serve as centres (the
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
>>> from voroskel.mesh.adjacency import Topology
>>> V, F = shapes.icosphere(4)
>>> clean = estimate_noise(Topology.from_arrays(V, F))
>>> bool(clean.sigma < 0.01 * clean.h)
True
>>> rng = np.random.default_rng(0)
>>> Vn = V + rng.normal(scale=0.2 * clean.h, size=V.shape)
>>> noisy = estimate_noise(Topology.from_arrays(Vn, F))
>>> bool(abs(noisy.sigma / (0.2 * clean.h) - 1) < 0.2), bool(abs(noisy.h_c / clean.h - 1) < 0.1)
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import gammaincinv

from voroskel.mesh.orientation import row_norms
from voroskel.params import NoiseParams
from voroskel.robust.linalg import solve_spd

if TYPE_CHECKING:
    from voroskel.mesh.adjacency import Topology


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


def estimate_noise(mesh: Topology, params: NoiseParams | None = None) -> NoiseEstimate:
    """Estimate the noise level and the noise-corrected edge length of a mesh.

    Parameters
    ----------
    mesh : Topology
        Consistently oriented triangles (the sign of the normals does not matter).
    params : NoiseParams, optional
        Default: ``NoiseParams()``.

    Returns
    -------
    NoiseEstimate
        Deterministic for a given mesh and parameters.
    """
    p = params or NoiseParams()
    V = np.asarray(mesh.V, dtype=np.float64)
    L2 = mesh.edge_lengths**2
    h = float(mesh.edge_lengths.mean()) if len(L2) else 0.0
    if h == 0.0:
        return NoiseEstimate(0.0, h, h)
    normals = mesh.vertex_normals
    centres = _centres(normals, p.max_centres, p.seed)
    tree = cKDTree(V, balanced_tree=False, compact_nodes=False)  # faster to build, same answers
    frames = _tangent_frames(normals[centres])
    scale, sigma = h, 0.0
    for _ in range(p.rounds):
        sigma = _sigma(V, tree, centres, frames, scale, p)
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


def _centres(normals: np.ndarray, most: int, seed: int) -> np.ndarray:
    """Indices of the fit centres: vertices with a normal, at most ``most``, sorted."""
    ok = np.flatnonzero(np.any(normals != 0.0, axis=1))  # unreferenced vertices have none
    if len(ok) <= most:
        return ok
    pick = np.random.default_rng(seed).choice(len(ok), size=most, replace=False)
    return ok[np.sort(pick)]


def _tangent_frames(normals: np.ndarray) -> np.ndarray:
    """(k, 3, 3) frames, rows: two tangent directions and the normal."""
    helper = np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    a = np.cross(normals, helper)
    a /= row_norms(a)[:, None]
    return np.stack([a, np.cross(normals, a), normals], axis=1)


def _sigma(V: np.ndarray, tree: cKDTree, centres: np.ndarray, frames: np.ndarray,
           scale: float, p: NoiseParams) -> float:
    """The noise level from the quadric fits around ``centres`` at ``fit_radius scale``."""
    k = len(centres)
    pairs = cKDTree(V[centres]).sparse_distance_matrix(tree, p.fit_radius * scale,
                                                       output_type="ndarray")
    row, col = pairs["i"], pairs["j"]
    # heights and tangent coordinates in units of the scale: well-conditioned moments
    d = (V[col] - V[centres[row]]) / scale
    t, s, z = (np.einsum("ij,ij->i", d, frames[row, c]) for c in range(3))
    rss, count = quadric_residuals(row, t, s, z, k, None, p.ridge)
    ok = count >= p.min_points
    if not ok.any():
        return 0.0
    dof = count[ok] - 6
    variance = rss[ok] / dof * scale * scale
    k_dof = float(np.median(dof))
    # the quantile-th percentile of chi2_k / k: 2 P^-1(k/2, q) / k
    shrink = 2.0 * gammaincinv(k_dof / 2.0, p.quantile / 100.0) / k_dof
    return float(np.sqrt(np.percentile(variance, p.quantile) / shrink))


def quadric_residuals(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray,
                      k: int, weight: np.ndarray | None, ridge: float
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
    ridge : float
        Relative Tikhonov term: ``ridge`` times the mean diagonal of each system.

    Returns
    -------
    rss : (k,) float array
        Weighted residual sum of squares of ``z = c0 + c1 t + c2 t² + c3 s² + c4 s +
        c5 s t`` (0 for centres without points).
    count : (k,) int array
        Points per centre.
    """
    w = np.ones_like(t) if weight is None else weight
    basis = (np.ones_like(t), t, t * t, s * s, s, s * t)
    G = np.empty((6, 6, k))
    for a in range(6):
        wa = w * basis[a]
        for b in range(a, 6):
            G[a, b] = G[b, a] = np.bincount(row, wa * basis[b], minlength=k)
    rhs = np.stack([np.bincount(row, w * f * z, minlength=k) for f in basis])  # (6, k)
    zz = np.bincount(row, w * z * z, minlength=k)
    trace = np.einsum("aak->k", G) / 6.0
    c = solve_spd(G, rhs[:, None, :], ridge * np.maximum(trace, 1e-300))[:, 0]
    rss = np.maximum(zz - np.einsum("ak,ak->k", c, rhs), 0.0)
    return rss, np.bincount(row, minlength=k)
