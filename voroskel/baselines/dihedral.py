"""Sharp edges by dihedral angle: the simplest feature detector, for CAD-like meshes.

Conventions
-----------
* The dihedral angle of an interior edge is the angle between the unit normals of its
  two triangles, ``0`` for a flat edge and ``pi`` for a fold back onto itself (the
  turning angle, the convention of ``igl.sharp_edges``). Boundary edges have none.
* An edge is sharp when that angle exceeds ``angle`` (degrees). A sharp edge is a
  **ridge** when it is convex (the far vertex of one triangle lies below the plane of
  the other, on the inner side of its outward normal) and a **ravine** when concave.
* The mesh must be consistently and outwardly oriented (see
  :mod:`voroskel.baselines.common`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from voroskel.baselines.common import Detector, Features, face_normals
from voroskel.mesh.adjacency import Topology

#: Default threshold, degrees: the usual auto-smooth/crease angle of modelling tools
#: (e.g. Blender's 30 degrees), chosen before looking at any benchmark mesh.
DEFAULT_ANGLE = 30.0


def edge_dihedral(mesh: Topology) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dihedral (turning) angle and convexity of every edge.

    Returns
    -------
    edges : (m, 2) int array
        ``mesh.ev``.
    angle : (m,) float array
        Degrees in ``[0, 180]``; NaN on boundary edges.
    convex : (m,) bool array
        True where the edge bends outward (False for concave, flat or boundary edges).
    """
    V, F = mesh.V, mesh.F
    N = face_normals(V, F)
    f0, f1 = mesh.ef[:, 0], mesh.ef[:, 1]
    inner = f1 >= 0
    g1 = np.where(inner, f1, f0)
    cosang = np.clip((N[f0] * N[g1]).sum(axis=1), -1.0, 1.0)
    angle = np.where(inner, np.degrees(np.arccos(cosang)), np.nan)
    # the vertex of f1 not on the edge, against the plane of f0
    e = mesh.ev
    tri = F[g1]
    far = tri[np.arange(len(e)), np.argmax((tri != e[:, :1]) & (tri != e[:, 1:]), axis=1)]
    height = ((V[far] - V[e[:, 0]]) * N[f0]).sum(axis=1)
    convex = inner & (height < 0)
    return e, angle, convex


def detect(V: np.ndarray, F: np.ndarray, angle: float = DEFAULT_ANGLE) -> Features:
    """Ridges (convex) and ravines (concave) where the dihedral angle exceeds ``angle``.

    Parameters
    ----------
    V : (n, 3) float array
    F : (f, 3) int array
        Outward-oriented triangles.
    angle : float
        Threshold in degrees.

    Returns
    -------
    Features
        On the input mesh; ``params`` holds the threshold.
    """
    t0 = time.perf_counter()
    mesh = Topology.from_arrays(np.asarray(V, dtype=np.float64), np.asarray(F, np.int64))
    edges, ang, convex = edge_dihedral(mesh)
    out = select(mesh.V, edges, ang, convex, angle)
    out.timings["total"] = time.perf_counter() - t0
    return out


def select(V: np.ndarray, edges: np.ndarray, angle_deg: np.ndarray, convex: np.ndarray,
           angle: float) -> Features:
    """Features for one threshold from precomputed :func:`edge_dihedral` output."""
    ridge, ravine = masks(angle_deg, convex, angle)
    return Features.from_masks("dihedral", V, edges, ridge, ravine,
                               params={"angle_deg": float(angle)})


def masks(angle_deg: np.ndarray, convex: np.ndarray, angle: float
          ) -> tuple[np.ndarray, np.ndarray]:
    """Ridge (convex sharp) and ravine (concave sharp) edge masks for one threshold."""
    sharp = np.zeros(len(angle_deg), dtype=bool)
    np.greater(angle_deg, angle, out=sharp, where=np.isfinite(angle_deg))
    return sharp & convex, sharp & ~convex


@dataclass
class DihedralDetector:
    """Dihedral angles and convexity of one mesh's edges; :meth:`masks` thresholds them."""

    V: np.ndarray
    edges: np.ndarray
    angle_deg: np.ndarray
    convex: np.ndarray

    def masks(self, angle: float = DEFAULT_ANGLE) -> tuple[np.ndarray, np.ndarray]:
        """Ridge and ravine edge masks at one angle (degrees)."""
        return masks(self.angle_deg, self.convex, angle)

    def select(self, angle: float = DEFAULT_ANGLE) -> Features:
        """The features at one angle (degrees)."""
        return select(self.V, self.edges, self.angle_deg, self.convex, angle)


def prepare(mesh: Topology) -> DihedralDetector:
    """Dihedral angles of ``mesh``, for any number of thresholds."""
    edges, ang, convex = edge_dihedral(mesh)
    return DihedralDetector(mesh.V, edges, ang, convex)


#: The registry record (:data:`voroskel.baselines.DETECTORS`).
DETECTOR = Detector(
    name="dihedral", label="dihedral angle", prepare=prepare, threshold_name="angle_deg",
    default=DEFAULT_ANGLE,
    sweep=(5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 50.0, 60.0, 70.0, 80.0),
    summary=f"dihedral > {DEFAULT_ANGLE:g}°, convex = ridge")
