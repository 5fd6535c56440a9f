"""The robust ridges and ravines (ours, the default): they read the mesh, not the skeleton.

* :mod:`voroskel.robust.noise`: the noise level and the noise-corrected edge length.
* :mod:`voroskel.robust.creases`: sharp creases by normal voting and a wedge fit, and the
  exact dihedral creases of clean meshes.
* :mod:`voroskel.robust.crests`: smooth crests, curvature extrema at a scale set by the
  noise.
* :mod:`voroskel.robust.curves`: the chain clean-up that turns edge labels into curves.
* :mod:`voroskel.robust.detect`: all of them in order, and their merge.

Importing this package loads nothing; each module is imported where it is used.
"""
