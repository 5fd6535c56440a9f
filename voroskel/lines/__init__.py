"""Feature lines as curves: the one polyline type of meshes and point clouds, and the
sub-edge lines of the robust method on the user's own surface.

* :mod:`voroskel.lines.polyline`: :class:`~voroskel.lines.polyline.Polyline`, a typed
  curve with its points, where they lie (a triangle and barycentric coordinates on a
  surface, or the index of a point of a cloud) and a strength.
* :mod:`voroskel.lines.project`: closest points on a triangle mesh's local faces.
* :mod:`voroskel.lines.subedge`: the robust detectors' edge chains turned into
  sub-edge polylines on the surface they ran on (:func:`~voroskel.lines.subedge.feature_lines`).
"""
