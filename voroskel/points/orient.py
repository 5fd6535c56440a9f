"""Outward normals of a point cloud without given normals, and its inner and outer poles.

The pole vector ``p+ - x`` gives the normal's line but not its sign. On the convex
hull the sign is known: ``p+`` is at infinity along the outward hull normal. From
there the sign is propagated as Hoppe, DeRose, Duchamp, McDonald and Stuetzle (1992)
do: over the k-nearest-neighbour graph, along a minimum spanning tree with edge
weights ``1 - |a_ij|``, so it crosses where neighbouring lines agree most surely, and
flips where ``a_ij < 0``. Hoppe's agreement ``a_ij`` is ``n_i . n_j``; by default we
take the dot of the two lines projected normal to their edge (:func:`_agreement`),
which reads right-angled creases, where Hoppe's is 0 and its sign arbitrary (on the
nine development models of the ABC benchmark it halved the wrongly oriented points
of the clean clouds). All hull points hang from one virtual root (the cheapest edges,
so the tree keeps them), which propagates from every seed at once. A component of the
neighbour graph with no hull point (a shell inside another) is seeded at its point of
largest x, where the outward normal of a closed surface has ``n_x > 0`` (wrong for the
wall of a cavity, whose outward side faces in).

With the outward normals the inner pole is the pole on the side opposite the normal,
the outer the other; the outer pole of a hull point is at infinity (undefined).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from voroskel.errors import InputError, counted
from voroskel.points.poles import PointParams, PointPoles, write_pole_cloud
from voroskel.skeleton.poles import Poles, classify_poles

#: MST weight of the edges from the virtual root to the seeds: below every other
#: weight (those are at least :data:`_FLOOR`), so the tree keeps them all.
_ROOT_WEIGHT = 1e-12
#: Added to ``1 - |a_ij|``: scipy's sparse graphs drop zero weights as no edge.
_FLOOR = 1e-9


@dataclass
class OrientedPoles:
    """Outward normals and inner/outer poles of the distinct points of a cloud.

    Attributes
    ----------
    points : (n, 3) float array
    index : (n,) int array
        The input row of each point.
    normals : (n, 3) float array
        Outward unit normals (the pole vector's line, oriented); zero where the point
        has no pole vector.
    poles : voroskel.skeleton.poles.Poles
        ``inner``/``outer`` positions (NaN where undefined: the outer pole of a hull
        point is at infinity), validity, ``radius_inner``/``radius_outer``, ``on_hull``.
    stats : dict
        ``components`` of the neighbour graph, ``seeds`` (hull points and the extreme
        points of hull-less components), ``flipped`` (normals pointing opposite their
        ``p+``), ``fallback`` (poles chosen again by their tangent plane).
    """

    points: np.ndarray
    index: np.ndarray
    normals: np.ndarray
    poles: Poles
    stats: dict[str, int]

    def __repr__(self) -> str:
        return (f"OrientedPoles({counted(len(self.points), 'point')}, "
                f"{int(self.poles.inner_valid.sum()):,} inner and "
                f"{int(self.poles.outer_valid.sum()):,} outer poles)")


def orientation_signs(points: np.ndarray, direction: np.ndarray, on_hull: np.ndarray,
                      neighbors: int = 10, plane_weight: float = 0.0, rule: str = "edge"
                      ) -> tuple[np.ndarray, dict[str, int]]:
    """Signs ``s`` making ``s * direction`` a consistently outward field.

    Parameters
    ----------
    points : (n, 3) float array
    direction : (n, 3) float array
        Unit normal-line estimates; on the hull they must point outward (zero rows:
        no estimate, sign +1).
    on_hull : (n,) bool array
        Seeds of known sign (+1).
    neighbors : int
        k of the k-nearest-neighbour graph.
    plane_weight : float
        Weight of the edge's departure from the two tangent planes, added to the tree
        weight ``1 - |a_ij|`` (0: off).
    rule : {"edge", "hoppe"}
        How two neighbours' lines agree (:func:`_agreement`).

    Returns
    -------
    signs : (n,) float array of +-1
    stats : dict
        ``components``, ``seeds``.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import (
        breadth_first_order,
        connected_components,
        minimum_spanning_tree,
    )
    from scipy.spatial import cKDTree

    n = len(points)
    k = min(neighbors, n - 1)
    _, nb = cKDTree(points).query(points, k + 1)
    i = np.repeat(np.arange(n), k)
    j = nb[:, 1:].ravel()  # the first neighbour is the point itself
    keep = j < n  # cKDTree marks missing neighbours with n
    i, j = i[keep], j[keep]
    w = 1.0 - np.abs(_agreement(points, direction, i, j, rule)) + _FLOOR
    if plane_weight:
        # how far the edge leaves the two tangent planes (the sine of its angle to them):
        # 0 along one sheet, near 1 across to a facing sheet (a thin plate), whose
        # antiparallel lines Hoppe's weight alone makes the cheapest edge of all
        e = points[j] - points[i]
        length = np.sqrt(np.einsum("ij,ij->i", e, e))
        off = (np.abs(np.einsum("ij,ij->i", e, direction[i]))
               + np.abs(np.einsum("ij,ij->i", e, direction[j])))
        w += plane_weight * off / (2.0 * np.where(length > 0, length, 1.0))
    # components of the neighbour graph; a component without a hull point is seeded
    # at its point of largest x, whose outward normal leans +x
    n_comp, label = connected_components(coo_matrix((w, (i, j)), shape=(n, n)),
                                         directed=False)
    has_hull = np.zeros(n_comp, dtype=bool)
    has_hull[label[on_hull]] = True
    seed = on_hull.copy()
    seed_sign = np.ones(n)
    if not has_hull.all():
        order = np.lexsort((-points[:, 0], label))  # by component, largest x first
        first = order[np.r_[True, label[order][1:] != label[order][:-1]]]
        extreme = first[~has_hull[label[first]]]
        seed[extreme] = True
        seed_sign[extreme] = np.where(direction[extreme, 0] < 0, -1.0, 1.0)
    root = n
    s_idx = np.flatnonzero(seed)
    rows = np.concatenate([i, np.full(len(s_idx), root)])
    cols = np.concatenate([j, s_idx])
    ws = np.concatenate([w, np.full(len(s_idx), _ROOT_WEIGHT)])
    tree = minimum_spanning_tree(coo_matrix((ws, (rows, cols)), shape=(n + 1, n + 1)))
    _, pred = breadth_first_order(tree, root, directed=False, return_predecessors=True)
    # the sign change along each tree edge: the product over the path to the root is
    # the point's sign, by pointer doubling (log2 of the tree's depth rounds)
    parent = np.where(pred < 0, root, pred).astype(np.int64)
    parent[root] = root
    c = np.ones(n + 1)
    inner = parent[:n] != root
    c[:n][inner] = _agreement(points, direction, np.flatnonzero(inner), parent[:n][inner],
                              rule)
    acc = np.where(c < 0, -1.0, 1.0)
    from_root = parent == root
    acc[from_root] = np.append(seed_sign, 1.0)[from_root]  # seeds, and the unreached
    acc[root] = 1.0
    while (parent != root).any():
        acc = acc * acc[parent]
        parent = parent[parent]
    return acc[:n], {"components": int(n_comp), "seeds": int(seed.sum())}


#: The rules of :func:`_agreement`.
RULES = ("edge", "hoppe")


def _agreement(points: np.ndarray, direction: np.ndarray, i: np.ndarray, j: np.ndarray,
               rule: str) -> np.ndarray:
    """How much the lines at ``i`` and ``j`` say their signs agree, in [-1, 1].

    ``"hoppe"``: ``n_i . n_j``. ``"edge"``: the same dot of the two lines projected on the
    plane normal to the edge ``x_j - x_i``, ``n_i . n_j - (e . n_i)(e . n_j)`` with ``e``
    the unit edge. On a smooth sheet the two agree; across a crease, where ``n_i . n_j``
    is near 0 and its sign arbitrary, consistent outward normals lean opposite ways
    along the edge (``(e . n_i)(e . n_j) < 0``, convex and concave creases alike), which
    the projection keeps: a right-angled crease scores 0.5. Between the facing sheets of a
    thin part it is near 0, so the tree avoids those edges instead of trusting them.
    """
    a = np.einsum("ij,ij->i", direction[i], direction[j])
    if rule == "hoppe":
        return a
    if rule != "edge":
        raise InputError(f"orientation rule must be one of {', '.join(RULES)}, got {rule!r}")
    e = points[j] - points[i]
    length = np.sqrt(np.einsum("ij,ij->i", e, e))
    e /= np.where(length > 0, length, 1.0)[:, None]
    return a - np.einsum("ij,ij->i", e, direction[i]) * np.einsum("ij,ij->i", e, direction[j])


def orient_poles(pp: PointPoles, params: PointParams | None = None) -> OrientedPoles:
    """Orient the normal lines of :func:`voroskel.points.poles.point_poles` outward and
    sort its poles into inner and outer ones.

    Parameters
    ----------
    pp : PointPoles
    params : PointParams, optional
        ``neighbors``: k of the neighbour graph.

    Returns
    -------
    OrientedPoles
    """
    params = params or PointParams()
    signs, stats = orientation_signs(pp.points, pp.direction, pp.on_hull, params.neighbors,
                                     params.plane_weight, params.orientation_rule)
    normals = pp.direction * signs[:, None]
    poles, n_fallback = classify_poles(pp.points, normals, pp.plus, pp.direction, pp.minus,
                                       pp.on_hull, pp.tets, pp.centers, pp.radii, pp.usable)
    stats.update(flipped=int((signs < 0).sum()), fallback=int(n_fallback))
    return OrientedPoles(points=pp.points, index=pp.index, normals=normals, poles=poles,
                         stats=stats)


def write_pole_clouds(folder: str | os.PathLike[str], oriented: OrientedPoles
                      ) -> dict[str, int]:
    """Write ``inner_poles.ply`` and ``outer_poles.ply`` (``radius`` and ``index``
    properties, undefined poles left out) into ``folder``; the poles written of each."""
    out = {}
    p = oriented.poles
    for side, X, r in (("inner", p.inner, p.radius_inner), ("outer", p.outer, p.radius_outer)):
        out[side] = write_pole_cloud(Path(folder) / f"{side}_poles.ply", X, r, oriented.index)
    return out
