"""Laplacian smoothing flow on a skeletal mesh (paper, section 4, Fig. 15).

"[The flow] repeatedly and simultaneously moves each mesh vertex by a displacement
equal to a positive scale factor times the difference between the average of the
neighboring vertices and the vertex itself":

    x  <-  x + step * (sum_j w_ij x_j / sum_j w_ij  -  x)

with ``w_ij = 1`` for the paper's uniform weights, or libigl's cotangent weights
(recomputed at every iteration, so the flow follows the moving mesh). Only valid
triangles (all three poles defined) take part: a vertex moves toward its neighbours
across valid triangles only, and a vertex in no valid triangle stays where it is.
Negative cotangent weights (obtuse skeletal triangles, which are common) are clipped
to zero so every step is a convex average and the flow cannot blow up.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from voroskel.errors import InputError

if TYPE_CHECKING:  # scipy loads only where the sparse operator is built
    import scipy.sparse as sp

#: The Laplacian weights :func:`laplacian_smooth` knows (``Params.smooth_weights``).
WEIGHTS = ("uniform", "cotangent")


def _uniform_weights(F: np.ndarray, n: int, edges: np.ndarray | None = None) -> sp.csr_matrix:
    """1 for every pair of neighbours: from the unique ``edges`` if given, else from ``F``."""
    import scipy.sparse as sp

    if edges is not None:
        i = np.concatenate([edges[:, 0], edges[:, 1]])
        j = np.concatenate([edges[:, 1], edges[:, 0]])
        return sp.csr_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2], F[:, 1], F[:, 2], F[:, 0]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0], F[:, 0], F[:, 1], F[:, 2]])
    W = sp.csr_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    W.data[:] = 1.0  # an edge shared by two triangles counts once
    return W


def _cotangent_weights(X: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    import igl  # only this weighting needs libigl

    L = igl.cotmatrix(X, F).tocsr()
    L.setdiag(0)
    L.eliminate_zeros()
    L.data[~np.isfinite(L.data)] = 0.0
    np.clip(L.data, 0.0, None, out=L.data)
    return L


def laplacian_smooth(
    X: np.ndarray,
    F: np.ndarray,
    valid_faces: np.ndarray,
    iterations: int,
    step: float = 0.5,
    weights: str = "uniform",
    edges: np.ndarray | None = None,
    edge_faces: np.ndarray | None = None,
) -> np.ndarray:
    """Run the Laplacian smoothing flow on the vertices of a skeletal mesh.

    Parameters
    ----------
    X : (n, 3) float array
        Skeletal vertex positions (NaN for undefined poles).
    F : (m, 3) int array
        Triangles (the surface's).
    valid_faces : (m,) bool array
        Triangles taking part.
    iterations : int
        Number of explicit steps; 0 returns a copy of ``X``.
    step : float
        The positive scale factor, in (0, 1].
    weights : {'uniform', 'cotangent'}
    edges, edge_faces : (k, 2) int arrays, optional
        The mesh's edges and their two faces (-1 on the boundary), to build the
        uniform weights from unique edges instead of triangle sides.

    Returns
    -------
    (n, 3) float array
        Smoothed positions; NaN stays NaN.

    Raises
    ------
    InputError
        If ``weights`` is not one of :data:`WEIGHTS` or ``step`` is outside (0, 1].
    """
    if weights not in WEIGHTS:
        raise InputError(f"weights must be one of {', '.join(WEIGHTS)}, got {weights!r}")
    if not 0.0 < step <= 1.0:
        raise InputError(f"step must be in (0, 1], got {step}")
    X = np.array(X, dtype=np.float64)
    if iterations <= 0:
        return X
    valid_faces = np.asarray(valid_faces, dtype=bool)
    n = len(X)
    if not valid_faces.any():
        return X
    finite = np.isfinite(X).all(axis=1)
    Y = np.where(finite[:, None], X, 0.0)
    used = None  # the unique edges next to a valid triangle, when the edges are given
    if weights == "uniform" and edges is not None and edge_faces is not None:
        near = (edge_faces >= 0) & valid_faces[np.maximum(edge_faces, 0)]
        used = edges[near[:, 0] | near[:, 1]]
    Fv = np.asarray(F, dtype=np.int64)[valid_faces]
    M = _step_operator(_uniform_weights(Fv, n, used), step) if weights == "uniform" else None
    for _ in range(iterations):
        if weights == "cotangent":
            M = _step_operator(_cotangent_weights(Y, Fv), step)
        Y = M @ Y
    Y[~finite] = np.nan
    return Y


def _step_operator(W: sp.csr_matrix, step: float) -> sp.csr_matrix:
    """``I + step (D^-1 W - I)`` as one sparse matrix; rows without neighbours stay put."""
    import scipy.sparse as sp

    total = np.asarray(W.sum(axis=1)).ravel()
    moving = total > 0
    scale = np.divide(step, total, out=np.zeros_like(total), where=moving)
    keep = np.where(moving, 1.0 - step, 1.0)
    return (sp.diags(scale) @ W + sp.diags(keep)).tocsr()
