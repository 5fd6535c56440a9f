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

Two more carry exact ridges and ravines, for comparing feature detectors
(:mod:`voroskel.datasets.truth` derives them):

* Peanut (:func:`peanut`): a smooth surface of revolution whose meridian is given by
  its curvature as a function of arc length; two ridge parallels and a ravine neck.
* Stepped block (:func:`stepped_block`): a CAD-like solid of planes and cylinders
  with convex and concave creases, meshed face by face, evenly or unevenly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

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
        V = np.einsum("ij,kj->ik", V, random_rotation(seed))
    return V * np.array([a, b, c]), F


def random_rotation(seed: int) -> np.ndarray:
    """A random rotation (3, 3): the orthonormal Gram-Schmidt basis of the columns of a
    Gaussian matrix of ``seed`` (the Q of its QR factorization with a positive
    diagonal), its first column turned if that makes a reflection.

    Written out rather than by ``np.linalg.qr``: LAPACK's rounding follows the
    processor's BLAS kernels, and the comparison's shapes must be the same everywhere.
    """
    q = np.random.default_rng(seed).normal(size=(3, 3))
    cols: list[np.ndarray] = []
    for k in range(3):
        v = q[:, k].copy()
        for u in cols:
            v = v - float(np.sum(u * v)) * u
        cols.append(v / float(np.sqrt(np.sum(v * v))))
    Q = np.stack(cols, axis=1)
    if float(np.sum(np.cross(Q[:, 0], Q[:, 1]) * Q[:, 2])) < 0:
        Q[:, 0] *= -1
    return Q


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


# --- peanut: a smooth surface of revolution with known ridges and a ravine ------------


