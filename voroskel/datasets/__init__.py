"""Shapes with known answers, and the scoring of detected lines against them.

* :mod:`voroskel.datasets.shapes`: analytic meshes (ellipsoid, torus, lens, peanut, a
  stepped block, ...) with their exact medial axes, ridges and creases.
* :mod:`voroskel.datasets.truth`: those shapes and two tagged CAD meshes as benchmark
  cases, each with its labelled true curves.
* :mod:`voroskel.datasets.metrics`: matching detected edges to true curves (one-to-one
  and length-based F1, curve quality).

The comparison (``analysis/``) and the tests both read them from here.
"""
