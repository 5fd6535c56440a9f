"""Ridges and ravines by thresholding the principal curvatures.

Conventions
-----------
* A vertex is a **ridge vertex** when ``k_max`` is positive and at or above the
  ``percentile``-th percentile of ``k_max`` over all (good) vertices of the mesh; a
  **ravine vertex** when ``-k_min`` is positive and at or above the same percentile
  of ``-k_min``. Curvatures are libigl's (:mod:`voroskel.baselines.curvature`,
  positive = convex on an outward mesh).
* Ridge edges are the edges between two ridge vertices, ravine edges those between
  two ravine vertices. The result is a band rather than a line where the curvature
  stays high across the feature (a rounded edge); that is the method.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from voroskel.baselines.common import Detector, Features
from voroskel.baselines.curvature import DEFAULT_RADIUS, Curvature, principal_curvatures
from voroskel.mesh.adjacency import Topology

#: Default percentile: the top 10 % of vertices by curvature, chosen a priori.
DEFAULT_PERCENTILE = 90.0


def detect(V: np.ndarray, F: np.ndarray, percentile: float = DEFAULT_PERCENTILE,
           radius: int = DEFAULT_RADIUS, curvature: Curvature | None = None) -> Features:
    """Edges between vertices of high ``k_max`` (ridges) or high ``-k_min`` (ravines).

    Parameters
    ----------
    V : (n, 3) float array
    F : (f, 3) int array
        Outward-oriented triangles.
    percentile : float
        In percent, ``[0, 100]``.
    radius : int
        Neighbourhood (rings) of libigl's curvature fit.
    curvature : Curvature, optional
        Precomputed curvatures of this mesh (to sweep thresholds cheaply).

    Returns
    -------
    Features
        On the input mesh; ``params`` holds the curvature thresholds used.
    """
    t0 = time.perf_counter()
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    curv = curvature if curvature is not None else principal_curvatures(V, F, radius)
    t1 = time.perf_counter()
    edges = Topology.from_arrays(V, F).ev
    out = select(V, edges, curv, percentile)
    out.params["radius"] = radius
    out.timings.update(curvature=t1 - t0, total=time.perf_counter() - t0)
    return out


def select(V: np.ndarray, edges: np.ndarray, curv: Curvature, percentile: float) -> Features:
    """Features for one percentile from precomputed curvatures."""
    ridge, ravine, t_ridge, t_ravine = masks(edges, curv, percentile)
    return Features.from_masks("curvature_threshold", V, edges, ridge, ravine,
                               params={"percentile": float(percentile),
                                       "k_max_threshold": t_ridge,
                                       "minus_k_min_threshold": t_ravine})


def masks(edges: np.ndarray, curv: Curvature, percentile: float
          ) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Ridge and ravine edge masks for one percentile, and the curvature thresholds."""
    good = ~curv.bad
    t_ridge = float(np.percentile(curv.k_max[good], percentile)) if good.any() else np.inf
    t_ravine = float(np.percentile(-curv.k_min[good], percentile)) if good.any() else np.inf
    ridge_v = good & (curv.k_max > 0) & (curv.k_max >= t_ridge)
    ravine_v = good & (curv.k_min < 0) & (-curv.k_min >= t_ravine)
    ridge = ridge_v[edges[:, 0]] & ridge_v[edges[:, 1]]
    ravine = ravine_v[edges[:, 0]] & ravine_v[edges[:, 1]]
    return ridge, ravine, t_ridge, t_ravine


@dataclass
class CurvatureThresholdDetector:
    """Principal curvatures of one mesh; thresholds are applied by :meth:`masks`."""

    V: np.ndarray
    edges: np.ndarray
    curvature: Curvature
    seconds: float

    def masks(self, percentile: float = DEFAULT_PERCENTILE) -> tuple[np.ndarray, np.ndarray]:
        """Ridge and ravine edge masks at one percentile."""
        return masks(self.edges, self.curvature, percentile)[:2]

    def select(self, percentile: float = DEFAULT_PERCENTILE) -> Features:
        """The features at one percentile."""
        out = select(self.V, self.edges, self.curvature, percentile)
        out.timings["curvature"] = self.seconds
        return out


def prepare(mesh: Topology, radius: int = DEFAULT_RADIUS) -> CurvatureThresholdDetector:
    """Curvatures and edges of ``mesh``, for any number of percentiles."""
    t0 = time.perf_counter()
    curv = principal_curvatures(mesh.V, mesh.F, radius)
    return CurvatureThresholdDetector(mesh.V, mesh.ev, curv, time.perf_counter() - t0)


#: The registry record (:data:`voroskel.baselines.DETECTORS`).
DETECTOR = Detector(
    name="curvature_threshold", label="curvature threshold", prepare=prepare,
    threshold_name="percentile", default=DEFAULT_PERCENTILE,
    sweep=(50.0, 60.0, 70.0, 75.0, 80.0, 85.0, 90.0, 92.5, 95.0, 97.5, 99.0),
    summary=f"k_max (-k_min) ≥ its {DEFAULT_PERCENTILE:g}th percentile, both edge ends "
    f"(libigl curvature, {DEFAULT_RADIUS}-ring)", params={"radius": DEFAULT_RADIUS})
