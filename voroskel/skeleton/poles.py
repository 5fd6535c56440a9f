"""Voronoi poles of every vertex and their inner/outer classification.

Paper, section 2, after Amenta, Bern and Kamvyselis (SIGGRAPH 1998).

Conventions
-----------
* ``p+`` of a vertex ``v`` is the vertex of its Voronoi cell farthest from ``v``. If
  ``v`` is on the convex hull its cell is unbounded and ``p+`` lies at infinity in
  the direction of the hull's outward normal at ``v``: it is *undefined* (NaN), and
  only its direction is kept.
* ``p-`` is the farthest cell vertex on the other side: ``(p- - v) . (p+ - v) < 0``
  (with the direction at infinity for hull vertices). It is undefined when no cell
  vertex is on that side.
* The outward surface normal ``n`` sorts them: the pole with ``(p - v) . n < 0`` is
  the **inner** pole, the other the **outer** one. Where both fall on one side of
  the tangent plane (a fraction of a percent of the vertices, in thin parts), the
  tangent plane itself splits the cell: see :func:`classify_poles`. The distance
  from ``v`` to a pole is the radius of the (approximate) medial ball touching the surface at ``v``.
* An undefined pole is NaN in the position and radius arrays and False in the
  ``*_valid`` masks; nothing is ever made up in its place.
* Every pole is checked to be a locally Delaunay circumcenter: the ball centred at
  it through its vertex holds none of the four vertices opposite it in the
  neighbouring tetrahedra (to a relative 1e-6 of its radius). A backend that merges
  nearly cospherical points and triangulates the merged cells may return tetrahedra
  that are not Delaunay; one whose centre fails the check is dropped and the poles
  of its vertices are chosen again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voroskel import _native
from voroskel.errors import InputError
from voroskel.mesh.orientation import row_norms
from voroskel.params import Params


@dataclass
class Poles:
    """Inner and outer Voronoi poles of ``n`` surface vertices.

    Attributes
    ----------
    inner, outer : (n, 3) float arrays
        Pole positions, NaN where undefined.
    inner_valid, outer_valid : (n,) bool arrays
    radius_inner, radius_outer : (n,) float arrays
        Distance from the vertex to its pole, NaN where undefined.
    on_hull : (n,) bool array
        Vertex on the convex hull (its ``p+`` is at infinity).
    normals : (n, 3) float array or None
        The outward unit normals that sorted the poles (set by the pipeline).
    """

    inner: np.ndarray
    outer: np.ndarray
    inner_valid: np.ndarray
    outer_valid: np.ndarray
    radius_inner: np.ndarray
    radius_outer: np.ndarray
    on_hull: np.ndarray
    normals: np.ndarray | None = None

    def side(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        """``(positions, valid)`` of the inner or the outer poles."""
        if side == "inner":
            return self.inner, self.inner_valid
        if side == "outer":
            return self.outer, self.outer_valid
        raise InputError(f"side must be 'inner' or 'outer', got {side!r}")


def _farthest(
    n: int, tets: np.ndarray, radii: np.ndarray, allowed: list[np.ndarray] | None = None
) -> np.ndarray:
    """Index of the incident tetrahedron of largest radius for every point, -1 if none.

    ``allowed[k]`` masks which tetrahedra may be chosen for their k-th corner.
    Ties go to the lowest tetrahedron index, so the choice does not depend on order
    of evaluation.
    """
    m = len(tets)
    best_r = np.full(n, -np.inf)
    cand = [np.where(allowed[k], radii, -np.inf) if allowed is not None else radii
            for k in range(4)]
    for k in range(4):  # the four corners of each tetrahedron
        np.maximum.at(best_r, tets[:, k], cand[k])
    best_t = np.full(n, m, dtype=np.int64)
    idx = np.arange(m)
    for k in range(4):
        hit = (cand[k] == best_r[tets[:, k]]) & np.isfinite(cand[k])
        np.minimum.at(best_t, tets[hit, k], idx[hit])
    best_t[best_t == m] = -1
    return best_t


def voronoi_poles(
    points: np.ndarray,
    tets: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    ok: np.ndarray,
    hull_normals: np.ndarray,
    on_hull: np.ndarray,
    neighbors: np.ndarray | None = None,
    max_checks: int = Params.empty_ball_rounds,
    tolerance: float = Params.empty_ball_tolerance,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, int]]:
    """The two Voronoi poles ``p+`` and ``p-`` of every point.

    Parameters
    ----------
    points : (n, 3) float array
    tets : (m, 4) int array
        Delaunay tetrahedra.
    centers, radii, ok : arrays (m, 3), (m,), (m,)
        From :func:`voroskel.skeleton.voronoi.circumcenters`.
    hull_normals, on_hull : arrays (n, 3), (n,)
        From :func:`voroskel.skeleton.voronoi.hull_vertex_normals`.
    neighbors : (m, 4) int array, optional
        ``neighbors[t, k]``: the tetrahedron across the face opposite corner k of t,
        -1 on the hull. Without it the Delaunay check is skipped.
    max_checks : int
        Rounds of the empty-ball check (each drops the tetrahedra that fail it).
    tolerance : float
        A point is inside a ball when nearer its centre than ``(1 - tolerance)`` times
        the radius (``Params.empty_ball_tolerance``).

    Returns
    -------
    plus : (n, 3) float array
        ``p+``; NaN for hull vertices (at infinity) and points in no tetrahedron.
    plus_dir : (n, 3) float array
        Unit direction from the point to ``p+`` (the hull normal on the hull); zero
        where there is no ``p+`` at all.
    minus : (n, 3) float array
        ``p-``; NaN where undefined.
    usable : (m,) bool array
        Tetrahedra whose circumcenters passed the checks (``ok`` and empty ball).
    stats : dict
        ``non_delaunay_tetrahedra``: tetrahedra dropped by the empty-ball check.
    """
    points = np.asarray(points, dtype=np.float64)
    usable = ok.copy()
    dropped = 0
    for _ in range(max_checks):
        plus, plus_dir, minus, t_plus, t_minus = _poles_once(
            points, tets, centers, radii, usable, hull_normals, on_hull)
        if neighbors is None:
            break
        # the chosen tetrahedra, sorted: a mask over them (np.unique sorts 2n indices,
        # ten times slower at 2 M vertices)
        mask = np.zeros(len(tets), dtype=bool)
        mask[t_plus[(t_plus >= 0) & ~on_hull]] = True
        mask[t_minus[t_minus >= 0]] = True
        chosen = np.flatnonzero(mask)
        bad = chosen[~_locally_delaunay(points, tets, neighbors, centers, radii, chosen,
                                        tolerance)]
        if len(bad) == 0:
            break
        usable[bad] = False
        dropped += len(bad)
    return plus, plus_dir, minus, usable, {"non_delaunay_tetrahedra": dropped}


def _locally_delaunay(
    points: np.ndarray, tets: np.ndarray, neighbors: np.ndarray, centers: np.ndarray,
    radii: np.ndarray, chosen: np.ndarray, tolerance: float,
) -> np.ndarray:
    """For each chosen tetrahedron: no opposite neighbour vertex inside its circumsphere."""
    mod = _native.compiled("_poles")
    if mod is not None:
        (P, C, R), (T, N) = _c64(points, centers, radii), _c32(tets, neighbors)
        return mod.locally_delaunay(P, T, N, C, R, np.ascontiguousarray(chosen, dtype=np.int64),
                                    tolerance)
    good = np.ones(len(chosen), dtype=bool)
    for k in range(4):  # the four faces of each chosen tetrahedron
        nb = neighbors[chosen, k]
        has = nb >= 0
        t, nb = chosen[has], nb[has]
        # the corner of nb opposite the shared face is the one whose neighbour is t
        j = np.argmax(neighbors[nb] == t[:, None], axis=1)
        opp = tets[nb, j]
        dist = row_norms(points[opp] - centers[t])
        good[np.flatnonzero(has)[dist < radii[t] * (1.0 - tolerance)]] = False
    return good


def _sides(points: np.ndarray, tets: np.ndarray, centers: np.ndarray, directions: np.ndarray,
           chunk: int = 1 << 14) -> list[np.ndarray]:
    """``(c_t - v) . d_v`` for each corner v of each tetrahedron t, one array per corner.

    In cache-sized chunks of tetrahedra, so each chunk of centres is read once for its
    four corners.
    """
    offset = np.einsum("ij,ij->i", points, directions)
    m = len(tets)
    out = [np.empty(m) for _ in range(4)]
    for s in range(0, m, chunk):
        sl = slice(s, s + chunk)
        c, t = centers[sl], tets[sl]
        for k in range(4):  # the four corners
            v = t[:, k]
            np.subtract(np.einsum("ij,ij->i", c, directions[v]), offset[v], out=out[k][sl])
    return out


def _poles_once(
    points: np.ndarray, tets: np.ndarray, centers: np.ndarray, radii: np.ndarray,
    usable: np.ndarray, hull_normals: np.ndarray, on_hull: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n = len(points)
    r = np.where(usable & np.isfinite(radii), radii, -np.inf)
    mod = _native.compiled("_poles")
    t_plus = mod.farthest(n, *_c32(tets), r) if mod is not None else _farthest(n, tets, r)
    has_plus = (t_plus >= 0) & ~on_hull
    plus = _centres_of(centers, t_plus, has_plus)
    # row by row (NaN rows where there is no p+): the same doubles as on the subset
    d = plus - points
    length = row_norms(d)
    plus_dir = d / np.where(length > 0, length, 1.0)[:, None]
    plus_dir[~has_plus] = 0.0
    plus_dir[on_hull] = hull_normals[on_hull]
    # p-: farthest cell vertex on the far side of the plane through v normal to p+ - v.
    if mod is not None:
        t_minus = mod.farthest(n, *_c32(tets), r, -1, *_c64(centers, points, plus_dir))
    else:
        other_side = [usable & (s < 0) for s in _sides(points, tets, centers, plus_dir)]
        t_minus = _farthest(n, tets, r, other_side)
    minus = _centres_of(centers, t_minus, t_minus >= 0)
    return plus, plus_dir, minus, t_plus, t_minus


def _c32(*arrays: np.ndarray) -> list[np.ndarray]:
    """C-contiguous int32 copies (where needed) for the compiled kernels."""
    return [np.ascontiguousarray(a, dtype=np.int32) for a in arrays]


def _c64(*arrays: np.ndarray) -> list[np.ndarray]:
    """C-contiguous float64 copies (where needed) for the compiled kernels."""
    return [np.ascontiguousarray(a, dtype=np.float64) for a in arrays]


def _centres_of(centers: np.ndarray, t: np.ndarray, defined: np.ndarray) -> np.ndarray:
    """``centers[t]`` row by row, NaN where not ``defined`` (a take, not a masked copy)."""
    out = centers.take(np.maximum(t, 0), axis=0)
    out[~defined] = np.nan
    return out


def classify_poles(
    points: np.ndarray,
    normals: np.ndarray,
    plus: np.ndarray,
    plus_dir: np.ndarray,
    minus: np.ndarray,
    on_hull: np.ndarray,
    tets: np.ndarray | None = None,
    centers: np.ndarray | None = None,
    radii: np.ndarray | None = None,
    usable: np.ndarray | None = None,
) -> tuple[Poles, int]:
    """Sort ``p+`` and ``p-`` into inner and outer poles with the outward normals.

    Parameters
    ----------
    points, normals : (n, 3) float arrays
        Vertices and their outward unit normals.
    plus, plus_dir, minus : (n, 3) float arrays
        From :func:`voronoi_poles`.
    on_hull : (n,) bool array
    tets, centers, radii, usable : arrays, optional
        The tetrahedra, their circumcenters and radii, and the mask of those allowed
        as poles (from :func:`voronoi_poles`). When given, a vertex whose pole lies on
        the wrong side of its tangent plane for its role gets, for that role, the
        farthest cell vertex on the right side instead (see Notes).

    Returns
    -------
    poles : Poles
    n_fallback : int
        Vertices whose poles came from the tangent-plane fallback.

    Notes
    -----
    ``p-`` is chosen on the far side of the plane normal to ``p+ - v``, so where the
    surface normal leans far from that direction (thin parts such as ears, sharp
    corners of the hull) ``p+`` and ``p-`` can both lie on the same side of the
    tangent plane: one of them is then not a pole of the role the normal gives it.
    For those few vertices the inner pole is taken as the farthest cell vertex
    with ``(c - v) . n < 0`` and the outer as the farthest with ``(c - v) . n > 0``
    (at infinity on the hull); for a bounded cell both always exist.
    """
    plus_outer = np.einsum("ij,ij->i", plus_dir, normals) > 0
    inner = np.where(plus_outer[:, None], minus, plus)
    outer = np.where(plus_outer[:, None], plus, minus)
    with np.errstate(invalid="ignore"):
        in_wrong = np.einsum("ij,ij->i", inner - points, normals) >= 0
        out_wrong = np.einsum("ij,ij->i", outer - points, normals) <= 0
    # hull vertices: the outer pole is at infinity, which is on the right side
    # exactly when the hull normal leans the same way as the surface normal
    out_wrong &= ~(on_hull & plus_outer)
    fallback = in_wrong | out_wrong
    n_fallback = 0
    if tets is not None and fallback.any():
        assert centers is not None and radii is not None and usable is not None
        # only the cells of the few fallback vertices matter
        # the corners of fallback vertices are few: find them in the flat corner list
        near = np.unique(np.flatnonzero(fallback[tets.ravel()]) // 4)
        sub, c_sub = tets[near], centers[near]
        r = np.where(usable[near] & np.isfinite(radii[near]), radii[near], -np.inf)
        n = len(points)
        mod = _native.compiled("_poles")
        if mod is not None:
            args = (n, *_c32(sub), r)
            t_in = mod.farthest(*args, -1, *_c64(c_sub, points, normals))
            t_out = mod.farthest(*args, 1, *_c64(c_sub, points, normals))
        else:
            sides = _sides(points, sub, c_sub, normals)
            t_in = _farthest(n, sub, r, [np.isfinite(r) & (sd < 0) for sd in sides])
            t_out = _farthest(n, sub, r, [np.isfinite(r) & (sd > 0) for sd in sides])
        t_in = np.where(t_in >= 0, near[np.maximum(t_in, 0)], -1)
        t_out = np.where(t_out >= 0, near[np.maximum(t_out, 0)], -1)
        fb_in = fallback & (t_in >= 0)
        fb_out = fallback & (t_out >= 0) & ~on_hull
        inner[fallback] = np.nan
        inner[fb_in] = centers[t_in[fb_in]]
        keep_inf = fallback & on_hull & plus_outer
        outer[fallback & ~keep_inf] = np.nan
        outer[fb_out] = centers[t_out[fb_out]]
        n_fallback = int(fallback.sum())
        with np.errstate(invalid="ignore"):
            in_wrong = np.einsum("ij,ij->i", inner - points, normals) >= 0
            out_wrong = np.einsum("ij,ij->i", outer - points, normals) <= 0
    r_in = row_norms(inner - points)
    r_out = row_norms(outer - points)
    in_ok = np.isfinite(r_in) & ~in_wrong
    out_ok = np.isfinite(r_out) & ~out_wrong
    inner[~in_ok] = np.nan
    outer[~out_ok] = np.nan
    r_in[~in_ok] = np.nan
    r_out[~out_ok] = np.nan
    poles = Poles(inner=inner, outer=outer, inner_valid=in_ok, outer_valid=out_ok,
                  radius_inner=r_in, radius_outer=r_out, on_hull=on_hull.copy(),
                  normals=normals)
    return poles, n_fallback
