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
  :func:`sharp_edges` is this whole rule, the one function every caller uses (the
  pipeline, the viewer's sliders, the notebook).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voroskel.errors import InputError
from voroskel.mesh.adjacency import hysteresis
from voroskel.mesh.orientation import extent, face_normals, row_norms
from voroskel.mesh.properties import SIDES


def below(values: np.ndarray, threshold: float) -> np.ndarray:
    """``values < threshold`` as a bool array, False wherever ``values`` is NaN."""
    out = np.zeros(np.shape(values), dtype=bool)
    np.less(values, threshold, out=out, where=np.isfinite(values))
    return out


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
        The surface's face normals (:func:`voroskel.mesh.orientation.face_normals`), if at
        hand.

    Returns
    -------
    (m, 3) float array
        NaN for invalid and zero-area skeletal triangles.
    """
    if side not in SIDES:
        raise InputError(f"side must be 'inner' or 'outer', got {side!r}")
    fn = face_normals(V, F) if surface_normals is None else surface_normals
    toward = fn if side == "inner" else -fn
    Xf = np.where(np.isfinite(X), X, 0.0)
    n = face_normals(Xf, F)
    length = row_norms(n)
    scale = extent(V).max()
    good = valid_faces & (length > (scale * 1e-12) ** 2)
    sign = np.where(np.einsum("ij,ij->i", n, toward) < 0, -1.0, 1.0)
    # row by row over all triangles (the same doubles as on the good ones alone), then
    # the others blanked: cheaper than masked copies
    with np.errstate(divide="ignore", invalid="ignore"):
        out = n * (sign / length)[:, None]
    out[~good] = np.nan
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
    a, b = edge_faces[:, 0], edge_faces[:, 1]
    interior = (a >= 0) & (b >= 0)
    # every edge at once (boundary edges read face 0 and are blanked after)
    na = normals.take(np.maximum(a, 0), axis=0)
    nb = normals.take(np.maximum(b, 0), axis=0)
    out = np.clip(np.einsum("ij,ij->i", na, nb), -1, 1)
    out[~interior] = np.nan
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


@dataclass(frozen=True)
class SharpEdges:
    """The sharp edges of one skeletal mesh, by the paper's rule (:func:`sharp_edges`).

    Attributes
    ----------
    t_strong, t_weak : float
        The cos phi thresholds used (NaN when no edge has a cos phi).
    strong, weak : (k,) bool arrays
        ``cos phi < t_strong`` and ``cos phi < t_weak`` (False where cos phi is NaN).
    hysteresis : (k,) bool array
        Weak edges whose chain of weak edges holds a strong one (includes the strong).
    """

    t_strong: float
    t_weak: float
    strong: np.ndarray
    weak: np.ndarray
    hysteresis: np.ndarray


def sharp_edges(
    cos: np.ndarray,
    edge_vertices: np.ndarray,
    n_vertices: int,
    strong: float,
    weak: float,
    percentiles: bool = True,
) -> SharpEdges:
    """Strong, weak and hysteresis-kept sharp edges: the whole rule of Figs. 13-14, 17.

    Parameters
    ----------
    cos : (k,) float array
        cos phi per edge (:func:`cos_phi`); NaN edges are never sharp and, with
        ``percentiles``, take no part in the percentiles.
    edge_vertices : (k, 2) int array
        The two vertices of every edge (chains join at shared vertices).
    n_vertices : int
    strong, weak : float
        With ``percentiles`` (the paper's statistical choice): percentiles in
        [0, 100] of the finite cos phi values, ``weak >= strong``. Otherwise the
        cos phi thresholds themselves (an edge is sharp when ``cos phi`` is below).
    percentiles : bool

    Returns
    -------
    SharpEdges

    Raises
    ------
    InputError
        If ``weak < strong`` (weak edges include the strong ones) or a percentile is
        outside [0, 100].

    Examples
    --------
    A unit cube: its 12 edges have cos phi = 0, the 6 face diagonals 1.

    >>> import numpy as np
    >>> V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    >>> F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
    ...               [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    >>> from voroskel.mesh import mesh_from_arrays
    >>> m = mesh_from_arrays(V, F)
    >>> n = face_normals(V, F)
    >>> n /= np.linalg.norm(n, axis=1, keepdims=True)
    >>> s = sharp_edges(cos_phi(n, m.ef_indices()), m.ev_indices(), 8, 0.5, 0.5,
    ...                 percentiles=False)
    >>> int(s.hysteresis.sum())
    12
    """
    if weak < strong:
        raise InputError(f"the weak threshold ({weak}) must be >= the strong one ({strong}): "
                         "weak edges include the strong ones")
    if percentiles:
        if not (0.0 <= strong <= 100.0 and 0.0 <= weak <= 100.0):
            raise InputError(f"percentiles must be in [0, 100], got {strong} and {weak}")
        t_strong, t_weak = percentile_thresholds(cos, strong, weak)
    else:
        t_strong, t_weak = float(strong), float(weak)
    s_mask, w_mask = below(cos, t_strong), below(cos, t_weak)
    return SharpEdges(t_strong=t_strong, t_weak=t_weak, strong=s_mask, weak=w_mask,
                      hysteresis=hysteresis(edge_vertices, s_mask, w_mask, n_vertices))
