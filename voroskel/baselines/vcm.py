"""Sharp edges by the Voronoi covariance measure (Mérigot, Ovsjanikov, Guibas 2011), on
the mesh vertices: our own implementation (:mod:`voroskel.baselines.covariance`) of what
CGAL's ``compute_vcm`` and ``vcm_is_on_feature_edge`` compute, not CGAL itself.

Conventions
-----------
* The vertices are the samples. Each one's VCM is the covariance tensor of its Voronoi
  cell cut by the ball of radius ``R`` (the offset radius), summed over the vertices
  within ``r`` (the convolution radius), both in units of ``h``, the mean edge length
  of the mesh (:mod:`voroskel.baselines.covariance`; the mesh connectivity plays no part here).
* A vertex is a **feature vertex** when ``λ1 / (λ0 + λ1 + λ2) >= threshold``
  (eigenvalues increasing; CGAL's test, inclusive), and a **feature edge** is a mesh
  edge (of the shared :class:`voroskel.mesh.adjacency.Topology`) whose two ends are feature
  vertices.
* **Ridge or ravine** (CGAL does not say): the VCM normal of a vertex (eigenvector of
  ``λ2``) is turned to agree with its area-weighted mesh normal (outward on an outward
  mesh). The vertex's **height** is the mean of ``(x_k - x_i) · n_i / R`` over the
  vertices ``k`` of its 2-ring: negative when its neighbourhood lies below its tangent
  plane (convex), positive when above (concave). A feature edge is a ridge when the sum
  of its ends' heights is negative, otherwise a ravine. Only the sign counts: the rule
  is unchanged by scaling, and a topological ring never reaches across a thin wall to
  the other side, as a ball of radius ``R`` would.
* The measure reads the shape of the Voronoi cells, so it expects a roughly even
  sampling: where long thin triangles (edges longer than ``R`` beside edges of
  ``h/2``) stretch the cells along the surface, ``λ1`` grows and flat parts reach the
  threshold too. The feature vertices form a band about ``R`` wide across a crease,
  not a line.

Defaults (a priori, from CGAL)
------------------------------
CGAL's ``edges_example.cpp`` runs ``compute_vcm`` on its ``data/fandisk.off`` with
``R = 0.2``, ``r = 0.1`` and ``vcm_is_on_feature_edge`` with threshold ``0.16``. That
file is Hoppe's fandisk. We could not open CGAL's copy; assuming it keeps Hoppe's
original coordinates, as the other copies we inspected do (bounding-box diagonal 7.6;
``fandisk.obj`` of the data folder, 6475 vertices, has a mean edge length
``h = 0.108``), the example uses ``R ≈ 1.85 h`` and ``r ≈ 0.92 h``, which we round
to ``R = 2 h`` and ``r = h``. This agrees with CGAL's manual: ``R`` is a geometric
scale (at most the local feature size: two edges here), ``r`` a smoothing one that
may be 0 on noise-free data (one edge here, which averages the quadrature error over
a vertex's nearest neighbours). By CGAL's manual the
threshold ``0.16`` selects edges of external angle at least ``(2/√3) √0.16 ≈ 0.46``
rad (26°), close to the dihedral baseline's 30°. On a flat, evenly sampled patch the
ratio is about 0.06. None of these were tuned on the benchmark meshes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from voroskel.baselines import covariance as vcov
from voroskel.baselines.common import Detector, Features, ring_pairs
from voroskel.mesh.adjacency import Topology

#: Offset radius ``R`` in mean edge lengths (CGAL's example: 0.2 on fandisk, 1.85 h).
DEFAULT_OFFSET_RADIUS = 2.0
#: Convolution radius ``r`` in mean edge lengths (CGAL's example: 0.1 on fandisk, 0.92 h).
DEFAULT_CONVOLUTION_RADIUS = 1.0
#: Threshold of ``λ1 / (λ0 + λ1 + λ2)`` (CGAL's example).
DEFAULT_THRESHOLD = 0.16
#: Quadrature grid step in mean edge lengths (``R / 8``: about 2 % error per vertex
#: tensor, see :mod:`voroskel.baselines.covariance`).
DEFAULT_SPACING = 0.25
#: Rings of the neighbourhood whose height types an edge.
TYPING_RINGS = 2


@dataclass
class VCMDetector:
    """The VCM of one mesh's vertices; :meth:`masks` / :meth:`select` apply a threshold.

    Build it with :func:`prepare`; one instance serves any number of thresholds.

    Attributes
    ----------
    V : (n, 3) float array
    edges : (m, 2) int array
        The mesh edges the masks refer to.
    measure : (n,) float array
        ``λ1 / (λ0 + λ1 + λ2)`` of the convolved VCM of every vertex.
    normals : (n, 3) float array
        VCM normals, turned outward (zeros where the VCM is 0).
    height : (n,) float array
        Mean height of the 2-ring above the tangent plane, in units of ``R``.
    empty : (n,) bool array
        Vertices whose own cell caught no quadrature point (their VCM is their
        neighbours').
    """

    V: np.ndarray
    edges: np.ndarray
    measure: np.ndarray
    normals: np.ndarray
    height: np.ndarray
    empty: np.ndarray
    params: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    def masks(self, threshold: float = DEFAULT_THRESHOLD) -> tuple[np.ndarray, np.ndarray]:
        """Ridge and ravine edge masks: both ends at or above ``threshold``, typed by height."""
        on = self.measure >= threshold
        feature = on[self.edges[:, 0]] & on[self.edges[:, 1]]
        convex = self.height[self.edges[:, 0]] + self.height[self.edges[:, 1]] < 0
        return feature & convex, feature & ~convex

    def select(self, threshold: float = DEFAULT_THRESHOLD) -> Features:
        """The features at one threshold."""
        t0 = time.perf_counter()
        out = Features.from_masks("vcm", self.V, self.edges, *self.masks(threshold),
                                  params={**self.params, "threshold": float(threshold)},
                                  timings=dict(self.timings))
        out.timings["select"] = time.perf_counter() - t0
        out.timings["total"] = sum(v for k, v in out.timings.items() if k != "total")
        return out


def prepare(mesh: Topology, offset_radius: float = DEFAULT_OFFSET_RADIUS,
            convolution_radius: float = DEFAULT_CONVOLUTION_RADIUS,
            spacing: float = DEFAULT_SPACING) -> VCMDetector:
    """VCM, feature measure, normals and heights of the vertices of ``mesh``.

    Parameters
    ----------
    mesh : Topology
        Outward-oriented triangles.
    offset_radius, convolution_radius, spacing : float
        ``R``, ``r`` and the quadrature step, in mean edge lengths.

    Returns
    -------
    VCMDetector
    """
    V, F, edges = mesh.V, mesh.F, mesh.ev
    timings: dict[str, float] = {}
    h = float(mesh.edge_lengths.mean())
    R, r = offset_radius * h, convolution_radius * h
    cov, empty = vcov.timed_vcm(V, R, r, spacing * h, timings)
    t2 = time.perf_counter()
    measure = vcov.feature_measure(cov)
    # area-weighted vertex normals (unnormalized face normals) give the outward side
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    vn = np.stack([np.bincount(F.ravel(), np.repeat(fn[:, c], 3), len(V)) for c in range(3)],
                  axis=1)
    normals = vcov.vcm_normals(cov, reference=vn)
    t3 = time.perf_counter()
    timings["eigen"] = t3 - t2
    rows, cols = ring_pairs(edges, len(V), TYPING_RINGS)
    up = ((V[cols] - V[rows]) * normals[rows]).sum(axis=1) / R
    deg = np.bincount(rows, minlength=len(V))
    height = np.bincount(rows, up, len(V)) / np.maximum(deg, 1)
    timings["typing"] = time.perf_counter() - t3
    params = {"offset_radius_h": float(offset_radius),
              "convolution_radius_h": float(convolution_radius),
              "spacing_h": float(spacing), "h": h, "offset_radius": R,
              "convolution_radius": r, "typing_rings": TYPING_RINGS,
              "empty_cells": int(empty.sum())}
    return VCMDetector(V=V, edges=edges, measure=measure, normals=normals, height=height,
                       empty=empty, params=params, timings=timings)


def detect(V: np.ndarray, F: np.ndarray, threshold: float = DEFAULT_THRESHOLD,
           offset_radius: float = DEFAULT_OFFSET_RADIUS,
           convolution_radius: float = DEFAULT_CONVOLUTION_RADIUS,
           spacing: float = DEFAULT_SPACING) -> Features:
    """Feature edges where the VCM ratio ``λ1 / (λ0 + λ1 + λ2)`` reaches ``threshold``.

    Parameters
    ----------
    V : (n, 3) float array
    F : (f, 3) int array
        Outward-oriented triangles.
    threshold : float
        Of the ratio, in ``[0, 1/2]``.
    offset_radius, convolution_radius, spacing : float
        ``R``, ``r`` and the quadrature step, in mean edge lengths.

    Returns
    -------
    Features
        On the input mesh; ``params`` holds the radii (relative and absolute), the
        threshold and the number of empty quadrature cells.
    """
    mesh = Topology.from_arrays(np.asarray(V, dtype=np.float64), np.asarray(F, np.int64))
    return prepare(mesh, offset_radius, convolution_radius, spacing).select(threshold)


#: The registry record (:data:`voroskel.baselines.DETECTORS`).
DETECTOR = Detector(
    name="vcm", label="Voronoi covariance (VCM)", prepare=prepare,
    threshold_name="vcm_ratio", default=DEFAULT_THRESHOLD,
    sweep=(0.06, 0.08, 0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.22, 0.25, 0.28, 0.32, 0.36, 0.4),
    summary=f"VCM (ours, after CGAL's compute_vcm) with R = {DEFAULT_OFFSET_RADIUS:g} h, "
    f"r = {DEFAULT_CONVOLUTION_RADIUS:g} h; λ1/Σλ ≥ {DEFAULT_THRESHOLD:g} at both edge ends, "
    f"typed by the {TYPING_RINGS}-ring's height along the outward VCM normal",
    params={"offset_radius": DEFAULT_OFFSET_RADIUS,
            "convolution_radius": DEFAULT_CONVOLUTION_RADIUS, "spacing": DEFAULT_SPACING,
            "typing_rings": TYPING_RINGS})
