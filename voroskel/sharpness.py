"""Sharp skeletal edges: cos phi per edge, percentile thresholds, hysteresis.

Paper, section 4, Figs. 11-14 and 17.

Conventions
-----------
* Each skeletal triangle is oriented by the unit normal pointing **toward the
  surface** (Fig. 11). As a pole lies on the normal line of its vertex, on the inner
  side, "toward the surface" is the direction of the outward normal of the surface
  triangle for the inner skeleton and its opposite for the outer one; the skeletal
  normal is flipped to agree with it.
* ``cos phi = n1 . n2`` for the two triangles sharing an edge: ``+1`` where the
  skeletal surface is flat, ``-1`` where it folds back on itself, which is what a
  skeletal edge (the rim of a medial sheet, seen from both sides) looks like.
* ``cos phi`` is NaN on boundary edges and on edges next to an invalid or
  zero-area skeletal triangle; such edges are never sharp and take no part in the
  percentiles.
* ``T_p`` is the ``p``-th percentile of the finite ``cos phi`` values: ``p`` percent of
  the edges have ``cos phi < T_p``. Strong edges: ``cos phi < T_strong``; weak:
  ``cos phi < T_weak``; hysteresis (Canny) keeps the weak edges whose chain of
  weak edges (edges joined at shared vertices) holds at least one strong edge.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from voroskel.orientation import face_normals


def skeletal_normals(
    X: np.ndarray,
    V: np.ndarray,
    F: np.ndarray,
    valid_faces: np.ndarray,
    side: str,
    surface_normals: np.ndarray | None = None,
) -> np.ndarray:
    """Unit normals of skeletal triangles, oriented toward the surface.

    Parameters
    ----------
    X : (n, 3) float array
        Skeletal vertex positions.
    V : (n, 3) float array
        Surface vertex positions.
    F : (m, 3) int array
        Triangles, wound so that surface normals point outward.
    valid_faces : (m,) bool array
    side : {'inner', 'outer'}
    surface_normals : (m, 3) float array, optional
        The surface's face normals (:func:`voroskel.orientation.face_normals`), if at
        hand.

    Returns
    -------
    (m, 3) float array
        NaN for invalid and zero-area skeletal triangles.
    """
    fn = face_normals(V, F) if surface_normals is None else surface_normals
    toward = fn if side == "inner" else -fn
    Xf = np.where(np.isfinite(X), X, 0.0)
    n = face_normals(Xf, F)
    length = np.linalg.norm(n, axis=1)
    scale = np.ptp(V, axis=0).max()
    good = valid_faces & (length > (scale * 1e-12) ** 2)
    sign = np.where(np.einsum("ij,ij->i", n, toward) < 0, -1.0, 1.0)
    out = np.full_like(n, np.nan)
    out[good] = n[good] * (sign[good] / length[good])[:, None]
    return out


def cos_phi(normals: np.ndarray, edge_faces: np.ndarray) -> np.ndarray:
    """``n1 . n2`` for every edge from the normals of its two triangles.

    Parameters
    ----------
    normals : (m, 3) float array
        Unit face normals (NaN where undefined).
    edge_faces : (k, 2) int array
        The two faces of each edge, -1 on the boundary (OpenMesh ``ef_indices``).

    Returns
    -------
    (k,) float array
        In [-1, 1]; NaN on boundary edges and next to undefined normals.
    """
    interior = (edge_faces >= 0).all(axis=1)
    out = np.full(len(edge_faces), np.nan)
    f = edge_faces[interior]
    out[interior] = np.clip(np.einsum("ij,ij->i", normals[f[:, 0]], normals[f[:, 1]]), -1, 1)
    return out


def percentile_thresholds(cos: np.ndarray, strong: float, weak: float) -> tuple[float, float]:
    """Thresholds ``T_strong`` and ``T_weak`` at the given percentiles of ``cos``.

    Parameters
    ----------
    cos : (k,) float array
        NaN entries are ignored.
    strong, weak : float
        Percentiles in [0, 100].

    Returns
    -------
    tuple of float
        NaN when no edge has a finite ``cos phi``.
    """
    c = cos[np.isfinite(cos)]
    if c.size == 0:
        return float("nan"), float("nan")
    t_s, t_w = np.percentile(c, [strong, weak])
    return float(t_s), float(t_w)


def hysteresis(
    edge_vertices: np.ndarray, strong: np.ndarray, weak: np.ndarray, n_vertices: int
) -> np.ndarray:
    """Weak edges connected through weak edges to at least one strong edge.

    Parameters
    ----------
    edge_vertices : (k, 2) int array
    strong, weak : (k,) bool arrays
        ``strong`` implies ``weak`` (strong edges are kept in any case).
    n_vertices : int

    Returns
    -------
    (k,) bool array
    """
    weak = weak | strong
    e = edge_vertices[weak]
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_vertices, n_vertices))
    _, label = connected_components(g, directed=False)
    seeded = np.zeros(label.max() + 1, dtype=bool)
    seeded[label[edge_vertices[strong, 0]]] = True
    return weak & seeded[label[edge_vertices[:, 0]]]