@dataclass(frozen=True)
class PeanutMeridian:
    """The meridian of :func:`peanut`, defined by its curvature as a function of arc length.

    The arc length ``s`` runs from the north pole (``s = 0``) through the neck
    (``s = S``) to the south pole (``s = 2S``). With ``x = π s / S`` and
    ``u = cos x`` the meridian curvature (positive where convex) is the polynomial

        k(s) = k0 + A ∫_u^1 (v - u_r) Q(v) dv,   Q(v) = ((1 - v) / 2)^m + q,

    a cosine series in ``s``, and ``k0`` is chosen so that the tangent turns by
    ``∫_0^S k ds = π/2`` from the pole to the neck (it is vertical there). Then
    ``dk/ds = (π/S) A sin x (u - u_r) Q(u)`` vanishes only at the poles (minima), at
    ``u = u_r`` (the maximum: the ridge parallels) and at the neck ``x = π`` (the
    minimum: the ravine). The meridian is symmetric about the neck plane ``z = 0``.

    Attributes
    ----------
    S : float
        Arc length from a pole to the neck.
    u_r : float
        ``cos(π s_r / S)`` at the ridge parallel ``s_r``.
    A : float
        Strength of the curvature variation.
    m : int
        Concentration of the curvature change near the neck.
    q : float
        Keeps ``Q > 0`` at the poles, so that they are strict minima of ``k``.
    """

    S: float = float(np.pi)
    u_r: float = -0.3
    A: float = 26.3
    m: int = 2
    q: float = 0.02

    def coefficients(self) -> np.ndarray:
        """Cosine-series coefficients ``c_j``: ``k(s) = Σ_j c_j cos(j π s / S)``."""
        P, C = np.polynomial.polynomial, np.polynomial.chebyshev
        Q = P.polyadd(P.polypow([0.5, -0.5], self.m), [self.q])
        anti = P.polyint(P.polymul([-self.u_r, 1.0], Q))
        G = P.polysub([P.polyval(1.0, anti)], anti)  # G(u) = ∫_u^1 (v - u_r) Q(v) dv
        c = self.A * C.poly2cheb(G)  # T_j(cos x) = cos(j x)
        c[0] = np.pi / (2 * self.S)  # the mean curvature over [0, S] fixes k0
        return c

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """Meridian curvature ``k(s)`` (positive: convex)."""
        c = self.coefficients()
        return np.polynomial.chebyshev.chebval(np.cos(np.pi * np.asarray(s) / self.S), c)

    def curvature_derivative(self, s: np.ndarray) -> np.ndarray:
        """``dk/ds`` along the meridian."""
        c = self.coefficients()
        j = np.arange(len(c))
        x = np.pi * np.asarray(s, dtype=np.float64)[..., None] / self.S
        return -(np.pi / self.S) * (c * j * np.sin(j * x)).sum(-1)

    def angle(self, s: np.ndarray) -> np.ndarray:
        """Tangent angle ``θ(s) = ∫_0^s k``; the unit tangent is ``(cos θ, -sin θ)`` in
        ``(r, z)`` and the outward normal ``(sin θ, cos θ)``."""
        c = self.coefficients()
        j = np.arange(1, len(c))
        s = np.asarray(s, dtype=np.float64)
        x = np.pi * s[..., None] / self.S
        return c[0] * s + (c[1:] * self.S / (j * np.pi) * np.sin(j * x)).sum(-1)

    def rz(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Radius and height of the meridian at arc length ``s`` (Gauss-Legendre, exact
        to rounding: the integrands are entire functions)."""
        s = np.asarray(s, dtype=np.float64)
        upper = np.minimum(s, 2 * self.S - s)  # the lower half mirrors the upper one
        x, w = np.polynomial.legendre.leggauss(64)

        def integral(f: Callable[[np.ndarray], np.ndarray], a: np.ndarray, b: np.ndarray
                     ) -> np.ndarray:
            t = a[..., None] + (b - a)[..., None] * (x + 1) / 2
            return (f(self.angle(t)) * w).sum(-1) * (b - a) / 2

        r = integral(np.cos, np.zeros_like(upper), upper)
        z = integral(np.sin, upper, np.full_like(upper, self.S))
        return r, np.where(s <= self.S, z, -z)

    def parallel_curvature(self, s: np.ndarray) -> np.ndarray:
        """Curvature of the surface along the parallel, ``sin θ / r`` (``k(0)`` at the
        poles, where the two principal curvatures agree)."""
        s = np.asarray(s, dtype=np.float64)
        r, _ = self.rz(s)
        pole = r <= 1e-12 * self.S
        return np.where(pole, self.curvature(np.where(s > self.S, 2 * self.S, 0.0)),
                        np.sin(self.angle(s)) / np.where(pole, 1.0, r))

    @property
    def ridge_s(self) -> float:
        """Arc length of the northern ridge parallel (the southern one: ``2S - s_r``)."""
        return float(self.S / np.pi * np.arccos(self.u_r))

    def conformal(self, s: np.ndarray) -> np.ndarray:
        """Isothermal coordinate ``σ(s) = ∫_S^s ds / r`` (``-∞`` to ``+∞``): ``(σ, φ)``
        maps conformally to the sphere by ``tan(α/2) = exp σ``, ``α`` the polar angle."""
        from scipy.integrate import cumulative_simpson

        S = self.S
        t = np.linspace(0.0, 2 * S, 8193)
        r, _ = self.rz(t)
        g = np.full_like(t, -1.0 / (2 * S))  # the limit of the integrand at the poles
        inner = slice(1, -1)
        # 1/r minus its two pole singularities: smooth, integrated numerically
        g[inner] = 1 / r[inner] - 1 / t[inner] - 1 / (2 * S - t[inner])
        G = cumulative_simpson(g, x=t, initial=0.0)
        G -= G[len(t) // 2]
        s = np.clip(np.asarray(s, dtype=np.float64), 1e-300, 2 * S - 1e-15)
        return np.interp(s, t, G) + np.log(s / (2 * S - s))


def peanut(n_rings: int = 63, n_around: int = 96, n_points: int | None = None, seed: int = 0,
           meridian: PeanutMeridian | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Peanut: a smooth closed surface of revolution about the z axis, two lobes and a neck.

    Its meridian (:class:`PeanutMeridian`) has a strict curvature maximum on each lobe
    (two ridge parallels) and a concave neck (a ravine parallel); see
    :mod:`voroskel.datasets.truth`. Every vertex lies exactly on the surface.

    Parameters
    ----------
    n_rings, n_around : int
        The regular tessellation: ``n_rings`` parallels evenly spaced in arc length
        between the poles, ``n_around`` vertices each, plus the two poles.
    n_points : int, optional
        Instead, an irregular tessellation of about this many vertices: a jittered
        spiral (Fibonacci) point set of uniform density by area, connected by the
        Delaunay triangulation of its conformal image on the sphere (the convex hull),
        so the triangles are well shaped but follow no rings.
    seed : int
        Random jitter of the irregular tessellation.
    meridian : PeanutMeridian, optional
        The profile; the defaults give lobes of radius 1.45 and height 3.36 overall.

    Returns
    -------
    V, F : arrays
        Outward oriented.
    """
    mer = meridian or PeanutMeridian()
    S = mer.S
    if n_points is None:
        s = np.arange(1, n_rings + 1) * (2 * S / (n_rings + 1))
        phi = np.arange(n_around) * (2 * np.pi / n_around)
        r, z = mer.rz(s)
        rings = np.stack([r[:, None] * np.cos(phi), r[:, None] * np.sin(phi),
                          z[:, None] + 0 * phi], axis=-1).reshape(-1, 3)
        _, ztop = mer.rz(np.array([0.0]))
        V = np.concatenate([[[0, 0, ztop[0]]], rings, [[0, 0, -ztop[0]]]])
        idx = 1 + np.arange(n_rings * n_around).reshape(n_rings, n_around)
        nxt = np.roll(np.arange(n_around), -1)
        p, q = idx[:-1], idx[1:]  # consecutive rings, (n_rings - 1, n_around)
        # rings run north to south and phi counterclockwise: (p, q, q+1) faces outward
        F = np.concatenate([
            np.stack([np.zeros(n_around, np.int64), idx[0], idx[0][nxt]], 1),
            np.stack([p, q, q[:, nxt]], -1).reshape(-1, 3),
            np.stack([p, q[:, nxt], p[:, nxt]], -1).reshape(-1, 3),
            np.stack([np.full(n_around, len(V) - 1), idx[-1][nxt], idx[-1]], 1)])
        return V.astype(np.float64), F.astype(np.int64)
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(seed)
    # area coordinate: a(s) = ∫ 2π r ds, inverted on a fine table
    t = np.linspace(0.0, 2 * S, 8193)
    rt, _ = mer.rz(t)
    area = np.concatenate([[0.0], np.cumsum((rt[1:] + rt[:-1]) / 2 * np.diff(t))]) * 2 * np.pi
    spacing = np.sqrt(area[-1] / n_points * 2 / np.sqrt(3))  # of a triangular lattice
    i = np.arange(n_points)
    s = np.interp((i + 0.5) / n_points * area[-1], area, t)
    phi = i * (np.pi * (3 - np.sqrt(5)))  # golden angle
    # jitter by up to a quarter spacing, in a local frame (arc length, arc around)
    rad = 0.25 * spacing * np.sqrt(rng.uniform(size=n_points))
    ang = rng.uniform(0, 2 * np.pi, n_points)
    s = np.clip(s + rad * np.cos(ang), 1e-3 * spacing, 2 * S - 1e-3 * spacing)
    r, z = mer.rz(s)
    phi = phi + rad * np.sin(ang) / np.maximum(r, spacing)
    V = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    alpha = 2 * np.arctan(np.exp(mer.conformal(s)))
    U = np.stack([np.sin(alpha) * np.cos(phi), np.sin(alpha) * np.sin(phi), np.cos(alpha)], 1)
    F = ConvexHull(U).simplices.astype(np.int64)
    # Qhull does not orient its facets: outward on the sphere, hence on the surface
    n = np.cross(U[F[:, 1]] - U[F[:, 0]], U[F[:, 2]] - U[F[:, 0]])
    inward = (n * U[F].sum(1)).sum(1) < 0
    F[inward] = F[inward][:, ::-1]
    return V, F


# --- stepped block: a CAD-like solid with convex and concave creases ------------------


@dataclass(frozen=True)
class BlockDims:
    """Dimensions of :func:`stepped_block` (``x`` across the step, ``y`` along it).

    Attributes
    ----------
    length, width : float
        Extent in ``x`` and ``y``.
    low, high : float
        Heights of the ledge (``0 <= x <= step``) and of the tall part.
    step : float
        ``x`` of the riser between them.
    chamfer : float
        Horizontal width of the chamfer along the tall part's outer top edge.
    chamfer_deg : float
        Its slope from the horizontal: the crease with the top turns by this angle,
        the one with the side by ``90 - chamfer_deg``.
    bore_x, bore_y : float
        Axis of the counterbored vertical bore through the ledge.
    bore_r, counterbore_r, counterbore_depth : float
    """

    length: float = 4.0
    width: float = 2.4
    low: float = 1.0
    high: float = 2.0
    step: float = 2.0
    chamfer: float = 0.6
    chamfer_deg: float = 40.0
    bore_x: float = 1.0
    bore_y: float = 1.2
    bore_r: float = 0.35
    counterbore_r: float = 0.6
    counterbore_depth: float = 0.35

    def profile(self) -> np.ndarray:
        """The (x, z) cross-section, counterclockwise, (7, 2)."""
        L, H1, H2 = self.length, self.low, self.high
        cz = self.chamfer * np.tan(np.radians(self.chamfer_deg))
        return np.array([[0, 0], [L, 0], [L, H2 - cz], [L - self.chamfer, H2],
                         [self.step, H2], [self.step, H1], [0, H1]], dtype=np.float64)


#: Names of the profile's edges (faces of the extrusion) and corners (creases along y).
BLOCK_FACES = ("bottom", "right", "chamfer", "top", "riser", "ledge", "left")
BLOCK_CORNERS = ("bottom-left", "bottom-right", "chamfer-side", "chamfer-top", "step-top",
                 "step-inner", "ledge-left")


#: A vectorized map of points (a size field, a curve, a face parametrization).
Field = Callable[[np.ndarray], np.ndarray]


@dataclass
class Crease:
    """A sharp edge of :func:`stepped_block`: the exact curve and the mesh edges on it.

    Attributes
    ----------
    name : str
    points : (p, 3) float array
        Dense polyline of the exact curve (a segment or a circle; closed curves repeat
        their first point).
    vertices : (k,) int array
        The mesh vertices on it, in order (closed curves repeat the first).
    convex : bool
        True for a ridge, False for a ravine.
    angle : float
        Turning angle between the two faces, degrees.
    """

    name: str
    points: np.ndarray
    vertices: np.ndarray
    convex: bool
    angle: float


def _hex_lattice(lo: np.ndarray, hi: np.ndarray, d: float, offset: np.ndarray) -> np.ndarray:
    """Triangular lattice of spacing ``d`` covering the box ``[lo, hi]`` (2D)."""
    dy = d * np.sqrt(3) / 2
    rows = np.arange(np.floor((lo[1] - offset[1]) / dy) - 1, np.ceil((hi[1] - offset[1]) / dy) + 2)
    cols = np.arange(np.floor((lo[0] - offset[0]) / d) - 1, np.ceil((hi[0] - offset[0]) / d) + 2)
    jj, ii = np.meshgrid(rows, cols, indexing="ij")
    x = offset[0] + (ii + 0.5 * (jj % 2)) * d
    y = offset[1] + jj * dy
    return np.stack([x.ravel(), y.ravel()], 1)


def _inside(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Even-odd test of points ``P`` (n, 2) against the closed segments ``A -> B``."""
    out = np.zeros(len(P), dtype=bool)
    for k in range(0, len(P), 4096):  # bounded memory: (4096, segments) at a time
        p = P[k:k + 4096, None, :]
        crosses = (A[:, 1] > p[..., 1]) != (B[:, 1] > p[..., 1])
        dy = np.where(crosses, B[:, 1] - A[:, 1], 1.0)
        x_at = A[:, 0] + (p[..., 1] - A[:, 1]) * (B[:, 0] - A[:, 0]) / dy
        out[k:k + 4096] = (crosses & (p[..., 0] < x_at)).sum(1) % 2 == 1
    return out


class _BlockMesher:
    """Shared boundary samples and per-face 2D Delaunay triangulations of one solid."""

    def __init__(self, size: Field, s_min: float, s_max: float, irregular: bool,
                 rng: np.random.Generator) -> None:
        self.size, self.irregular, self.rng = size, irregular, rng
        self.points: list[np.ndarray] = []
        self.n = 0
        self.faces: list[np.ndarray] = []
        # lattice spacings: one level in the regular case, a factor sqrt(2) apart else
        self.ratio = np.sqrt(2.0)
        n_levels = max(1, int(np.ceil(np.log(s_max / s_min) / np.log(self.ratio) - 1e-9)))
        self.levels = s_min * self.ratio ** np.arange(n_levels)
        self.s_min = s_min

    def add(self, P: np.ndarray) -> np.ndarray:
        """New vertices; their indices."""
        P = np.asarray(P, dtype=np.float64).reshape(-1, 3)
        self.points.append(P)
        self.n += len(P)
        return np.arange(self.n - len(P), self.n)

    def curve(self, fn: Field, length: float, start: int | None = None, end: int | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """Samples of the curve ``fn(t)``, ``t`` in ``[0, 1]``, spaced by the size field.

        With ``start``/``end`` (the vertices at ``t = 0, 1``) the curve is open and the
        returned chain runs from one to the other; without, it is closed and starts
        with a new vertex at ``t = 0``. Returns the chain's vertex indices and ``t``.
        """
        t = np.linspace(0.0, 1.0, max(257, int(40 * length / self.s_min)))
        dens = 1.0 / self.size(fn(t))
        cum = np.concatenate([[0.0], np.cumsum((dens[1:] + dens[:-1]) / 2 * np.diff(t))]) * length
        closed = start is None
        n = max(round(float(cum[-1])), 8 if closed else 1)
        k = np.arange(n + 1, dtype=np.float64)
        if self.irregular:  # uneven spacing along the edge, as from a CAD tessellator
            k[1:-1] += self.rng.uniform(-0.2, 0.2, n - 1)
        tk = np.interp(k * cum[-1] / n, cum, t)
        if closed:
            return self.add(fn(tk[:-1])), tk[:-1]
        mid = self.add(fn(tk[1:-1]))
        return np.concatenate([[start], mid, [end]]).astype(np.int64), tk

    def face(self, loops: list[tuple[np.ndarray, np.ndarray]], to3d: Field, flip: bool) -> None:
        """Triangulate one face given by its boundary loops in its own 2D domain.

        ``loops``: ``(uv, vertex ids)`` per closed loop (first point not repeated);
        ``to3d`` maps 2D points into space; ``flip`` when ``(u, v, outward normal)`` is
        left-handed.
        """
        from scipy.spatial import Delaunay, cKDTree

        A = uv_b = np.concatenate([uv for uv, _ in loops])
        ids_b = np.concatenate([ids for _, ids in loops])
        B = np.concatenate([np.roll(uv, -1, axis=0) for uv, _ in loops])
        seg = np.linalg.norm(B - A, axis=1)
        # clearance from the boundary: every boundary segment must be an edge of the
        # Delaunay triangulation, which holds when no point enters the circle on it as a
        # diameter (Gabriel), i.e. when points stay half a segment away from it
        sub = (np.arange(8) + 0.5) / 8
        dense = (A[:, None] + sub[:, None] * (B - A)[:, None]).reshape(-1, 2)
        dense_len = np.repeat(seg, 8)
        tree = cKDTree(dense)
        lo, hi = uv_b.min(0), uv_b.max(0)
        cand = []
        for level, d in enumerate(self.levels):
            offset = self.rng.uniform(0, d, 2) if self.irregular else lo
            P = _hex_lattice(lo, hi, d, offset)
            if self.irregular:
                rad = 0.3 * d * np.sqrt(self.rng.uniform(size=len(P)))
                ang = self.rng.uniform(0, 2 * np.pi, len(P))
                P = P + rad[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
            P = P[((P >= lo) & (P <= hi)).all(1)]
            s = self.size(to3d(P))
            lvl = np.clip(np.floor(np.log(s / self.s_min) / np.log(self.ratio) + 0.5), 0,
                          len(self.levels) - 1)
            keep = lvl == level
            P, s = P[keep], s[keep]
            dist, j = tree.query(P, k=min(16, len(dense)))
            near_len = dense_len[j].max(1)
            keep = (dist[:, 0] > 0.55 * near_len + near_len / 16) & (dist[:, 0] > 0.5 * s)
            P, s = P[keep], s[keep]
            P = P[_inside(P, A, B)]
            cand.append(np.column_stack([P, np.full(len(P), d)]))
        Pd = np.concatenate(cand)
        if self.irregular and len(Pd) > 1:
            # points of neighbouring levels may nearly coincide: drop one of each such pair
            pairs = cKDTree(Pd[:, :2]).query_pairs(0.45 * float(Pd[:, 2].max()),
                                                   output_type="ndarray")
            if len(pairs):
                dd = np.linalg.norm(Pd[pairs[:, 0], :2] - Pd[pairs[:, 1], :2], axis=1)
                bad = dd < 0.45 * np.maximum(Pd[pairs[:, 0], 2], Pd[pairs[:, 1], 2])
                Pd = np.delete(Pd, np.unique(pairs[bad].max(1)), axis=0)
        uv_i = Pd[:, :2]
        ids = np.concatenate([ids_b, self.add(to3d(uv_i))])
        uv = np.concatenate([uv_b, uv_i])
        tri = Delaunay(uv)
        if len(tri.coplanar):
            raise RuntimeError("stepped_block: Qhull dropped points of a face")
        T = tri.simplices
        a, b, c = uv[T[:, 0]], uv[T[:, 1]], uv[T[:, 2]]
        area2 = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
        # Qhull may close a straight stretch of the hull with a flat triangle: drop it
        keep = (np.abs(area2) > 1e-9 * self.s_min**2) & _inside(uv[T].mean(1), A, B)
        T, cw = T[keep], area2[keep] < 0
        T[cw ^ flip] = T[cw ^ flip][:, ::-1]  # counterclockwise in (u, v), then outward
        self.faces.append(ids[T])


def _chain(*parts: np.ndarray) -> np.ndarray:
    """Concatenate vertex chains that share their end points into one closed loop."""
    out = [parts[0]] + [p[1:] for p in parts[1:]]
    loop = np.concatenate(out)
    if loop[0] != loop[-1]:
        raise ValueError("chains do not close")
    return loop[:-1]


def stepped_block(h: float = 0.1, irregular: bool = False, seed: int = 0,
                  dims: BlockDims | None = None
                  ) -> tuple[np.ndarray, np.ndarray, list[Crease]]:
    """A CAD-like solid: a stepped block with a chamfer and a counterbored through-bore.

    The block is the extrusion along ``y`` of the L-shaped profile
    :meth:`BlockDims.profile` (a low ledge, a riser, a tall part whose outer top edge
    is chamfered); a vertical bore runs through the ledge, widened by a counterbore
    from the ledge's top. Creases (``angle`` in degrees, see :class:`Crease`):

    * along ``y`` at the seven profile corners: ridges of 90 degrees, except the
      chamfer's two (``chamfer_deg`` and ``90 - chamfer_deg``, convex) and the step's
      inner corner (90, concave: a **ravine**);
    * the profile's outline on both end faces: 14 ridges of 90 degrees;
    * the bore's rim on the bottom and at the counterbore's floor, and the
      counterbore's rim on the ledge: ridges of 90 degrees; the counterbore's floor
      meets its wall in a concave circle (90 degrees: a **ravine**).

    Every face is triangulated in its own 2D domain (the plane, or the cylinder
    unrolled and cut along a vertical seam) by a Delaunay triangulation of boundary
    samples shared with the adjacent faces and of interior lattice points, kept
    clear of the boundary so that every boundary segment is a Delaunay edge; the
    triangles outside the face (in holes, in the step's notch) are dropped. So the
    faces conform, and the mesh is closed with exactly shared vertices.

    Parameters
    ----------
    h : float
        Target edge length.
    irregular : bool
        Uneven triangles, as in CAD exports: the target size varies smoothly over the
        part between ``0.3 h`` and ``3 h`` (random plane waves; the mean edge stays
        near ``h``), capped on the cylinders to 15 degrees of arc per edge, with
        jittered interior points and uneven boundary samples. Otherwise the size is
        ``h`` everywhere and the interior points lie on a triangular lattice.
    seed : int
        Randomness of the irregular case (the regular one does not use it).
    dims : BlockDims, optional

    Returns
    -------
    V, F : arrays
        Closed, manifold, outward oriented, one component (genus 1).
    creases : list of Crease
        The seven along ``y`` (in the order of :data:`BLOCK_CORNERS`), the outline at
        ``y = 0`` and at ``y = width`` (seven each, :data:`BLOCK_FACES`), the four
        circles.

    Raises
    ------
    ValueError
        If the bore does not fit in the ledge.
    RuntimeError
        If the faces fail to conform (not seen for ``h`` from 0.05 to 0.5).
    """
    d = dims or BlockDims()
    rng = np.random.default_rng(seed)
    prof = d.profile()
    W, H1 = d.width, d.low
    bx, by = d.bore_x, d.bore_y
    R1, R2 = d.bore_r, d.counterbore_r
    zf = H1 - d.counterbore_depth
    if not (R1 < R2 < min(bx, d.step - bx, by, W - by) and 0 < zf < H1):
        raise ValueError("the counterbored bore must fit inside the ledge")
    if irregular:
        k = rng.normal(size=(3, 3))
        waves = k / np.linalg.norm(k, axis=1, keepdims=True) * (
            2 * np.pi / rng.uniform(2.5, 4.0, (3, 1)))
        phases = rng.uniform(0, 2 * np.pi, 3)
        arc = np.radians(15.0)

        def size(P: np.ndarray) -> np.ndarray:
            # three plane waves, scaled to about unit spread (0.41: the standard
            # deviation of a mean of three random-phase sines); the offset keeps the
            # mean edge near h, since small triangles outnumber large ones
            psi = np.sin(np.einsum("ij,kj->ik", P, waves) + phases).mean(1) / 0.41
            # near the bore a chordal limit, as CAD tessellators apply on curved faces
            rho = np.hypot(P[:, 0] - bx, P[:, 1] - by)
            return np.minimum(np.clip(h * np.exp(0.5 * psi + 0.2), 0.3 * h, 3 * h),
                              arc * np.maximum(rho, R1))

        s_min, s_max = 0.3 * h, 3 * h
    else:
        def size(P: np.ndarray) -> np.ndarray:
            return np.full(len(P), float(h))

        s_min = s_max = float(h)
    M = _BlockMesher(size, s_min, s_max, irregular, rng)
    n = len(prof)

    def P3(xz: np.ndarray, y: float) -> np.ndarray:
        return np.array([xz[0], y, xz[1]])

    c0 = M.add(np.array([P3(p, 0.0) for p in prof]))  # the corners of the two end faces
    cW = M.add(np.array([P3(p, W) for p in prof]))
    creases: list[Crease] = []
    direc = np.roll(prof, -1, axis=0) - prof
    ln = np.linalg.norm(direc, axis=1)
    unit = direc / ln[:, None]
    along_y = []
    for i in range(n):
        a, b = P3(prof[i], 0.0), P3(prof[i], W)
        ids, _ = M.curve(lambda t, a=a, b=b: a + t[:, None] * (b - a), W, c0[i], cW[i])
        along_y.append(ids)
        u_in, u_out = unit[i - 1], unit[i]
        turn = float(np.degrees(np.arccos(np.clip(np.sum(u_in * u_out), -1, 1))))
        convex = bool(u_in[0] * u_out[1] - u_in[1] * u_out[0] > 0)
        creases.append(Crease(f"{BLOCK_CORNERS[i]} (along y)", np.linspace(a, b, 65), ids,
                              convex, turn))
    outline = {}
    for y, corners in ((0.0, c0), (W, cW)):
        for i in range(n):
            a, b = P3(prof[i], y), P3(prof[(i + 1) % n], y)
            ids, _ = M.curve(lambda t, a=a, b=b: a + t[:, None] * (b - a), float(ln[i]),
                             corners[i], corners[(i + 1) % n])
            outline[y, i] = ids
            creases.append(Crease(f"{BLOCK_FACES[i]} at y = {y:g}", np.linspace(a, b, 65), ids,
                                  True, 90.0))

    def circle(R: float, z: float) -> tuple[np.ndarray, np.ndarray]:
        """Samples of a horizontal circle around the bore axis: ids and angles."""
        def fn(t: np.ndarray) -> np.ndarray:
            return np.stack([bx + R * np.cos(2 * np.pi * t), by + R * np.sin(2 * np.pi * t),
                             np.full_like(t, z)], 1)

        ids, t = M.curve(fn, 2 * np.pi * R)
        return ids, 2 * np.pi * t

    rims = {}
    for key, R, z, convex, name in (("bottom", R1, 0.0, True, "bore rim on the bottom"),
                                    ("floor_in", R1, zf, True, "bore rim on the counterbore floor"),
                                    ("floor_out", R2, zf, False, "counterbore floor corner"),
                                    ("top", R2, H1, True, "counterbore rim on the ledge")):
        ids, th = circle(R, z)
        rims[key] = ids, th
        t = np.linspace(0, 2 * np.pi, 4097)
        pts = np.stack([bx + R * np.cos(t), by + R * np.sin(t), np.full_like(t, z)], 1)
        creases.append(Crease(name, pts, np.append(ids, ids[0]), convex, 90.0))

    def seam(R: float, lo: str, hi: str, z0: float, z1: float) -> np.ndarray:
        a, b = np.array([bx + R, by, z0]), np.array([bx + R, by, z1])
        ids, _ = M.curve(lambda t: a + t[:, None] * (b - a), z1 - z0, rims[lo][0][0],
                         rims[hi][0][0])
        return ids

    seams = {"bore": seam(R1, "bottom", "floor_in", 0.0, zf),
             "counterbore": seam(R2, "floor_out", "top", zf, H1)}

    def planar(o: np.ndarray, eu: np.ndarray, ev: np.ndarray, normal: np.ndarray,
               loops: list[np.ndarray]) -> None:
        V = np.concatenate(M.points)
        uvl = [(np.stack([np.einsum("ij,j->i", V[ids] - o, eu),
                          np.einsum("ij,j->i", V[ids] - o, ev)], 1), ids) for ids in loops]
        M.face(uvl, lambda uv: o + uv[:, :1] * eu + uv[:, 1:] * ev,
               flip=bool(np.sum(np.cross(eu, ev) * normal) < 0))

    ey = np.array([0.0, 1.0, 0.0])
    for i in range(n):
        eu = np.array([unit[i, 0], 0.0, unit[i, 1]])
        loops = [_chain(outline[0.0, i], along_y[(i + 1) % n], outline[W, i][::-1],
                        along_y[i][::-1])]
        if BLOCK_FACES[i] == "bottom":
            loops.append(rims["bottom"][0])
        if BLOCK_FACES[i] == "ledge":
            loops.append(rims["top"][0])
        planar(P3(prof[i], 0.0), eu, ey, np.array([unit[i, 1], 0.0, -unit[i, 0]]), loops)
    ex, ez = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    for y, normal in ((0.0, -ey), (W, ey)):
        planar(np.array([0.0, y, 0.0]), ex, ez, normal,
               [_chain(*[outline[y, i] for i in range(n)])])
    planar(np.array([0.0, 0.0, zf]), ex, ey, ez, [rims["floor_out"][0], rims["floor_in"][0]])

    V = np.concatenate(M.points)
    for R, lo, hi, sk in ((R1, "bottom", "floor_in", "bore"),
                          (R2, "floor_out", "top", "counterbore")):
        (bot, tb), (top, tt), sm = rims[lo], rims[hi], seams[sk]
        z0, z1, P = V[bot[0], 2], V[top[0], 2], 2 * np.pi * R
        zs = V[sm[1:-1], 2]
        # cut along the seam at angle 0: its vertices appear at u = 0 and u = 2 pi R
        uv = np.concatenate([np.stack([R * tb, np.full_like(tb, z0)], 1), [[P, z0]],
                             np.stack([np.full_like(zs, P), zs], 1), [[P, z1]],
                             np.stack([R * tt[:0:-1], np.full(len(tt) - 1, z1)], 1),
                             [[0.0, z1]], np.stack([np.zeros_like(zs), zs[::-1]], 1)])
        ids = np.concatenate([bot, bot[:1], sm[1:-1], top[:1], top[:0:-1], top[:1],
                              sm[-2:0:-1]])
        M.face([(uv, ids)],
               lambda uv, R=R: np.stack([bx + R * np.cos(uv[:, 0] / R),
                                         by + R * np.sin(uv[:, 0] / R), uv[:, 1]], 1),
               flip=True)  # d/du x d/dv points away from the axis: into the material
    V = np.concatenate(M.points)
    F = np.concatenate(M.faces).astype(np.int64)
    _check_closed(F, len(V))
    return V, F, creases


def _check_closed(F: np.ndarray, n: int) -> None:
    """Raise unless every directed edge occurs once and its reverse once."""
    d = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    key = d[:, 0] * n + d[:, 1]
    rev = d[:, 1] * n + d[:, 0]
    uniq = np.unique(key)
    if len(uniq) != len(key) or not np.isin(rev, uniq).all():
        raise RuntimeError("stepped_block: the faces do not conform (try another h or seed)")
