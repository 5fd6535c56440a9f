"""The paper's method: Voronoi poles, skeletal meshes, their sharp edges, the features.

Yoshizawa, Belyaev, Seidel, "A 3D Voronoi-based Skeleton and Associated Surface
Features" (Pacific Graphics 2002), one module per stage, in the paper's order:

* :mod:`voroskel.skeleton.voronoi`: the Delaunay tetrahedralization and its
  circumcenters, the Voronoi vertices (section 2; backends in :mod:`voroskel.backends`).
* :mod:`voroskel.skeleton.poles`: the two Voronoi poles of every vertex, sorted into
  inner and outer by the surface normal (section 2, Amenta-Bern-Kamvyselis 1998).
* :mod:`voroskel.skeleton.skeletal`: poles joined with the surface's own connectivity,
  the skeletal meshes (section 3, Fig. 8).
* :mod:`voroskel.skeleton.smoothing`: the Laplacian smoothing flow (section 4, Fig. 15).
* :mod:`voroskel.skeleton.sharpness`: cos phi of the skeletal edges, percentile
  thresholds and hysteresis (section 4, Figs. 11-17).
* :mod:`voroskel.skeleton.features`: the distance filter and the ridges and ravines under
  the kept skeletal edges (section 4, Fig. 18).

Importing this package loads nothing; each module is imported where it is used.
"""
