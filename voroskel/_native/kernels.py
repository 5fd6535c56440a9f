"""The C kernels of 0.1 that the robust detectors still call (until their Cython
successors replace them; the mesh and Voronoi kernels are in ``_mesh.pyx`` and
``_poles.pyx``).

``voroskel._kernels`` is a small C extension built at install time where a C compiler
is present (``setup.py``; it is optional: without it, or with ``VOROSKEL_KERNELS=0``
in the environment, voroskel runs the numpy code that stays the reference). Each
kernel gives bit-identical results to its numpy counterpart, which the tests check.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

try:
    from voroskel._native import _kernels
except ImportError:  # a plain install without a compiler
    _kernels = None

#: Whether the compiled kernels are used (installed and not switched off).
AVAILABLE: bool = _kernels is not None and os.environ.get("VOROSKEL_KERNELS", "1") != "0"


def _built() -> Any:
    """The compiled module; RuntimeError where it was not built."""
    if _kernels is None:
        raise RuntimeError("voroskel._kernels is not built")
    return _kernels


def crest_fit(which: int, fit: dict[str, Any], rows: np.ndarray) -> None:
    """One pass of the curvature fits of :class:`voroskel.robust.crests._Fitter` over ``rows``.

    The compiled counterpart of ``_Fitter.quadric`` (``which`` 0: writes ``k1``, ``k2``,
    ``d1``, ``d2``, ``foot``, ``keep``) and ``_Fitter.kfield`` (1: reads those and
    ``k32``, writes ``e1``, ``e2``, ``k1ss``, ``k2ss``), bit for bit. The GIL is released,
    so calls on disjoint ``rows`` may run in threads at once.

    Parameters
    ----------
    which : {0, 1}
    fit : dict
        The fitter's arrays, written in place: ``P``, ``N``, ``foot`` (3, n) float32,
        ``k32`` (2, n) float32, ``indptr`` (n + 1,) int64, ``indices`` int32, ``keep``
        uint8 per index, ``k1``, ``k2``, ``e1``, ``e2``, ``k1ss``, ``k2ss`` (n,) and
        ``d1``, ``d2`` (n, 3) float64, all C-contiguous; and the numbers ``cut``,
        ``wd_scale`` (float32 values), ``rho``, ``rho2``.
    rows : (r,) int64 array
        The centres.
    """
    lib = _built()
    kinds = {"P": np.float32, "N": np.float32, "foot": np.float32, "k32": np.float32,
             "indptr": np.int64, "indices": np.int32, "keep": np.uint8}
    for name in ("P", "N", "indptr", "indices", "k1", "k2", "d1", "d2", "foot", "keep",
                 "k32", "e1", "e2", "k1ss", "k2ss"):
        a = fit[name]
        if a.dtype != kinds.get(name, np.float64) or not a.flags.c_contiguous:
            raise ValueError(f"crest_fit: {name} must be C-contiguous {kinds.get(name, 'float64')}")
    lib.crest_fit(int(which), fit["P"], fit["N"], fit["indptr"], fit["indices"],
                  np.ascontiguousarray(rows, dtype=np.int64), float(fit["cut"]),
                  float(fit["wd_scale"]), float(fit["rho"]), float(fit["rho2"]), fit["k1"],
                  fit["k2"], fit["d1"], fit["d2"], fit["foot"], fit["keep"], fit["k32"],
                  fit["e1"], fit["e2"], fit["k1ss"], fit["k2ss"])


def ball_rows(pairs: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR rows of every point's ball from its pairs, the point itself included.

    The compiled counterpart of the COO -> CSR pass in :func:`voroskel.robust.crests._ball`:
    row ``i`` lists, in pair order, the partners of the pairs ``(i, j)``, then of the
    pairs ``(j, i)``, then ``i``.

    Parameters
    ----------
    pairs : (m, 2) int array
        Each unordered pair once.
    n : int
        Number of points.

    Returns
    -------
    indptr : (n + 1,) int64 array
    indices : (2 m + n,) int32 array
    """
    pairs = np.ascontiguousarray(pairs, dtype=np.int32)
    indptr = np.empty(n + 1, dtype=np.int64)
    indices = np.empty(2 * len(pairs) + n, dtype=np.int32)
    _built().ball_rows(pairs, int(n), indptr, indices)
    return indptr, indices


