"""Skeletal meshes: the poles joined with the surface mesh's own connectivity.

Paper, section 3 and Fig. 8: two poles are joined by an edge exactly when their
surface vertices are, so every surface triangle gives a skeletal triangle. The
result is a two-sided surface approximating the (inner or outer) skeleton, with
the same vertex, edge and face indices as the surface mesh.

Conventions
-----------
* A vertex whose pole is undefined keeps a NaN position and ``v:valid = False``.
* A skeletal triangle is **valid** (``f:valid``) when its three poles are defined
  (:func:`valid_faces`): the one meaning of the word everywhere. Only valid triangles
  take part in the later stages (smoothing, T_dist, sharpness) and are written out.
  A valid triangle may still have zero area after smoothing; its normal is then NaN
  (``f:normal``), and so is the cos phi of its edges.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from voroskel.mesh import properties as prop

if TYPE_CHECKING:
    import openmesh as om


def valid_faces(valid_vertices: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Triangles whose three poles are defined, (f,) bool: the skeletal mesh's triangles."""
    return valid_vertices[F].all(axis=1)


def skeletal_mesh(surface: om.TriMesh, poles: np.ndarray, valid: np.ndarray) -> om.TriMesh:
    """Build the skeletal mesh of one side (inner or outer).

    Parameters
    ----------
    surface : openmesh.TriMesh
        The surface mesh (n vertices).
    poles : (n, 3) float array
        Pole of each surface vertex (NaN where undefined).
    valid : (n,) bool array
        Pole defined.

    Returns
    -------
    openmesh.TriMesh
        Same connectivity and indices as ``surface``; properties ``v:valid`` and
        ``f:valid`` (:func:`valid_faces`) set.
    """
    F = surface.fv_indices()
    return skeletal_mesh_from_arrays(poles, F, {prop.V_VALID: valid,
                                                prop.F_VALID: valid_faces(valid, F)})


def skeletal_mesh_from_arrays(
    points: np.ndarray, faces: np.ndarray, arrays: dict[str, np.ndarray]
) -> om.TriMesh:
    """A ``TriMesh`` of skeletal positions and the surface's faces, with properties.

    Parameters
    ----------
    points : (n, 3) float array
        Skeletal positions (NaN where undefined).
    faces : (f, 3) int array
        The surface's triangles, in the surface's order (so the edge indices match).
    arrays : dict
        Property name to per-element array, attached to the mesh.
    """
    import openmesh as om

    mesh = om.TriMesh(np.ascontiguousarray(points, dtype=np.float64),
                      np.ascontiguousarray(faces, dtype=np.int32))
    for name, val in arrays.items():
        prop.set_array(mesh, name, val)
    return mesh
