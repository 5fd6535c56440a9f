"""Distance filter, ridges and ravines, and their polylines (paper, section 4, Fig. 18).

Conventions
-----------
* The distance of a skeletal vertex is its distance to its own surface vertex (after
  smoothing, the smoothed position's). ``T_dist`` is the given percentile of the
  distances of all vertices of valid skeletal triangles, computed separately for the
  inner and the outer skeleton. A sharp edge survives the filter when both its
  vertices are closer than ``T_dist``: the most salient ridges and ravines are those
  whose skeletal edges come closest to the surface.
* Ridges are the surface edges under the kept **inner** skeletal edges, ravines
  those under the kept **outer** ones (the skeletal mesh has the surface's edges).
* A polyline is a maximal chain of feature edges through vertices where exactly two
  feature edges meet; chains end at endpoints and junctions. A closed loop repeats
  its first vertex at the end.
"""

from __future__ import annotations

import numpy as np

from voroskel.mesh.orientation import row_norms
from voroskel.skeleton.sharpness import below


def skeleton_distances(X: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Distance of every skeletal vertex to its surface vertex, (n,) (NaN if undefined)."""
    return row_norms(X - V)


def distance_threshold(distances: np.ndarray, F: np.ndarray, valid_faces: np.ndarray,
                       percentile: float) -> float:
    """``T_dist``: the percentile of the distances of the vertices of valid triangles.

    Returns NaN when there is no valid triangle.
    """
    used = np.zeros(len(distances), dtype=bool)
    used[F[valid_faces].ravel()] = True
    d = distances[used & np.isfinite(distances)]
    return float(np.percentile(d, percentile)) if d.size else float("nan")


def distance_filter(edge_vertices: np.ndarray, sharp: np.ndarray, distances: np.ndarray,
                    threshold: float) -> np.ndarray:
    """Sharp edges whose two skeletal vertices are closer than ``threshold`` to the surface."""
    close = below(distances, threshold)
    return sharp & close[edge_vertices[:, 0]] & close[edge_vertices[:, 1]]


