"""Adapters between the mesh kinds voroskel accepts and its ``(V, F)`` arrays.

An input can be a path, an OpenMesh ``TriMesh``, a ``(V, F)`` pair, a
``trimesh.Trimesh`` or a triangle ``pyvista.PolyData`` (recognised by their attributes,
so neither library is imported here); :func:`as_arrays` turns any of them into
checked float64 / int64 arrays, :func:`mesh_from_arrays` builds a ``TriMesh``.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from voroskel.errors import InputError
from voroskel.mesh.read import read_mesh_arrays

if TYPE_CHECKING:  # OpenMesh loads when a TriMesh is built or given
    import openmesh as om


def mesh_from_arrays(V: np.ndarray, F: np.ndarray) -> om.TriMesh:
    """Build a ``TriMesh`` from a vertex array ``V`` (n, 3) and triangles ``F`` (m, 3).

    Raises
    ------
    InputError
        If the arrays have the wrong shape or ``F`` indexes past ``V``.
    """
    import openmesh as om

    V, F = check_arrays(V, F)
    return om.TriMesh(np.ascontiguousarray(V), np.ascontiguousarray(F, dtype=np.int32))


def check_arrays(V: np.ndarray, F: np.ndarray, copy: bool = True
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Validate shapes and indices of ``(V, F)``; return them as float64 and int64.

    With ``copy=False`` arrays already of those types are returned as they are (the
    repair never writes into its input), others are converted once.
    """
    V = np.array(V, dtype=np.float64) if copy else np.asarray(V, dtype=np.float64)
    F = np.array(F) if copy else np.asarray(F)
    if V.ndim != 2 or V.shape[1] != 3:
        raise InputError(f"vertices must have shape (n, 3), got {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise InputError(f"faces must have shape (m, 3) triangles, got {F.shape}")
    if F.size and (F.dtype.kind not in "iu"):
        raise InputError(f"face indices must be integers, got {F.dtype}")
    F = F.astype(np.int64, copy=False)
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise InputError("faces index vertices that do not exist")
    return V, F


def mesh_arrays(mesh: om.TriMesh) -> tuple[np.ndarray, np.ndarray]:
    """``(V, F)`` arrays of a ``TriMesh`` (copies: float64 (n, 3), int64 (m, 3))."""
    return np.array(mesh.points(), dtype=np.float64), mesh.fv_indices().astype(np.int64)


def _is_trimesh(obj: Any) -> bool:
    """An OpenMesh ``TriMesh`` (recognised without importing OpenMesh)."""
    return type(obj).__name__ == "TriMesh" and type(obj).__module__.startswith("openmesh")


def as_arrays(mesh_or_path: Any) -> tuple[np.ndarray, np.ndarray]:
    """Raw ``(V, F)`` of any mesh input :func:`voroskel.extract` accepts.

    Parameters
    ----------
    mesh_or_path : path, openmesh.TriMesh, (V, F) pair, trimesh.Trimesh or pyvista.PolyData
        Objects of other libraries are recognised by their attributes, so neither
        trimesh nor pyvista is imported here: ``.vertices`` and ``.faces`` (m, 3)
        (trimesh), ``.points`` and a flat ``.faces`` array ``[3, a, b, c, 3, ...]``
        (pyvista ``PolyData``).

    Returns
    -------
    V : (n, 3) float64 array
    F : (m, 3) int64 array

    Raises
    ------
    InputError
        If the input is of none of these kinds, or a ``PolyData`` has no faces, faces
        that are not triangles, or triangle strips (call its ``triangulate()`` first).
    """
    if _is_trimesh(mesh_or_path):
        return mesh_arrays(mesh_or_path)
    if isinstance(mesh_or_path, (str, os.PathLike)):
        return read_mesh_arrays(mesh_or_path)
    if isinstance(mesh_or_path, tuple) and len(mesh_or_path) == 2:
        return check_arrays(*mesh_or_path)
    if hasattr(mesh_or_path, "points") and hasattr(mesh_or_path, "faces"):
        return _polydata_arrays(mesh_or_path)
    if hasattr(mesh_or_path, "vertices") and hasattr(mesh_or_path, "faces"):
        return check_arrays(np.asarray(mesh_or_path.vertices), np.asarray(mesh_or_path.faces))
    raise InputError(
        f"expected a mesh path, an openmesh.TriMesh, a (V, F) pair, a trimesh.Trimesh or "
        f"a pyvista.PolyData, got {type(mesh_or_path).__name__}"
    )


def _polydata_arrays(poly: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(V, F)`` of a pyvista ``PolyData`` whose faces are all triangles."""
    name = type(poly).__name__
    if int(getattr(poly, "n_strips", 0) or 0):
        raise InputError(f"{name} holds triangle strips; call .triangulate() first")
    cells = np.asarray(poly.faces, dtype=np.int64).ravel()
    if cells.size == 0:
        raise InputError(f"{name} has no faces (only points, lines or vertices)")
    if cells.size % 4 or not (cells[::4] == 3).all():
        raise InputError(f"{name} has faces that are not triangles; call .triangulate() first")
    return check_arrays(np.asarray(poly.points), cells.reshape(-1, 4)[:, 1:])


# --------------------------------------------------------------------------------------
# writing
