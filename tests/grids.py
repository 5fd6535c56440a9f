"""Small flat meshes and grid-sampled cubes for the tests of the curve and crease code."""

from __future__ import annotations

import numpy as np

from voroskel.mesh.adjacency import Topology


def grid(nx: int = 40, ny: int = 20, alternate: bool = True) -> Topology:
    """A flat grid of ``nx`` x ``ny`` unit squares at z = 0, each split into two
    triangles by a diagonal: alternating from square to square, or all the same way."""
    x, y = np.meshgrid(np.arange(nx + 1.0), np.arange(ny + 1.0), indexing="ij")
    V = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    a = (i * (ny + 1) + j).ravel()
    b, c, d = a + (ny + 1), a + (ny + 1) + 1, a + 1
    flip = ((i + j) % 2 == 0).ravel() if alternate else np.ones(a.size, dtype=bool)
    t1 = np.where(flip[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    t2 = np.where(flip[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    return Topology.from_arrays(V, np.concatenate([t1, t2]).astype(np.int64))


def cube_grid(m: int = 13) -> tuple[np.ndarray, np.ndarray]:
    """Grid samples of the surface of [0, 1]³, ``m`` per edge (each point once), and
    their distance to the nearest cube edge in grid steps."""
    g = np.linspace(0.0, 1.0, m)
    a, b = (x.ravel() for x in np.meshgrid(g, g, indexing="ij"))
    faces = []
    for ax in range(3):
        for v in (0.0, 1.0):
            P = np.empty((len(a), 3))
            P[:, ax] = v
            P[:, [i for i in range(3) if i != ax]] = np.stack([a, b], axis=1)
            faces.append(P)
    P = np.unique(np.round(np.concatenate(faces), 12), axis=0)
    # a point of face x = 0 or 1 is at distance min over the other two coordinates of
    # their distance to 0 or 1; on the surface, the second smallest of the three
    dist = np.sort(np.minimum(P, 1.0 - P), axis=1)[:, 1]
    return P, dist * (m - 1)
