"""Surface reconstruction from a point cloud's Delaunay: the Cocone.

After Amenta, Choi, Dey and Leekha ("A simple algorithm for homeomorphic surface
reconstruction", 2000/2002). The *cocone* of a sample point ``p`` is the set of points
``y`` whose direction ``y - p`` makes an angle of at least ``pi/2 - theta`` with the
pole vector's line at ``p`` (a thick double cone around the estimated tangent plane).
A Delaunay triangle is a *candidate* when its dual Voronoi edge meets the cocones of
all three of its vertices: for a dense sample of a smooth surface the candidates
contain a surface homeomorphic to it and lie close to its tangent planes. The
candidates are then pruned of triangles at *sharp* edges (all incident candidates on
one side of the edge, a dihedral gap above ``3 pi/2``), repeatedly, and a manifold is
extracted: per directed edge the triangle agreeing best with the oriented point normals
(:func:`voroskel.points.orient.orient_poles`), then
:func:`voroskel.mesh.repair.repair_mesh` for what a half-edge mesh cannot hold. The
vertices of the result are the cloud's points themselves (no new ones), so the mesh
pipeline can run on a cloud through this connectivity.

Where the sample is too sparse for the feature size (sharp creases, thin parts) the
Cocone leaves holes (the sharp-edge pruning erodes them): :func:`cocone_surface` counts
the points left without a triangle and the boundary edges.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from voroskel.errors import InputError
from voroskel.params import CoconeParams  # kept importable from here
from voroskel.points.poles import PointPoles

#: The four faces of a tetrahedron, face ``i`` opposite corner ``i``.
_TET_FACES = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])


class CoconeError(InputError):
    """The Cocone cannot run on this input."""


def _face_keys(faces: np.ndarray, n: int) -> np.ndarray:
    """One int64 per sorted vertex triple (``n**3`` fits for up to 2 million points)."""
    f = faces.astype(np.int64)
    return (f[:, 0] * n + f[:, 1]) * n + f[:, 2]


def delaunay_faces(tets: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The triangles of a tetrahedralization, each once, with the tetrahedra sharing it.

    Parameters
    ----------
    tets : (t, 4) int array
    n : int
        Number of points.

    Returns
    -------
    faces : (m, 3) int64 array
        Sorted vertex triples.
    tet_pair : (m, 2) int64 array
        The one or two tetrahedra of each triangle (-1 for the second of a hull face).
    opposite : (m,) int64 array
        The corner of the first tetrahedron not on the triangle.
    """
    t = len(tets)
    if n >= 2_000_000:
        raise CoconeError(f"the Cocone handles up to 2,000,000 points, got {n:,}")
    all_faces = np.sort(tets[:, _TET_FACES], axis=2).reshape(-1, 3)
    keys = _face_keys(all_faces, n)
    order = np.argsort(keys, kind="stable")
    sk = keys[order]
    first = np.flatnonzero(np.r_[True, sk[1:] != sk[:-1]])
    counts = np.diff(np.r_[first, len(sk)])
    if counts.max(initial=0) > 2:
        raise CoconeError("a triangle is shared by more than two tetrahedra (the Delaunay "
                          "tetrahedralization is broken)")
    inst0 = order[first]
    inst1 = np.where(counts == 2, order[np.minimum(first + 1, len(sk) - 1)], -1)
    tet_pair = np.stack([inst0 // 4, np.where(inst1 >= 0, inst1 // 4, -1)], 1)
    opposite = tets.reshape(-1)[inst0].astype(np.int64) if t else np.zeros(0, np.int64)
    return all_faces[inst0].astype(np.int64), tet_pair.astype(np.int64), opposite


def _segment_meets_cocone(p: np.ndarray, line: np.ndarray, A: np.ndarray, d: np.ndarray,
                          lo: np.ndarray, hi: np.ndarray, sin_theta: float) -> np.ndarray:
    """Whether ``A + t d`` for some ``t`` in ``[lo, hi]`` lies in the cocone of ``p``.

    ``y`` is in the cocone iff ``f = (l.(y-p))^2 - sin^2(theta) |y-p|^2 <= 0`` (``l``
    the unit line): along the segment ``f`` is a quadratic ``alpha t^2 + beta t + gamma``
    in ``t``, whose minimum over the interval is at an end or at its vertex: exact.
    ``lo`` is 0 or -inf, ``hi`` 1 or inf.
    """
    a = A - p
    s2 = sin_theta**2
    la, ld = np.einsum("ij,ij->i", line, a), np.einsum("ij,ij->i", line, d)
    alpha = ld**2 - s2 * np.einsum("ij,ij->i", d, d)
    beta = 2 * (la * ld - s2 * np.einsum("ij,ij->i", a, d))
    gamma = la**2 - s2 * np.einsum("ij,ij->i", a, a)
    lo_fin, hi_fin = np.isfinite(lo), np.isfinite(hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        f_lo = np.where(lo_fin, alpha * lo**2 + beta * np.where(lo_fin, lo, 0) + gamma, np.inf)
        f_hi = np.where(hi_fin, alpha * np.where(hi_fin, hi, 0)**2
                        + beta * np.where(hi_fin, hi, 0) + gamma, np.inf)
        tv = -beta / (2 * alpha)
        f_v = np.where((alpha > 0) & (tv >= lo) & (tv <= hi), gamma - beta**2 / (4 * alpha),
                       np.inf)
    # an unbounded end: f goes to -inf there unless the quadratic opens upward (or is
    # constant); a linear f (alpha = 0) goes to -inf on the side where it decreases
    down = ((~hi_fin) & ((alpha < 0) | ((alpha == 0) & (beta < 0))))
    down |= ((~lo_fin) & ((alpha < 0) | ((alpha == 0) & (beta > 0))))
    ok = np.linalg.norm(line, axis=1) > 0  # a point in no tetrahedron has no line
    return ok & (down | (np.minimum(np.minimum(f_lo, f_hi), f_v) <= 0))


def cocone_candidates(X: np.ndarray, line: np.ndarray, tets: np.ndarray, centers: np.ndarray,
                      theta: float = np.pi / 8) -> tuple[np.ndarray, dict[str, int]]:
    """The Delaunay triangles whose dual Voronoi edge meets the cocones of their corners.

    The dual of an interior triangle is the segment between its two tetrahedra's
    circumcenters; of a hull triangle, the ray from its one circumcenter away from the
    tetrahedron's fourth corner. Where a circumcenter is undefined (a flat tetrahedron,
    NaN) the dual is taken as the whole line through the triangle's circumcenter normal
    to it (a superset: flat tetrahedra are rare and their centres far along it).

    Parameters
    ----------
    X : (n, 3) float array
    line : (n, 3) float array
        Unit pole-vector line per point (zero where none).
    tets : (t, 4) int array
    centers : (t, 3) float array
        Circumcenters (NaN for degenerate tetrahedra).
    theta : float
        Cocone half-opening (radians).

    Returns
    -------
    faces : (m, 3) int64 array
        The candidates (sorted vertex triples).
    stats : dict
        ``delaunay_triangles``, ``hull_triangles``, ``line_duals`` (triangles with an
        undefined circumcenter), ``candidates``.
    """
    faces, pair, opp = delaunay_faces(tets, len(X))
    a, b, c = X[faces[:, 0]], X[faces[:, 1]], X[faces[:, 2]]
    nrm = np.cross(b - a, c - a)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    hull = pair[:, 1] < 0
    A = centers[pair[:, 0]]
    B = np.where(hull[:, None], np.nan, centers[np.maximum(pair[:, 1], 0)])
    # ray away from the fourth corner
    out = np.where((np.einsum("ij,ij->i", nrm, X[opp] - a) > 0)[:, None], -nrm, nrm)
    bad = ~np.isfinite(A).all(1) | (~hull & ~np.isfinite(B).all(1))
    d = np.where(hull[:, None], out, B - A)
    lo = np.zeros(len(faces))
    hi = np.where(hull, np.inf, 1.0)
    if bad.any():  # the line through the triangle's circumcenter
        ab, ac = b[bad] - a[bad], c[bad] - a[bad]
        w = np.cross(ab, ac)
        num = (np.einsum("ij,ij->i", ac, ac)[:, None] * np.cross(w, ab)
               + np.einsum("ij,ij->i", ab, ab)[:, None] * np.cross(ac, w))
        cc = a[bad] + num / np.maximum(2 * np.einsum("ij,ij->i", w, w), 1e-300)[:, None]
        A[bad], d[bad], lo[bad], hi[bad] = cc, nrm[bad], -np.inf, np.inf
    s = np.sin(theta)
    keep = np.ones(len(faces), dtype=bool)
    for k in range(3):  # the three corners, each test vectorised over all triangles
        v = faces[:, k]
        keep &= _segment_meets_cocone(X[v], line[v], A, d, lo, hi, s)
    stats = {"delaunay_triangles": len(faces), "hull_triangles": int(hull.sum()),
             "line_duals": int(bad.sum()), "candidates": int(keep.sum())}
    return faces[keep], stats


def _edge_incidence(F: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per side of every triangle: its undirected edge id, triangle, third vertex."""
    i = F[:, [0, 1, 2]].reshape(-1)
    j = F[:, [1, 2, 0]].reshape(-1)
    k = F[:, [2, 0, 1]].reshape(-1)
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    _, edge = np.unique(lo * n + hi, return_inverse=True)
    tri = np.repeat(np.arange(len(F)), 3)
    return edge.reshape(-1), tri, np.stack([lo, hi, k], 1)


def sharp_edge_triangles(X: np.ndarray, F: np.ndarray, sharp_gap: float = 1.5 * np.pi,
                         boundary: bool = True) -> np.ndarray:
    """(m,) bool: the triangles with an edge where the incident triangles of ``F`` leave
    a dihedral gap above ``sharp_gap`` (an edge of one triangle leaves ``2 pi``: sharp
    only with ``boundary``)."""
    if len(F) == 0:
        return np.zeros(0, dtype=bool)
    edge, tri, v = _edge_incidence(F, len(X))
    p, q, r = X[v[:, 0]], X[v[:, 1]], X[v[:, 2]]
    e = q - p
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    # a frame normal to each edge, the same for all its triangles (it depends only on e)
    axis = np.eye(3)[np.argmin(np.abs(e), axis=1)]
    u = np.cross(e, axis)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.cross(e, u)
    t = r - p
    ang = np.arctan2(np.einsum("ij,ij->i", t, w), np.einsum("ij,ij->i", t, u))
    order = np.lexsort((ang, edge))
    se, sa = edge[order], ang[order]
    start = np.flatnonzero(np.r_[True, se[1:] != se[:-1]])
    end = np.r_[start[1:], len(se)] - 1
    gaps = np.diff(sa)
    gaps = np.where(se[1:] == se[:-1], gaps, 0.0)
    inner = np.maximum.reduceat(np.r_[gaps, 0.0], start) if len(gaps) else np.zeros(len(start))
    wrap = 2 * np.pi - (sa[end] - sa[start])
    sharp_edge = np.maximum(inner, wrap) > sharp_gap
    if not boundary:
        sharp_edge &= end > start
    bad = np.zeros(len(F), dtype=bool)
    bad[tri[sharp_edge[edge]]] = True  # edge ids are 0.. in sorted order: group = id
    return bad


def _select_manifold(X: np.ndarray, F: np.ndarray, normals: np.ndarray
                     ) -> tuple[np.ndarray, int]:
    """Orient the triangles by the point normals and keep, per directed edge, one
    triangle: greedily, those agreeing best with the normals first. Returns the
    triangles kept and the number dropped."""
    if len(F) == 0:
        return F, 0
    a, b, c = X[F[:, 0]], X[F[:, 1]], X[F[:, 2]]
    fn = np.cross(b - a, c - a)
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
    dots = np.einsum("fj,fkj->fk", fn, normals[F])
    flip = dots.sum(1) < 0
    F = np.where(flip[:, None], F[:, [0, 2, 1]], F)
    score = np.where(flip[:, None], -dots, dots).mean(1)
    key = F.reshape(-1) * len(X) + F[:, [1, 2, 0]].reshape(-1)
    # greedy by agreement, in parallel rounds: a live triangle best on each of its
    # directed edges is kept and removes the live ones sharing a directed edge with it
    # (the sequential greedy's result; a flat tetrahedron's two splits resolve to one)
    _, group = np.unique(key, return_inverse=True)
    group = group.reshape(-1, 3)
    m, n_groups = len(F), int(group.max()) + 1
    rank = np.empty(m, dtype=np.int64)
    rank[np.lexsort((np.arange(m), -score))] = np.arange(m)  # 0 = best, ties by index
    alive = np.ones(m, dtype=bool)
    while True:
        idx = np.flatnonzero(alive)
        count = np.bincount(group[idx].ravel(), minlength=n_groups)
        if count.max() <= 1:
            break
        best = np.full(n_groups, m, dtype=np.int64)
        np.minimum.at(best, group[idx].ravel(), np.repeat(rank[idx], 3))
        win = alive & (best[group] == rank[:, None]).all(1)
        taken = np.zeros(n_groups, dtype=bool)
        taken[group[win].ravel()] = True
        alive &= win | ~taken[group].any(1)  # the overall best live one always wins
    return F[alive], int((~alive).sum())


def cocone_surface(P: Any, poles: PointPoles, normals: np.ndarray | None = None,
                   params: CoconeParams | None = None) -> tuple[np.ndarray, dict[str, Any]]:
    """Reconstruct a triangle mesh on the points of a cloud by the Cocone.

    Parameters
    ----------
    P : (n, 3) array-like
        The points; must be ``poles.points`` (the distinct points the poles were
        computed for): checked.
    poles : PointPoles
        From :func:`voroskel.points.poles.point_poles` (its tetrahedra, circumcenters
        and pole-vector lines are reused).
    normals : (n, 3) float array, optional
        Oriented (outward) point normals: orient the triangles and choose between the
        candidates at an edge. Default: ``orient_poles(poles).normals``
        (:func:`voroskel.points.orient.orient_poles`).
    params : CoconeParams, optional

    Returns
    -------
    F : (m, 3) int64 array
        Triangles indexing ``poles.points`` (consistently oriented, edge-manifold).
    info : dict
        ``delaunay_triangles``, ``hull_triangles``, ``line_duals``, ``candidates``;
        ``pruned_sharp`` and ``prune_rounds``; ``dropped_manifold`` (triangles beyond
        the best per edge); ``repair_removed`` (duplicates, degenerate and non-manifold
        triangles :func:`~voroskel.mesh.repair.repair_mesh` dropped), ``flipped``;
        ``triangles``, ``points_without_triangle``, ``boundary_edges``,
        ``components``, ``euler``; ``seconds`` per step.

    Raises
    ------
    CoconeError
        If the points are not the poles' points, or no triangle survives.
    """
    from voroskel.mesh.repair import repair_mesh

    params = params or CoconeParams()
    X = np.asarray(P, dtype=np.float64)
    if X.shape != poles.points.shape or not np.array_equal(X, poles.points):
        raise CoconeError("the points are not those of the poles (pass poles.points)")
    if normals is None:
        from voroskel.points.orient import orient_poles

        normals = orient_poles(poles).normals
    else:
        normals = np.asarray(normals, dtype=np.float64)
        if normals.shape != X.shape:
            raise CoconeError(f"normals must be (n, 3) like the points, got {normals.shape}")
    n = len(X)
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    F, info = cocone_candidates(X, poles.direction, poles.tets, poles.centers, params.theta)
    info = dict(info)
    seconds["candidates"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rounds, pruned, one_sided = 0, 0, True
    while rounds < params.max_prune_rounds:
        one_sided = one_sided and rounds < params.boundary_rounds
        bad = sharp_edge_triangles(X, F, params.sharp_gap, one_sided)
        if not bad.any():
            if not one_sided:
                break
            one_sided = False  # no flap left: on to the two-sided rule
            continue
        pruned += int(bad.sum())
        F = F[~bad]
        rounds += 1
    info.update(pruned_sharp=pruned, prune_rounds=rounds)
    seconds["prune"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    F, dropped = _select_manifold(X, F, normals)
    info["dropped_manifold"] = dropped
    if len(F) == 0:
        raise CoconeError("no Cocone triangle survived (the sample is too sparse or noisy)")
    V2, F2, report = repair_mesh(X, F)
    # repair keeps vertex positions (merging only those closer than its tolerance) and
    # drops unused ones in order: map its vertices back to the points by position
    from scipy.spatial import cKDTree

    dist, back = cKDTree(X).query(V2)
    assert dist.max(initial=0.0) <= 1e-9 * max(np.ptp(X, axis=0).max(), 1.0)
    F = back[F2].astype(np.int64)
    seconds["manifold"] = time.perf_counter() - t0
    used = np.zeros(n, dtype=bool)
    used[F.ravel()] = True
    n_edges = len(F) * 3 - (len(F) * 3 - report.boundary_edges) // 2
    info.update(
        repair_removed=int(report.removed_duplicate_faces + report.removed_degenerate_faces
                           + report.removed_nonmanifold_faces),
        flipped=int(report.flipped_faces), triangles=len(F),
        points_without_triangle=int(n - used.sum()), boundary_edges=int(report.boundary_edges),
        components=int(report.components), euler=int(used.sum() - n_edges + len(F)),
        seconds=seconds)
    return F, info
