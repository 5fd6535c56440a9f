"""Polylines through labelled points: feature curves of a cloud on a neighbour graph.

A point detector (:mod:`voroskel.points.creases`) labels a band about one point wide
along each crease; a user draws curves. :func:`point_polylines` turns the labelled points
of one type (ridge or ravine) into chains of point indices, with the chain clean-up the
mesh detectors use (:mod:`voroskel.robust.curves`), run on a graph of the points instead
of mesh edges.

Method
------
Parameters are the fields of :class:`PointCurveParams`; lengths in units of ``h``.

1. **Links**: every pair of labelled points within ``link_radius``, kept when it runs
   along the curve at both ends: within ``max_turn_deg`` of each end's **direction**,
   the principal axis of the labelled points within ``link_radius`` of it (a sum of
   outer products over the same pairs). Links across two parallel creases a spacing
   or two apart are perpendicular to both and go; so do most links across the band.
2. **A spanning forest** of the links (cost the link length): a band's short cycles
   break.
3. **Spurs and specks** (:func:`~voroskel.robust.curves.prune_spurs`,
   :func:`~voroskel.robust.curves.drop_short`): the one-point side branches the forest
   of a band grows, and pieces shorter than ``min_length``.
4. **Chains** (:func:`voroskel.mesh.adjacency.polylines`), straight through junctions
   that turn by less than ``through_deg``; a chain of more than ``cycle_edges`` links
   whose two ends are within ``link_radius`` closes (a lens rim).

The chains' vertices are the points themselves (indices into the given array): the
output contract's polylines through the points.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial import cKDTree

from voroskel.mesh.adjacency import polylines
from voroskel.params import PointCurveParams  # kept importable from here
from voroskel.robust.curves import drop_short, prune_spurs


def _directions(X: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Unit principal axis of each point's linked neighbours (and itself)."""
    n = len(X)
    d = X[pairs[:, 1]] - X[pairs[:, 0]]
    outer = np.einsum("ij,ik->ijk", d, d).reshape(-1, 9)
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]])
    M = sp.coo_matrix((np.concatenate([outer, outer]).ravel(),
                       (np.repeat(rows, 9), np.tile(np.arange(9), len(rows)))),
                      shape=(n, 9)).toarray().reshape(n, 3, 3)
    _, vec = np.linalg.eigh(M)
    return vec[:, :, 2]


def point_polylines(P: np.ndarray, mask: np.ndarray, h: float,
                    params: PointCurveParams | None = None) -> list[np.ndarray]:
    """Chains of the labelled points (module docstring).

    Parameters
    ----------
    P : (n, 3) float array
    mask : (n,) bool array
        The labelled points of one type.
    h : float
        The spacing (the unit of the parameters).
    params : PointCurveParams, optional

    Returns
    -------
    list of int arrays
        Indices into ``P``, ordered along each chain (a closed one repeats its first).
    """
    p = params or PointCurveParams()
    idx = np.flatnonzero(np.asarray(mask, dtype=bool))
    if len(idx) < 2 or not h > 0:
        return []
    X = np.asarray(P, dtype=np.float64)[idx]
    pairs = cKDTree(X).query_pairs(p.link_radius * h, output_type="ndarray").astype(np.int64)
    if len(pairs) == 0:
        return []
    axis = _directions(X, pairs)
    d = X[pairs[:, 1]] - X[pairs[:, 0]]
    length = np.linalg.norm(d, axis=1)
    cos_max = np.cos(np.radians(p.max_turn_deg))
    along = np.ones(len(pairs), dtype=bool)
    for end in (0, 1):  # both ends: the turn and the offset across the end's axis
        a = axis[pairs[:, end]]
        t = np.einsum("ij,ij->i", d, a)
        across = np.linalg.norm(d - t[:, None] * a, axis=1)
        along &= (np.abs(t) >= cos_max * length) & (across <= p.max_offset * h)
    edges, length = pairs[along], length[along]
    if len(edges) == 0:
        return []
    # a spanning forest: every cycle breaks (a closed curve closes again below)
    g = sp.coo_matrix((length + 1e-12 * h, (edges[:, 0], edges[:, 1])),
                      shape=(len(X), len(X))).tocsr()
    t = minimum_spanning_tree(g).tocoo()
    edges = np.stack([t.row, t.col], 1).astype(np.int64)
    keep = np.ones(len(edges), dtype=bool)
    keep = prune_spurs(keep, X, edges, p.spur_length * h, p.spur_rounds)
    keep = drop_short(keep, X, edges, p.min_length * h)
    chains = polylines(edges, keep, len(X), X, p.through_deg)
    out = []
    for c in chains:  # per chain, not per point
        gap = np.linalg.norm(X[c[0]] - X[c[-1]])
        if c[0] != c[-1] and len(c) > p.cycle_edges and gap <= p.link_radius * h:
            c = np.append(c, c[0])  # the two ends of a closed curve meet
        out.append(idx[c])
    return out
