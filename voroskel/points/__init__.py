"""Point clouds: reading them, their Voronoi poles, outward normals without given normals.

:func:`read_points` / :func:`as_points` check a cloud and merge its duplicates;
:func:`point_poles` finds ``p+`` and ``p-`` of every point from the Delaunay
tetrahedralization (:mod:`voroskel.skeleton.voronoi`); :func:`orient_poles` orients
the pole vectors outward from the convex hull by a minimum spanning tree over
neighbours and sorts the poles into inner and outer; :func:`write_pole_clouds` writes
``inner_poles.ply`` and ``outer_poles.ply``.
"""

from voroskel.points.orient import OrientedPoles, orient_poles, orientation_signs, write_pole_clouds
from voroskel.points.poles import PointParams, PointPoles, point_poles, write_pole_cloud
from voroskel.points.read import (
    POINT_SUFFIXES,
    PointCloud,
    PointCloudError,
    as_point_cloud,
    as_points,
    read_point_cloud,
    read_points,
)

__all__ = ["POINT_SUFFIXES", "OrientedPoles", "PointCloud", "PointCloudError", "PointParams",
           "PointPoles", "as_point_cloud", "as_points", "orient_poles", "orientation_signs",
           "point_poles", "read_point_cloud", "read_points", "write_pole_cloud",
           "write_pole_clouds"]
