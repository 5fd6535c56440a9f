"""Principal curvatures (libigl) and their derivatives along their own directions.

Conventions
-----------
* ``k_max >= k_min`` per vertex; curvature is **positive where the surface bends away
  from its outward normal** (a sphere of radius r has ``k = 1/r``), which is what
  ``igl.principal_curvature`` returns on an outward-oriented mesh (checked in the
  tests against a sphere and a torus).
* ``d_max``, ``d_min`` are unit principal directions; their sign is arbitrary (a
  direction field has no orientation), so any quantity that depends on it, like the
  derivatives below, changes sign with it.
* ``e_max = dk_max/ds`` along ``d_max`` and ``e_min = dk_min/ds`` along ``d_min``
  (Ohtake, Belyaev, Seidel 2004; Yoshizawa, Belyaev, Seidel 2005), estimated by
  fitting a quadratic polynomial to the curvature field over the ``rings``-ring
  neighbourhood in the tangent plane ``(d_max, d_min)`` of each vertex.
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np

from voroskel.baselines.common import ring_pairs
from voroskel.mesh.adjacency import Topology

#: libigl's own default neighbourhood (a 5-ring of vertices for the quadric fit).
DEFAULT_RADIUS = 5
#: Neighbourhood of the polynomial fit of the curvature field (a 2-ring).
DEFAULT_DERIVATIVE_RINGS = 2


@dataclass
class Curvature:
    """Per-vertex principal curvatures, directions and (optionally) their derivatives.

    Attributes
    ----------
    k_max, k_min : (n,) float arrays
    d_max, d_min : (n, 3) float arrays
        Unit principal directions (arbitrary sign).
    bad : (n,) bool array
        Vertices where libigl's fit failed or a value is not finite.
    e_max, e_min : (n,) float arrays or None
        Derivatives of ``k_max`` along ``d_max`` and ``k_min`` along ``d_min``
        (:func:`curvature_derivatives`); NaN where the fit is undetermined.
    """

    k_max: np.ndarray
    k_min: np.ndarray
    d_max: np.ndarray
    d_min: np.ndarray
    bad: np.ndarray
    e_max: np.ndarray | None = None
    e_min: np.ndarray | None = None


def principal_curvatures(V: np.ndarray, F: np.ndarray,
                         radius: int = DEFAULT_RADIUS) -> Curvature:
    """Principal curvatures and directions by ``igl.principal_curvature``.

    Parameters
    ----------
    V : (n, 3) float array
    F : (f, 3) int array
        Outward-oriented triangles.
    radius : int
        libigl's neighbourhood size (rings of vertices).
    """
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    d1, d2, k1, k2, bad_list = igl.principal_curvature(V, F, radius=radius)
    d1, d2, k1, k2 = (np.array(x, dtype=np.float64) for x in (d1, d2, k1, k2))
    # keep k_max >= k_min even if the library ever returned them the other way round
    swap = k1 < k2
    k1[swap], k2[swap] = k2[swap], k1[swap].copy()
    d1[swap], d2[swap] = d2[swap], d1[swap].copy()
    bad = np.zeros(len(V), dtype=bool)
    bad[np.asarray(bad_list, dtype=np.int64)] = True
    bad |= ~(np.isfinite(k1) & np.isfinite(k2) & np.isfinite(d1).all(1) & np.isfinite(d2).all(1))
    for d in (d1, d2):
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        d /= np.where(norm > 0, norm, 1.0)
    return Curvature(k_max=k1, k_min=k2, d_max=d1, d_min=d2, bad=bad)


def curvature_derivatives(mesh: Topology, curv: Curvature,
                          rings: int = DEFAULT_DERIVATIVE_RINGS) -> Curvature:
    """Fill ``curv.e_max`` and ``curv.e_min`` by local quadratic fits (returns ``curv``).

    At vertex ``i`` with tangent coordinates ``u = (p - p_i) . d_max``,
    ``v = (p - p_i) . d_min``, the model
    ``k(p) - k(p_i) = g_u u + g_v v + h_uu u²/2 + h_uv u v + h_vv v²/2``
    is fitted by least squares to the neighbours' values of ``k_max`` and of
    ``k_min``; then ``e_max = g_u`` of the first fit and ``e_min = g_v`` of the
    second. The quadratic terms keep the gradient at the centre unbiased where the
    field is curved (at the crest itself); vertices flagged ``bad`` neither give nor
    get values.
    """
    V = mesh.V
    n = len(V)
    rows, cols = ring_pairs(mesh.ev, n, rings)
    use = ~curv.bad[cols] & ~curv.bad[rows]
    rows, cols = rows[use], cols[use]
    dp = V[cols] - V[rows]
    # local length scale, so the normal equations are well conditioned at any size
    scale = np.sqrt(np.bincount(rows, (dp**2).sum(1), n) / np.maximum(np.bincount(rows, None, n),
                                                                       1))
    scale = np.where(scale > 0, scale, 1.0)
    u = (dp * curv.d_max[rows]).sum(1) / scale[rows]
    v = (dp * curv.d_min[rows]).sum(1) / scale[rows]
    phi = np.stack([u, v, 0.5 * u * u, u * v, 0.5 * v * v], axis=1)  # (p, 5)
    rhs = np.stack([curv.k_max[cols] - curv.k_max[rows],
                    curv.k_min[cols] - curv.k_min[rows]], axis=1)  # (p, 2)
    M = np.zeros((n, 25))
    b = np.zeros((n, 10))
    outer = (phi[:, :, None] * phi[:, None, :]).reshape(-1, 25)
    proj = (phi[:, :, None] * rhs[:, None, :]).reshape(-1, 10)
    for c in range(25):  # 25 + 10 bincounts over all pairs: vectorized over vertices
        M[:, c] = np.bincount(rows, outer[:, c], n)
    for c in range(10):
        b[:, c] = np.bincount(rows, proj[:, c], n)
    M = M.reshape(n, 5, 5)
    b = b.reshape(n, 5, 2)
    count = np.bincount(rows, None, n)
    ok = (count >= 5) & ~curv.bad
    tr = np.trace(M, axis1=1, axis2=2)
    M = M + (1e-9 * np.maximum(tr, 1e-30))[:, None, None] * np.eye(5)
    sol = np.full((n, 5, 2), np.nan)
    sol[ok] = np.linalg.solve(M[ok], b[ok])
    curv.e_max = sol[:, 0, 0] / scale
    curv.e_min = sol[:, 1, 1] / scale
    return curv
