"""Skeletal meshes: the poles joined with the surface mesh's own connectivity.

Paper, section 3 and Fig. 8: two poles are joined by an edge exactly when their
surface vertices are, so every surface triangle gives a skeletal triangle. The
result is a two-sided surface approximating the (inner or outer) skeleton, with
the same vertex, edge and face indices as the surface mesh.

Conventions
-----------
* A vertex whose pole is undefined keeps a NaN position and ``v:valid = False``;
  every triangle touching it has ``f:valid = False`` and is ignored by the later
  stages (smoothing, sharpness, filtering).
"""

from __future__ import annotations

import numpy as np
import openmesh as om

from voroskel import properties as prop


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
        ``f:valid`` set.
    """
    F = surface.fv_indices()
    return skeletal_mesh_from_arrays(poles, F, {prop.V_VALID: valid,
                                                prop.F_VALID: valid[F].all(axis=1)})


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
    mesh = om.TriMesh(np.ascontiguousarray(points, dtype=np.float64),
                      np.ascontiguousarray(faces, dtype=np.int32))
    for name, val in arrays.items():
        prop.set_array(mesh, name, val)
    return mesh
