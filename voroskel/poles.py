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
  the **inner** pole, the other the **outer** one. The distance from ``v`` to a pole
  is the radius of the (approximate) medial ball touching the surface at ``v``.
* An undefined pole is NaN in the position and radius arrays and False in the
  ``*_valid`` masks; nothing is ever made up in its place.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
    """

    inner: np.ndarray
    outer: np.ndarray
    inner_valid: np.ndarray
    outer_valid: np.ndarray
    radius_inner: np.ndarray
    radius_outer: np.ndarray
    on_hull: np.ndarray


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
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The two Voronoi poles ``p+`` and ``p-`` of every point.

    Parameters
    ----------
    points : (n, 3) float array
    tets : (m, 4) int array
        Delaunay tetrahedra.
    centers, radii, ok : arrays (m, 3), (m,), (m,)
        From :func:`voroskel.voronoi.circumcenters`.
    hull_normals, on_hull : arrays (n, 3), (n,)
        From :func:`voroskel.voronoi.hull_vertex_normals`.

    Returns
    -------
    plus : (n, 3) float array
        ``p+``; NaN for hull vertices (at infinity) and points in no tetrahedron.
    plus_dir : (n, 3) float array
        Unit direction from the point to ``p+`` (the hull normal on the hull); zero
        where there is no ``p+`` at all.
    minus : (n, 3) float array
        ``p-``; NaN where undefined.
    minus_radius : (n,) float array
    """
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    r = np.where(ok, radii, -np.inf)
    t_plus = _farthest(n, tets, r)
    has_plus = (t_plus >= 0) & ~on_hull
    plus = np.full((n, 3), np.nan)
    plus[has_plus] = centers[t_plus[has_plus]]
    plus_dir = np.zeros((n, 3))
    d = plus[has_plus] - points[has_plus]
    length = np.linalg.norm(d, axis=1)
    plus_dir[has_plus] = d / np.where(length > 0, length, 1.0)[:, None]
    plus_dir[on_hull] = hull_normals[on_hull]
    # p-: farthest cell vertex on the far side of the plane through v normal to p+ - v.
    other_side = []
    for k in range(4):
        v = tets[:, k]
        side = np.einsum("ij,ij->i", centers - points[v], plus_dir[v])
        other_side.append(ok & (side < 0))
    t_minus = _farthest(n, tets, r, other_side)
    has_minus = t_minus >= 0
    minus = np.full((n, 3), np.nan)
    minus[has_minus] = centers[t_minus[has_minus]]
    minus_radius = np.linalg.norm(minus - points, axis=1)
    return plus, plus_dir, minus, minus_radius


def classify_poles(
    points: np.ndarray,
    normals: np.ndarray,
    plus: np.ndarray,
    plus_dir: np.ndarray,
    minus: np.ndarray,
    on_hull: np.ndarray,
    max_radius: float = np.inf,
) -> Poles:
    """Sort ``p+`` and ``p-`` into inner and outer poles with the outward normals.

    Parameters
    ----------
    points, normals : (n, 3) float arrays
        Vertices and their outward unit normals.
    plus, plus_dir, minus : (n, 3) float arrays
        From :func:`voronoi_poles`.
    on_hull : (n,) bool array
    max_radius : float
        Poles farther than this from their vertex are marked undefined (a guard
        against numerically meaningless Voronoi vertices).

    Returns
    -------
    Poles
    """
    plus_outer = np.einsum("ij,ij->i", plus_dir, normals) > 0
    inner = np.where(plus_outer[:, None], minus, plus)
    outer = np.where(plus_outer[:, None], plus, minus)
    r_in = np.linalg.norm(inner - points, axis=1)
    r_out = np.linalg.norm(outer - points, axis=1)
    in_ok = np.isfinite(r_in) & (r_in <= max_radius)
    out_ok = np.isfinite(r_out) & (r_out <= max_radius)
    inner[~in_ok] = np.nan
    outer[~out_ok] = np.nan
    r_in[~in_ok] = np.nan
    r_out[~out_ok] = np.nan
    return Poles(inner=inner, outer=outer, inner_valid=in_ok, outer_valid=out_ok,
                 radius_inner=r_in, radius_outer=r_out, on_hull=on_hull.copy())
