"""Analytic test shapes, generated (never downloaded), with their exact skeletons.

Each generator returns ``(V, F)``: float64 (n, 3) vertices and int64 (m, 3)
triangles, closed and outward oriented. Each shape comes with a function giving the
exact distance of points to its inner skeleton (medial axis), so tests can measure
how well the poles approximate it.

* Ellipsoid with semi-axes ``a > b > c``: the inner medial axis is the part of the
  plane ``z = 0`` inside the ellipse with semi-axes ``(a² - c²)/a`` and
  ``(b² - c²)/b`` (the locus of centres of curvature of the ``z = 0`` section, swept).
* Torus with major radius ``R`` and minor radius ``r``: the inner medial axis is the
  core circle ``x² + y² = R², z = 0``; the outer one is the axis ``x = y = 0``.
* Lens (two mirrored spheroidal caps): one sharp circular crease where the caps
  meet, a ridge at a known place.
"""

from __future__ import annotations

import numpy as np


def icosphere(level: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit sphere from an icosahedron split ``level`` times (10·4^level + 2 vertices).

    Midpoints are pushed to the sphere after every split, so the sampling is nearly
    uniform and highly symmetric (a hard case for Delaunay: many cospherical points).
    """
    t = (1.0 + 5.0**0.5) / 2.0
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0],
                  [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=np.float64)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
                  [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
                  [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
                  [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    for _ in range(level):
        edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(edges, axis=0, return_inverse=True)
        inv = inv.ravel()
        mid = V[uniq[:, 0]] + V[uniq[:, 1]]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = len(F)
        e01, e12, e20 = inv[:m] + len(V), inv[m : 2 * m] + len(V), inv[2 * m :] + len(V)
        a, b, c = F[:, 0], F[:, 1], F[:, 2]
        F = np.concatenate([np.stack([a, e01, e20], 1), np.stack([b, e12, e01], 1),
                            np.stack([c, e20, e12], 1), np.stack([e01, e12, e20], 1)])
        V = np.concatenate([V, mid])
    return V, F


def ellipsoid(a: float = 3.0, b: float = 2.0, c: float = 1.0, level: int = 5,
              seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Ellipsoid ``x²/a² + y²/b² + z²/c² = 1`` from a scaled :func:`icosphere`.

    With ``seed`` the sphere is first turned by a random rotation, so the sampling
    shares no symmetry with the ellipsoid (without it, the mirror symmetries make the
    Delaunay tetrahedralization massively degenerate: a hard case of its own).
    """
    V, F = icosphere(level)
    if seed is not None:
        q = np.random.default_rng(seed).normal(size=(3, 3))
        Q, R = np.linalg.qr(q)
        Q *= np.sign(np.diag(R))
        if np.linalg.det(Q) < 0:
            Q[:, 0] *= -1
        V = V @ Q.T
    return V * np.array([a, b, c]), F


def ellipsoid_medial_distance(p: np.ndarray, a: float = 3.0, b: float = 2.0, c: float = 1.0
                              ) -> np.ndarray:
    """Distance of points ``p`` (k, 3) to the inner medial axis of the ellipsoid.

    The medial axis is the planar region ``z = 0``, ``x²/A² + y²/B² <= 1`` with
    ``A = (a² - c²)/a`` and ``B = (b² - c²)/b`` (requires ``a >= b > c``). The
    in-plane part of the distance uses the radial distance to the ellipse, an upper
    bound that is exact on the axes and within a few percent elsewhere.
    """
    A, B = (a * a - c * c) / a, (b * b - c * c) / b
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    s = np.sqrt((x / A) ** 2 + (y / B) ** 2)
    outside = s > 1
    # nearest point of the ellipse along the ray from the centre
    rho = np.hypot(x, y)
    in_plane = np.where(outside, rho * (1 - 1 / np.where(s > 0, s, 1)), 0.0)
    return np.hypot(in_plane, z)


def torus(R: float = 2.0, r: float = 0.6, n_major: int = 160, n_minor: int = 64,
          jitter: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Torus around the z axis, a (u, v) grid of ``n_major × n_minor`` vertices.

    ``jitter`` moves every vertex along the surface by up to that fraction of a grid
    step in each parameter (vertices stay exactly on the torus), which breaks the
    grid's symmetry.
    """
    uu, vv = np.meshgrid(np.arange(n_major) * (2 * np.pi / n_major),
                         np.arange(n_minor) * (2 * np.pi / n_minor), indexing="ij")
    if jitter:
        rng = np.random.default_rng(seed)
        uu = uu + rng.uniform(-jitter, jitter, uu.shape) * (2 * np.pi / n_major)
        vv = vv + rng.uniform(-jitter, jitter, vv.shape) * (2 * np.pi / n_minor)
    V = np.stack([(R + r * np.cos(vv)) * np.cos(uu),
                  (R + r * np.cos(vv)) * np.sin(uu),
                  r * np.sin(vv)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    i1, j1 = (i + 1) % n_major, (j + 1) % n_minor
    idx = lambda a, b: (a * n_minor + b).ravel()  # noqa: E731
    F = np.concatenate([np.stack([idx(i, j), idx(i1, j), idx(i1, j1)], 1),
                        np.stack([idx(i, j), idx(i1, j1), idx(i, j1)], 1)])
    return V, F


def torus_core_distance(p: np.ndarray, R: float = 2.0) -> np.ndarray:
    """Distance of points (k, 3) to the core circle of the torus (its inner skeleton)."""
    return np.hypot(np.hypot(p[:, 0], p[:, 1]) - R, p[:, 2])


def torus_axis_distance(p: np.ndarray) -> np.ndarray:
    """Distance of points (k, 3) to the torus axis (its outer skeleton)."""
    return np.hypot(p[:, 0], p[:, 1])


def lens(a: float = 1.0, c: float = 0.8, crease_angle: float = np.pi / 3,
         n_rings: int = 40, n_around: int = 128) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lens: two caps of a spheroid meeting at a sharp circular crease in ``z = 0``.

    The upper cap is the part with ``z >= 0`` of the spheroid
    ``(x² + y²)/a² + (z + h)²/c² = 1`` (``h > 0`` chosen so that the crease has the
    polar parameter ``crease_angle``), the lower cap its mirror image. The crease
    circle ``x² + y² = (a sin crease_angle)², z = 0`` is a ridge, the only one; a
    spheroid rather than a sphere avoids exactly cospherical points.

    Parameters
    ----------
    a, c : float
        Semi-axes of the spheroid (equatorial, polar).
    crease_angle : float
        Parameter angle of the crease ring, in (0, pi/2).
    n_rings, n_around : int
        Rings per cap (the crease ring shared) and vertices per ring.

    Returns
    -------
    V, F : arrays
    crease : (n_around,) int array
        The vertices on the crease circle, in order.
    """
    h = c * np.cos(crease_angle)
    t = np.linspace(0.0, crease_angle, n_rings + 1)[1:]
    phi = np.arange(n_around) * (2 * np.pi / n_around)
    st, ct = np.sin(t)[:, None], np.cos(t)[:, None]
    ring = np.stack([a * st * np.cos(phi), a * st * np.sin(phi),
                     c * ct - h + 0 * phi], axis=-1)  # (n_rings, n_around, 3)
    lower = ring[:-1].copy()
    lower[..., 2] *= -1  # mirror image, without the shared crease ring
    V = np.concatenate([[[0, 0, c - h]], ring.reshape(-1, 3), lower.reshape(-1, 3),
                        [[0, 0, -(c - h)]]])
    top, bottom = 0, len(V) - 1

    def ring_idx(cap: str, k: int) -> np.ndarray:
        if cap == "up" or k == n_rings - 1:
            return 1 + k * n_around + np.arange(n_around)
        return 1 + n_rings * n_around + k * n_around + np.arange(n_around)

    faces = []
    nxt = np.roll(np.arange(n_around), -1)
    for cap, pole in (("up", top), ("down", bottom)):
        r0 = ring_idx(cap, 0)
        cap_faces = [np.stack([np.full(n_around, pole), r0, r0[nxt]], 1)]
        for k in range(n_rings - 1):
            p, q = ring_idx(cap, k), ring_idx(cap, k + 1)
            cap_faces += [np.stack([p, q, q[nxt]], 1), np.stack([p, q[nxt], p[nxt]], 1)]
        f = np.concatenate(cap_faces)
        faces.append(f if cap == "up" else f[:, ::-1])
    F = np.concatenate(faces).astype(np.int64)
    return V.astype(np.float64), F, ring_idx("up", n_rings - 1)


def demo_shape(level: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """A smooth three-lobed blob with clear ridges (lobe crests) and ravines (valleys).

    The unit icosphere with radius ``1 + 0.35 cos(3 atan2(y, x)) (1 - z²)``: three
    lobes around the equator. Used by ``voroskel demo``.
    """
    V, F = icosphere(level)
    lon = np.arctan2(V[:, 1], V[:, 0])
    r = 1.0 + 0.35 * np.cos(3 * lon) * (1 - V[:, 2] ** 2)
    return V * r[:, None], F
