"""Gone: nothing forks any more; the Delaunay runs in a spawned worker process
(:mod:`voroskel._native.delaunay_worker`, through
:func:`voroskel.skeleton.voronoi.delaunay_in_child`).

This name is left only so that :mod:`voroskel.pipeline` imports until it asks
``delaunay_worker.available()`` itself; delete it with that switch.
"""

from voroskel._native.delaunay_worker import available

__all__ = ["available"]
