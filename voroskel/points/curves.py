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

from dataclasses import asdict, dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial import cKDTree

from voroskel.mesh.adjacency import polylines
from voroskel.robust.curves import drop_short, prune_spurs


def _p(default: object, why: str) -> object:
    return field(default=default, metadata={"why": why})


@dataclass(frozen=True)
class PointCurveParams:
    """How labelled points are chained into polylines (lengths in spacings ``h``)."""

    link_radius: float = _p(4.5, "a band half a spacing either side of a line holds a point "
                                 "per spacing of it on average, with gaps of 2-3.4 spacings "
                                 "on i.i.d. samples (measured on a box edge); on the "
                                 "sampled shapes 2.5 / 3.5 / 4.5 gave 39 / 28 / 18 polylines "
                                 "for the box's 12 edges")
    max_turn_deg: float = _p(45.0, "a link must run along the curve: a link across two "
                                   "parallel creases is at 90 degrees to both")
    max_offset: float = _p(1.0, "and pass within a spacing of the end's axis: the point "
                               "band is one spacing wide, while parallel creases of a thin "
                               "CAD wall lie 1.3 spacings apart or more (PCED model 7038)")
    cycle_edges: int = _p(12, "a closed curve is at least a dozen links round (a circle of "
                                "radius 2 spacings); shorter chains do not close")
    spur_length: float = _p(3.0, "the side branches of a band one to two points wide are "
                                 "one or two links long")
    spur_rounds: int = _p(3, "removing one spur can expose another behind it")
    min_length: float = _p(4.0, "a curve shorter than four spacings is a speck, as the "
                                "point detector's own min_points")
    through_deg: float = _p(45.0, "the mesh chains' rule: a curve runs on through a "
                                  "junction where it turns by less than this")

    def to_dict(self) -> dict[str, object]:
        """The fields as a plain dict (for ``summary.json``)."""
        return asdict(self)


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
