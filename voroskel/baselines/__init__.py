"""Baseline ridge and ravine detectors to compare voroskel with.

Four classic detectors, each returning :class:`Features` (edge labels and polylines
on the mesh it worked on), the form :func:`from_voroskel` gives voroskel's result:

* :func:`crest_lines.detect`: zero crossings of the derivatives of the principal curvatures
  along their own directions (Ohtake, Belyaev, Seidel 2004; Yoshizawa, Belyaev,
  Seidel 2005), filtered by ridgeness.
* :func:`curvature_threshold.detect`: edges between vertices of high ``k_max`` (ridges) or
  high ``-k_min`` (ravines).
* :func:`dihedral.detect`: edges whose dihedral angle exceeds a threshold, convex ones
  ridges and concave ones ravines.
* :func:`vcm.detect`: vertices where the Voronoi covariance measure (Mérigot,
  Ovsjanikov, Guibas 2011; CGAL's ``vcm_is_on_feature_edge``) says two directions of
  normals meet, typed by a local height.

Point clouds have their own registry, :data:`POINT_DETECTORS`
(:mod:`voroskel.baselines.points`: PCA surface variation and the Voronoi covariance
measure of the points, per-point labels from positions only), which
``analysis/points_benchmark.py`` scores on the PCEDNet ABC benchmark.

All mesh detectors expect a consistently, outward oriented mesh, and use one default parameter set
(``DEFAULT_*`` in each module) chosen without looking at the benchmark meshes.

Each module ends with its registry record, a :class:`~voroskel.baselines.common.Detector`
(``prepare(mesh)`` once per mesh, then ``masks(t)`` / ``select(t)`` at any threshold,
the default threshold, the sweep of the tuned upper bound, a label); the comparison
(``analysis/compare.py``) and its report loop over :data:`DETECTORS`. Adding a detector
is one module with its ``DETECTOR`` and one entry below.
"""

from voroskel.baselines import crest_lines, curvature_threshold, dihedral, points, vcm
from voroskel.baselines.common import Detector, Features, from_voroskel
from voroskel.baselines.points import POINT_DETECTORS

#: Every baseline detector by name, in report order.
DETECTORS: dict[str, Detector] = {d.name: d for d in (
    crest_lines.DETECTOR,
    curvature_threshold.DETECTOR,
    dihedral.DETECTOR,
    vcm.DETECTOR,
)}

__all__ = [
    "DETECTORS",
    "POINT_DETECTORS",
    "Detector",
    "Features",
    "crest_lines",
    "curvature_threshold",
    "dihedral",
    "from_voroskel",
    "points",
    "vcm",
]
