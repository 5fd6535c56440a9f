"""Baseline ridge and ravine detectors to compare voroskel with.

Three classic detectors, each returning :class:`Features` (edge labels and polylines
on the mesh it worked on), the form :func:`from_voroskel` gives voroskel's result:

* :func:`crest_lines.detect`: zero crossings of the derivatives of the principal curvatures
  along their own directions (Ohtake, Belyaev, Seidel 2004; Yoshizawa, Belyaev,
  Seidel 2005), filtered by ridgeness.
* :func:`curvature_threshold.detect`: edges between vertices of high ``k_max`` (ridges) or
  high ``-k_min`` (ravines).
* :func:`dihedral.detect`: edges whose dihedral angle exceeds a threshold, convex ones
  ridges and concave ones ravines.

All expect a consistently, outward oriented mesh, and use one default parameter set
(``DEFAULT_*`` in each module) chosen without looking at the benchmark meshes.
"""

from voroskel.baselines import crest_lines, curvature_threshold, dihedral
from voroskel.baselines.common import Features, from_voroskel, mesh_edges

#: Every baseline's ``detect(V, F) -> Features`` with its default parameters.
DETECTORS = {
    "crest_lines": crest_lines.detect,
    "curvature_threshold": curvature_threshold.detect,
    "dihedral": dihedral.detect,
}

__all__ = [
    "DETECTORS",
    "Features",
    "crest_lines",
    "curvature_threshold",
    "dihedral",
    "from_voroskel",
    "mesh_edges",
]
