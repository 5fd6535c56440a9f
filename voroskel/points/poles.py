"""Voronoi poles of a point cloud (Amenta, Bern, Kamvyselis 1998; paper, section 2).

The poles of a point x are the two Voronoi vertices of its cell farthest from it on
either side: ``p+`` the farthest of all (at infinity, in the direction of the outward
hull normal, when x is on the convex hull), ``p-`` the farthest with
``(p- - x) . (p+ - x) < 0``. For a dense sample of a smooth surface the pole vector
``p+ - x`` lies along the surface normal and both poles near the medial axis, so the
poles need points only: the Delaunay backends, circumcenters and pole search of
:mod:`voroskel.skeleton` are used as they are for meshes. Which pole is inner and which
outer needs an orientation: :mod:`voroskel.points.orient`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from voroskel.backends import resolve_backend
from voroskel.errors import counted
from voroskel.mesh.orientation import row_norms
from voroskel.mesh.write import write_ply
from voroskel.params import PointParams  # kept importable from here
from voroskel.points.read import PointCloud, PointCloudError, as_point_cloud
from voroskel.skeleton.poles import voronoi_poles
from voroskel.skeleton.voronoi import circumcenters, delaunay, hull_vertex_normals


@dataclass
class PointPoles:
    """The two Voronoi poles of every distinct point of a cloud.

    Attributes
    ----------
    points : (n, 3) float array
        The distinct points (duplicates merged, :class:`voroskel.points.read.PointCloud`).
    index : (n,) int array
        The input row of each point.
    plus, minus : (n, 3) float arrays
        ``p+`` (NaN on the hull: at infinity) and ``p-`` (NaN where undefined).
    direction : (n, 3) float array
        Unit direction from the point to ``p+`` (the outward hull normal on the hull):
        the estimate of the normal's line, of either sign; zero where the point is in
        no tetrahedron.
    radius_plus, radius_minus : (n,) float arrays
        ``|p± - x|``, the medial radii (inf for ``p+`` on the hull, NaN if undefined).
    plus_valid, minus_valid : (n,) bool arrays
        The pole is a finite Voronoi vertex.
    on_hull : (n,) bool array
    backend : str
        The Delaunay backend that ran.
    stats : dict
        ``points``, ``merged_duplicates``, ``tetrahedra``, ``hull_points``,
        ``non_delaunay_tetrahedra``, ``without_minus``.
    tets, centers, radii, usable : arrays
        The tetrahedra, their circumcenters and radii, and those allowed as poles (for
        the orientation's fallback pole choice).
    """

    points: np.ndarray
    index: np.ndarray
    plus: np.ndarray
    minus: np.ndarray
    direction: np.ndarray
    radius_plus: np.ndarray
    radius_minus: np.ndarray
    plus_valid: np.ndarray
    minus_valid: np.ndarray
    on_hull: np.ndarray
    backend: str
    stats: dict[str, int]
    tets: np.ndarray = field(repr=False)
    centers: np.ndarray = field(repr=False)
    radii: np.ndarray = field(repr=False)
    usable: np.ndarray = field(repr=False)

    def __repr__(self) -> str:
        return (f"PointPoles({counted(len(self.points), 'point')}, "
                f"{int(self.on_hull.sum()):,} on the hull, "
                f"{int(self.minus_valid.sum()):,} with p-, backend {self.backend!r})")


def point_poles(P: Any, backend: str = "auto", params: PointParams | None = None
                ) -> PointPoles:
    """The Voronoi poles ``p+`` and ``p-`` of every point of a cloud.

    Parameters
    ----------
    P : (n, 3) array-like or PointCloud
        The points (checked and duplicates merged by
        :func:`voroskel.points.read.as_point_cloud` unless already a PointCloud).
    backend : str
        Delaunay backend (:data:`voroskel.backends.BACKENDS` key or ``"auto"``).
    params : PointParams, optional

    Returns
    -------
    PointPoles

    Raises
    ------
    PointCloudError
        If the cloud cannot give a Delaunay tetrahedralization.
    InputError
        If the backend is unknown or not installed.
    """
    params = params or PointParams()
    cloud = P if isinstance(P, PointCloud) else as_point_cloud(
        P, merge_tolerance=params.merge_tolerance)
    X = cloud.points
    name = resolve_backend(backend)
    tri = delaunay(X, name)
    if len(tri.missing):  # merged duplicates are distinct to the tolerance of the backend
        raise PointCloudError(f"{counted(len(tri.missing), 'point')} of {len(X):,} left out "
                              f"of the Delaunay tetrahedralization by {name} (nearly "
                              "coincident with another point)")
    centers, radii, ok = circumcenters(X, tri.tets, params.degenerate_tolerance)
    hull_normals, on_hull = hull_vertex_normals(X, tri.hull_facets)
    neighbors = None if tri.exact else tri.neighbors
    plus, direction, minus, usable, check = voronoi_poles(
        X, tri.tets, centers, radii, ok, hull_normals, on_hull, neighbors, params.max_checks)
    r_plus = np.where(on_hull, np.inf, row_norms(plus - X))
    r_minus = row_norms(minus - X)
    plus_valid, minus_valid = np.isfinite(r_plus), np.isfinite(r_minus)
    stats = {"points": len(X), "merged_duplicates": cloud.n_merged,
             "tetrahedra": len(tri.tets), "hull_points": int(on_hull.sum()),
             "non_delaunay_tetrahedra": int(check["non_delaunay_tetrahedra"]),
             "without_minus": int((~minus_valid).sum())}
    return PointPoles(points=X, index=cloud.index, plus=plus, minus=minus,
                      direction=direction, radius_plus=r_plus, radius_minus=r_minus,
                      plus_valid=plus_valid, minus_valid=minus_valid, on_hull=on_hull,
                      backend=name, stats=stats, tets=tri.tets, centers=centers, radii=radii,
                      usable=usable)


def write_pole_cloud(path: str | os.PathLike[str], poles: np.ndarray, radius: np.ndarray,
                     index: np.ndarray | None = None) -> int:
    """Write poles as a PLY point cloud with ``radius`` and ``index`` vertex properties.

    Parameters
    ----------
    path : path-like
        Target, e.g. ``inner_poles.ply``.
    poles : (n, 3) float array
        One pole per point, NaN where undefined (those rows are left out).
    radius : (n,) float array
        The medial radius of each pole.
    index : (n,) int array, optional
        The input point of each row (default ``0 .. n-1``), written as ``index``.

    Returns
    -------
    int
        Poles written.
    """
    poles = np.asarray(poles, dtype=np.float64)
    radius = np.asarray(radius, dtype=np.float64)
    index = np.arange(len(poles)) if index is None else np.asarray(index)
    keep = np.isfinite(poles).all(axis=1) & np.isfinite(radius)
    write_ply(path, poles[keep], vertex_data={"radius": radius[keep],
                                              "index": index[keep].astype(np.int32)})
    return int(keep.sum())