def pair_sums(pairs: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """``Σ_j Q[j]`` over each point's pairs, both ways, plus its own row.

    The compiled counterpart of the sparse products of
    :func:`voroskel.robust.creases.ball_sums`, bit for bit: ``up @ Q + up.T @ Q + Q`` with
    ``up`` the COO matrix of ones at the pairs (scipy adds in pair order).

    Parameters
    ----------
    pairs : (m, 2) int array
        Each unordered pair once, as ``cKDTree.query_pairs`` gives them.
    Q : (n, k) float array

    Returns
    -------
    (n, k) float64 array
    """
    Q = np.ascontiguousarray(Q, dtype=np.float64)
    if Q.ndim != 2 or Q.shape[1] == 0:
        raise ValueError(f"pair_sums: Q must be (n, k) with k > 0, got {Q.shape}")
    out = np.empty_like(Q)
    _built().pair_sums(np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2), Q,
                       Q.shape[1], out)
    return out


def face_edge_rows(edge_faces: np.ndarray, nf: int) -> np.ndarray | None:
    """The edges of every face, ascending, (nf, 3) int64; None unless every face has
    exactly three (the caller's numpy path then decides).

    The compiled counterpart of the stable sort in :class:`voroskel.robust.crests._Mesh`.
    """
    out = np.empty((int(nf), 3), dtype=np.int64)
    status = _built().face_edge_rows(np.ascontiguousarray(edge_faces, dtype=np.int64), out)
    return out if status == 0 else None


def pairs_within(X: np.ndarray, pairs: np.ndarray, radius: float) -> np.ndarray:
    """The pairs, in order, whose points are within ``radius``: the compiled
    counterpart of :func:`voroskel.robust.creases.pairs_within`, bit for bit.

    Parameters
    ----------
    X : (n, 3) float array
    pairs : (m, 2) int array
    radius : float

    Returns
    -------
    (k, 2) int64 array
    """
    pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2)
    out = np.empty_like(pairs)
    k = _built().pairs_within(np.ascontiguousarray(X, dtype=np.float64), pairs,
                              float(radius) * float(radius), out)
    return out[:k]


def _symmetric(acc: np.ndarray, d: int) -> np.ndarray:
    """(k, d, d) symmetric matrices from the first columns of ``acc``: their upper
    triangles row by row, as the kernels write them."""
    G = np.empty((len(acc), d, d))
    x = 0
    for a in range(d):
        for b in range(a, d):
            G[:, a, b] = G[:, b, a] = acc[:, x]
            x += 1
    return G


def quadric_sums(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray,
                 w: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray]:
    """The per-centre sums of :func:`voroskel.robust.noise.quadric_residuals`, in one pass.

    Bit for bit its bincounts (the same products, added in point order).

    Parameters
    ----------
    row : (p,) int array
        The centre (0 … k-1) of every point.
    t, s, z, w : (p,) float arrays
    k : int

    Returns
    -------
    G : (k, 6, 6) float array
        Sums of ``w b_a b_c`` for the terms ``b = 1, t, t², s², s, s t``.
    rhs : (k, 6) float array
        Sums of ``w b_a z``.
    zz : (k,) float array
        Sums of ``w z z``.
    count : (k,) int64 array
    """
    cols = [np.ascontiguousarray(a, dtype=np.float64) for a in (t, s, z, w)]
    acc = np.empty((int(k), 28))
    count = np.empty(int(k), dtype=np.int64)
    _built().quadric_sums(np.ascontiguousarray(row, dtype=np.int64), *cols, acc, count)
    return _symmetric(acc, 6), acc[:, 21:27].copy(), acc[:, 27].copy(), count


def wedge_sums(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray,
               w: np.ndarray, k: int, K: int, first: float, step: float
               ) -> dict[str, np.ndarray]:
    """The per-centre sums of the crease wedge fits, in one pass over the points.

    The compiled counterpart of :func:`voroskel.robust.creases._wedge_sums`, bit for bit (the
    same products, added in point order as its bincounts add them).

    Parameters
    ----------
    row : (p,) int array
        The centre (0 … k-1) of every point.
    t, s, z, w : (p,) float arrays
    k : int
        Number of centres.
    K : int
        Number of offsets; the t-cells are ``floor((t - first) / step) + 1`` in 0 … K.
    first, step : float
        The first offset and the offsets' step.

    Returns
    -------
    dict
        The fields of ``voroskel.robust.creases._WedgeSums`` by name.
    """
    cols = [np.ascontiguousarray(a, dtype=np.float64) for a in (t, s, z, w)]
    acc = np.empty((int(k), 31))
    count = np.empty(int(k), dtype=np.int64)
    cells = np.empty((2, int(k), int(K) + 1, 6))
    _built().wedge_sums(np.ascontiguousarray(row, dtype=np.int64), *cols, int(K),
                        float(first), float(step), acc, count, cells)
    columns = {"w": 20, "wzz": 21, "wzt2": 27, "wt4": 28, "wt2": 29, "wt": 30}
    return {"G": _symmetric(acc, 5), "bx": acc[:, 15:20].copy(), "g_q": acc[:, 22:27].copy(),
            **{name: acc[:, c].copy() for name, c in columns.items()},
            "count": count, "cells": cells}

