"""Point clouds of the analytic shapes, with their exact feature curves, per-point truth and noise.

The mesh cases of :mod:`voroskel.datasets.truth` have point versions here, so the noise
sweep of the comparison also runs on point clouds and is scored by the same one-to-one
matched metric (:mod:`voroskel.datasets.metrics`).

Conventions
-----------
* Points lie on the **exact** surface (not on mesh vertices), area-uniform: each
  shape is sampled through a parametrization whose area element is known in closed
  form, by rejection against its maximum (``rng = np.random.default_rng(seed)``;
  batches, never a loop over points). With ``blue_noise`` the area-uniform candidates
  are thinned by Poisson-disk rejection (:func:`poisson_disk_thin`): the points keep a
  minimum distance, as a scanner's do, and their density stays uniform on average.
* ``spacing`` is the unit of every tolerance: ``sqrt(2 A / (sqrt(3) n))``, the edge
  length of the triangular lattice of the same density (area ``A``, ``n`` points), so
  it plays the role of the average edge length ``h`` of a mesh.
* Exact **feature curves** (:class:`FeatureCurve`: a segment, a horizontal circle or
  an ellipse in ``z = 0``), labelled :data:`~voroskel.datasets.metrics.RIDGE` (convex)
  or :data:`~voroskel.datasets.metrics.RAVINE` (concave), as derived in
  :mod:`voroskel.datasets.truth`. Every point carries its exact distance to the
  nearest curve, that curve's index and label, so the per-point labels "within
  ``t`` spacings of a feature" exist for any ``t`` (:meth:`PointShape.labels`).
* Shapes (:data:`POINT_SHAPES`): the ellipsoid, the lens, the twin spheroids, a box
  (12 edges), the torus, the stepped block (planes and cylinders, 23 convex and 2
  concave creases) and the peanut (smooth ridges and a smooth ravine).
* Blue noise thins the creases slightly: two candidates on either side of a crease
  exclude each other by their chord distance, so within a spacing of the box's edges
  there are about 2 % fewer points than area-uniform sampling puts there (measured).
* The torus has no feature curve: its larger principal curvature ``1/r`` is constant,
  so nothing satisfies the strict-extremum condition of a ridge, and
  ``|k_min| <= 1/(R - r) < 1/r`` (for ``R > 2r``) rules out a ravine. It is the
  featureless control (every detection on it is a false positive).
* **Noise** (:func:`normal_noise`, :func:`isotropic_noise`) is a Gaussian with standard
  deviation given as a fraction of the bounding-box diagonal; the noisy point ``i`` is
  judged at the clean point ``i`` (:meth:`PointShape.judge_at_clean`), as the mesh
  comparison judges a noisy mesh at its clean vertices.
* Scoring: a detected polyline through the points is a chain of point indices;
  :func:`polyline_edges` turns chains into the ``(V, edges, ridge, ravine)`` that
  :class:`~voroskel.datasets.metrics.Evaluator` takes, and :func:`evaluate_polylines`
  scores them. :meth:`PointShape.truth` is the :class:`~voroskel.datasets.metrics.Truth`
  (dense polylines of the exact curves, ``h = spacing``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from voroskel.datasets.metrics import RAVINE, RIDGE, Evaluator, Truth
from voroskel.datasets.shapes import BLOCK_CORNERS, BLOCK_FACES, BlockDims, PeanutMeridian
from voroskel.errors import InputError

#: Median of ``|N(0, 1)|`` (``scipy.stats.norm.ppf(0.75)``): turns a median displacement into
#: the standard deviation of a Gaussian one (PCED's 0.27 % median is a sigma of 0.40 %).
HALF_NORMAL_MEDIAN = 0.6744897501960817


class PointShapeError(InputError):
    """A point-shape parameter cannot be used (count, shape dimensions, noise level)."""


@dataclass(frozen=True)
class PointSamplingParams:
    """How the analytic shapes are sampled (candidate section for ``voroskel.params``).

    Attributes
    ----------
    n_points : int
        Target count; the comparison's meshes have 2-10 thousand vertices, so 20000
        points give a comparable spacing on the bigger shapes.
    blue_noise : bool
        Poisson-disk thinning instead of plain area-uniform (i.i.d.) sampling.
    poisson_radius : float
        Minimum distance of the blue-noise points, in spacings: with 0.6 the dart
        throwing saturates at about ``1.67 n`` points (random sequential adsorption
        covers 0.547 of the plane with the disks of diameter ``r``), well above ``n``.
    oversample : float
        Candidates per target point for the blue-noise thinning: 6 candidates keep
        about ``1.18 n`` points on every shape (measured), so the target is reached with
        a margin; the first ``n`` of them in the random candidate order are kept.
    """

    n_points: int = 20000
    blue_noise: bool = False
    poisson_radius: float = 0.6
    oversample: float = 6.0


# --- exact feature curves ----------------------------------------------------------------


@dataclass(frozen=True)
class FeatureCurve:
    """One exact feature curve: a segment, a horizontal circle, or an ellipse in ``z = 0``.

    Attributes
    ----------
    name : str
    label : int
        :data:`RIDGE` or :data:`RAVINE`.
    kind : str
        ``"segment"`` (``a``, ``b``: its end points), ``"circle"`` (``center``,
        ``radius``; in the plane ``z = center[2]``) or ``"ellipse"`` (semi-axes
        ``radius`` along ``x`` and ``minor`` along ``y``, centred at the origin, in
        ``z = 0``).
    """

    name: str
    label: int
    kind: str
    a: tuple[float, float, float] = (0.0, 0.0, 0.0)
    b: tuple[float, float, float] = (0.0, 0.0, 0.0)
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    minor: float = 0.0

    def length(self) -> float:
        """Exact length (the ellipse's by its complete elliptic integral)."""
        if self.kind == "segment":
            return float(np.linalg.norm(np.subtract(self.b, self.a)))
        if self.kind == "circle":
            return float(2 * np.pi * self.radius)
        from scipy.special import ellipe

        return float(4 * self.radius * ellipe(1 - (self.minor / self.radius) ** 2))

    def polyline(self, step: float) -> np.ndarray:
        """Dense polyline, vertices on the curve at most about ``step`` apart (closed
        curves repeat their first point)."""
        n = max(int(np.ceil(self.length() / step)), 8)
        if self.kind == "segment":
            t = np.linspace(0.0, 1.0, n + 1)[:, None]
            return np.asarray(self.a) + t * np.subtract(self.b, self.a)
        t = np.linspace(0.0, 2 * np.pi, n + 1)
        t[-1] = 0.0  # exactly the first point: the chain closes
        if self.kind == "circle":
            c = self.center
            return np.stack([c[0] + self.radius * np.cos(t), c[1] + self.radius * np.sin(t),
                             np.full_like(t, c[2])], 1)
        return np.stack([self.radius * np.cos(t), self.minor * np.sin(t), 0 * t], 1)

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Exact Euclidean distance of points ``p`` (k, 3) to the curve."""
        p = np.asarray(p, dtype=np.float64)
        if self.kind == "segment":
            a, d = np.asarray(self.a), np.subtract(self.b, self.a)
            t = np.clip(((p - a) @ d) / float(d @ d), 0.0, 1.0)
            return np.linalg.norm(p - (a + t[:, None] * d), axis=1)
        if self.kind == "circle":
            q = p - np.asarray(self.center)
            return np.hypot(np.hypot(q[:, 0], q[:, 1]) - self.radius, q[:, 2])
        return np.hypot(ellipse_distance_2d(p[:, 0], p[:, 1], self.radius, self.minor),
                        p[:, 2])


def ellipse_distance_2d(x: np.ndarray, y: np.ndarray, e0: float, e1: float,
                        iterations: int = 120) -> np.ndarray:
    """Exact distance of planar points to the ellipse ``x²/e0² + y²/e1² = 1``, ``e0 >= e1``.

    The nearest point is ``(r0 x / (s + r0), y / (s + 1))`` in the first quadrant
    (``r0 = (e0/e1)²``), where ``s`` is the root of the decreasing
    ``G(s) = (r0 z0 / (s + r0))² + (z1 / (s + 1))² - 1`` (``z = (x/e0, y/e1)``), found
    by bisection in ``[z1 - 1, |(r0 z0, z1)| - 1]`` (Eberly's robust method; 120
    halvings reach rounding). On the major axis inside the evolute's cusp the nearest
    point is off the axis, in closed form.
    """
    x, y = np.abs(np.asarray(x, dtype=np.float64)), np.abs(np.asarray(y, dtype=np.float64))
    r0 = (e0 / e1) ** 2
    z0, z1 = x / e0, y / e1
    lo = z1 - 1.0
    hi = np.where(z0**2 + z1**2 < 1, 0.0, np.hypot(r0 * z0, z1) - 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):  # y = 0 is replaced below
        for _ in range(iterations):  # over all points at once
            s = 0.5 * (lo + hi)
            g = (r0 * z0 / (s + r0)) ** 2 + (z1 / (s + 1.0)) ** 2 - 1.0
            lo, hi = np.where(g > 0, s, lo), np.where(g > 0, hi, s)
        s = 0.5 * (lo + hi)
        qx, qy = r0 * x / (s + r0), y / (s + 1.0)
    on_axis = y == 0
    if on_axis.any():
        # y = 0: inside the cusp x < (e0² - e1²)/e0 the nearest point leaves the axis
        cusp = on_axis & (x < (e0**2 - e1**2) / e0)
        qx = np.where(on_axis, np.where(cusp, e0**2 * x / (e0**2 - e1**2), e0), qx)
        qy = np.where(on_axis, np.where(cusp, e1 * np.sqrt(np.clip(1 - (qx / e0) ** 2, 0, 1)),
                                        0.0), qy)
    return np.hypot(x - qx, y - qy)


# --- the sampled shape -------------------------------------------------------------------


@dataclass
class PointShape:
    """A point sampling of an analytic shape with its exact truth.

    Attributes
    ----------
    name : str
    points : (n, 3) float array
        On the exact surface.
    normals : (n, 3) float array
        Exact outward unit normals (for tests and noise only: detectors never get them).
    area : float
        Exact surface area.
    spacing : float
        ``sqrt(2 area / (sqrt(3) n))``: the unit of tolerances (module conventions).
    curves : list of FeatureCurve
    feature_distance : (n,) float array
        Exact distance of every point to the nearest feature curve (``inf`` if none).
    feature_curve : (n,) int array
        Index of that curve in ``curves`` (-1 if none).
    feature_label : (n,) int array
        Its label (-1 if none).
    residual : callable
        ``residual(p)``: the shape's implicit equation, 0 on the surface, scaled to be
        relative (dimensionless).
    description : str
    """

    name: str
    points: np.ndarray
    normals: np.ndarray
    area: float
    spacing: float
    curves: list[FeatureCurve]
    feature_distance: np.ndarray
    feature_curve: np.ndarray
    feature_label: np.ndarray
    residual: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    description: str = ""

    @property
    def diagonal(self) -> float:
        """Bounding-box diagonal of the points (the unit of the noise levels)."""
        return float(np.linalg.norm(self.points.max(0) - self.points.min(0)))

    def labels(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Per-point truth ``(ridge, ravine)``: within ``t`` spacings of a true ridge
        (ravine), judged by the nearest curve."""
        near = self.feature_distance <= t * self.spacing
        return near & (self.feature_label == RIDGE), near & (self.feature_label == RAVINE)

    def truth(self, step: float = 0.1) -> Truth:
        """The exact curves as a :class:`Truth` (polylines every ``step`` spacings,
        ``h = spacing``), for :class:`~voroskel.datasets.metrics.Evaluator`.

        A tenth of a spacing keeps the chords' error on the circles (``step² / 8R``)
        far below the metric's resolution of ``h/20``."""
        lines = {RIDGE: [], RAVINE: []}
        for c in self.curves:
            lines[c.label].append(c.polyline(step * self.spacing))
        return Truth.from_polylines(self.name, lines[RIDGE], lines[RAVINE], self.spacing,
                                    self.description)

    def judge_at_clean(self, index: np.ndarray) -> np.ndarray:
        """Where points of a noisy copy are judged: point ``i`` at the clean point ``i``."""
        return self.points[np.asarray(index, dtype=np.int64)]


def _finish(name: str, points: np.ndarray, normals: np.ndarray, area: float,
            curves: list[FeatureCurve], residual: Callable[[np.ndarray], np.ndarray],
            description: str) -> PointShape:
    n = len(points)
    if curves:
        d = np.stack([c.distance(points) for c in curves])
        idx = np.argmin(d, axis=0)
        dist = d[idx, np.arange(n)]
        lab = np.array([c.label for c in curves])[idx]
    else:
        dist, idx, lab = np.full(n, np.inf), np.full(n, -1), np.full(n, -1)
    return PointShape(name, points, normals, float(area),
                      float(np.sqrt(2 * area / (np.sqrt(3) * n))), curves, dist,
                      idx.astype(np.int64), lab.astype(np.int64), residual, description)


def _check_count(n: int) -> None:
    if not isinstance(n, int | np.integer) or n < 5:
        raise PointShapeError(f"a point shape needs at least 5 points, got {n!r}")


def _rejection(rng: np.random.Generator, n: int,
               draw: Callable[[int], tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """``n`` accepted draws: ``draw(m)`` gives ``m`` candidates (rows) and their acceptance
    probabilities; batches of candidates until enough are accepted, first ``n`` kept."""
    got, total = [], 0
    m = n
    while total < n:
        cand, prob = draw(m)
        keep = cand[rng.uniform(size=len(cand)) < prob]
        got.append(keep)
        total += len(keep)
        m = max(2 * (n - total), 64)  # the acceptance rate is above one half here
    return np.concatenate(got)[:n]


def poisson_disk_thin(points: np.ndarray, radius: float, n: int) -> np.ndarray:
    """Indices of the first ``n`` points kept by dart throwing in the given order.

    A point is kept unless an earlier kept point lies within ``radius``: the sequential
    greedy independent set of the ``radius`` graph, computed in rounds (every undecided
    point whose earlier undecided neighbours are all rejected is kept, and its
    neighbours rejected), which gives exactly the sequential result. The candidates
    must come in random order, so that the first ``n`` kept are evenly spread.

    Raises
    ------
    PointShapeError
        If fewer than ``n`` points survive (radius too big for the candidates).
    """
    m = len(points)
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    i, j = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
    state = np.zeros(m, dtype=np.int8)  # 0 undecided, 1 kept, -1 rejected
    while (state == 0).any():
        # a point is blocked while an earlier neighbour is still undecided
        live = (state[i] == 0) & (state[j] == 0)
        blocked = np.zeros(m, dtype=bool)
        blocked[j[live]] = True
        new = (state == 0) & ~blocked
        state[new] = 1
        hit = np.zeros(m, dtype=bool)
        hit[j[new[i]]] = True
        hit[i[new[j]]] = True
        state[hit & (state == 0)] = -1
        keep = (state[i] == 0) | (state[j] == 0)
        i, j = i[keep], j[keep]
    kept = np.flatnonzero(state == 1)
    if len(kept) < n:
        raise PointShapeError(f"Poisson-disk thinning kept {len(kept)} of {n} points: "
                              "lower the radius or raise the oversampling")
    return kept[:n]


def _sample(rng: np.random.Generator, n: int, params: PointSamplingParams, area: float,
            draw: Callable[[int], np.ndarray]) -> np.ndarray:
    """``n`` area-uniform samples, i.i.d. or blue-noise thinned (rows of ``draw``)."""
    if not params.blue_noise:
        return draw(n)
    spacing = np.sqrt(2 * area / (np.sqrt(3) * n))
    cand = draw(int(np.ceil(params.oversample * n)))
    return cand[poisson_disk_thin(cand[:, :3], params.poisson_radius * spacing, n)]


def _params(n: int | None, seed: int, blue_noise: bool | None,
            params: PointSamplingParams | None) -> tuple[int, np.random.Generator,
                                                         PointSamplingParams]:
    p = params or PointSamplingParams()
    if blue_noise is not None:
        p = replace(p, blue_noise=blue_noise)
    n = p.n_points if n is None else n
    _check_count(n)
    return int(n), np.random.default_rng(seed), p


# --- spheroid caps (lens, twin spheroids) -------------------------------------------------


def _spheroid_cap_area(a: float, c: float, cos_lo: float) -> float:
    """Area of ``(a sin t cos φ, a sin t sin φ, c cos t)`` for ``cos t >= cos_lo``
    (Gauss-Legendre in ``t``; the integrand is smooth, so to rounding)."""
    x, w = np.polynomial.legendre.leggauss(96)
    t1 = np.arccos(cos_lo)
    t = (x + 1) * t1 / 2
    f = 2 * np.pi * a * np.sin(t) * np.sqrt(a**2 * np.cos(t) ** 2 + c**2 * np.sin(t) ** 2)
    return float((f * w).sum() * t1 / 2)


def _spheroid_caps(rng: np.random.Generator, a: float, c: float, z0: float, cos_lo: float
                   ) -> Callable[[int], np.ndarray]:
    """Draws of the cap ``cos t >= cos_lo`` of the spheroid centred at ``(0, 0, z0)``,
    and of its mirror image in ``z = 0`` (a fair coin each): rows ``(x, y, z, nx, ny, nz)``.

    The map from the unit sphere has area element ``a c sin t |∇|`` with
    ``|∇|² = sin² t / a² + cos² t / c²`` (up to the factor ``a``), at most ``1/c²``
    for ``a > c``; ``cos t`` uniform is the sphere's uniform measure, so accepting with
    ``|∇| c`` gives area-uniform points.
    """
    def draw_raw(m: int) -> tuple[np.ndarray, np.ndarray]:
        ct = rng.uniform(cos_lo, 1.0, m)
        st = np.sqrt(1 - ct**2)
        phi = rng.uniform(0, 2 * np.pi, m)
        grad = np.sqrt(st**2 / a**2 + ct**2 / c**2)
        P = np.stack([a * st * np.cos(phi), a * st * np.sin(phi), z0 + c * ct], 1)
        N = np.stack([st * np.cos(phi) / a, st * np.sin(phi) / a, ct / c], 1) / grad[:, None]
        flip = rng.uniform(size=m) < 0.5
        P[flip, 2] *= -1
        N[flip, 2] *= -1
        return np.concatenate([P, N], 1), grad * c

    return lambda m: _rejection(rng, m, draw_raw)


def _spheroid_residual(a: float, c: float, z0: float) -> Callable[[np.ndarray], np.ndarray]:
    # the mirrored cap satisfies the same equation in |z|
    return lambda p: (p[:, 0] ** 2 + p[:, 1] ** 2) / a**2 + (np.abs(p[:, 2]) - z0) ** 2 / c**2 - 1


def lens_points(n: int | None = None, seed: int = 0, a: float = 1.0, c: float = 0.8,
                crease_angle: float = np.pi / 3, blue_noise: bool | None = None,
                params: PointSamplingParams | None = None) -> PointShape:
    """Points of the lens of :func:`voroskel.datasets.shapes.lens`: the caps ``z >= 0`` of
    ``(x² + y²)/a² + (z + h)²/c² = 1`` (``h = c cos crease_angle``) and its mirror image;
    ridge: the crease circle of radius ``a sin crease_angle`` in ``z = 0``."""
    n, rng, p = _params(n, seed, blue_noise, params)
    if not (a > c > 0 and 0 < crease_angle < np.pi / 2):
        raise PointShapeError("the lens needs a > c > 0 and a crease angle in (0, pi/2)")
    h = c * np.cos(crease_angle)
    area = 2 * _spheroid_cap_area(a, c, np.cos(crease_angle))
    S = _sample(rng, n, p, area, _spheroid_caps(rng, a, c, -h, np.cos(crease_angle)))
    crease = FeatureCurve("crease circle", RIDGE, "circle", radius=a * np.sin(crease_angle))
    return _finish("lens", S[:, :3], S[:, 3:], area, [crease], _spheroid_residual(a, c, -h),
                   "lens; ridge: its sharp convex crease circle")


def twin_points(n: int | None = None, seed: int = 0, a: float = 1.0, c: float = 0.8,
                d: float = 0.4, blue_noise: bool | None = None,
                params: PointSamplingParams | None = None) -> PointShape:
    """Points of :func:`voroskel.datasets.truth.twin_spheroids`: the union of the spheroids
    ``(x² + y²)/a² + (z ∓ d)²/c² = 1``; ridges: their equators ``z = ±d``; ravine: the
    concave crease circle of radius ``a sqrt(1 - d²/c²)`` in ``z = 0``."""
    n, rng, p = _params(n, seed, blue_noise, params)
    if not (a > c > d > 0):
        raise PointShapeError("the twin spheroids need a > c > d > 0")
    area = 2 * _spheroid_cap_area(a, c, -d / c)
    S = _sample(rng, n, p, area, _spheroid_caps(rng, a, c, d, -d / c))
    curves = [FeatureCurve("upper equator", RIDGE, "circle", center=(0.0, 0.0, d), radius=a),
              FeatureCurve("lower equator", RIDGE, "circle", center=(0.0, 0.0, -d), radius=a),
              FeatureCurve("crease circle", RAVINE, "circle",
                           radius=a * np.sqrt(1 - d * d / (c * c)))]
    return _finish("twin", S[:, :3], S[:, 3:], area, curves, _spheroid_residual(a, c, d),
                   "two fused oblate spheroids; ridges: their equators; ravine: their sharp "
                   "concave crease circle")


# --- ellipsoid, torus, box ----------------------------------------------------------------


def ellipsoid_area(a: float, b: float, c: float) -> float:
    """Exact area of the ellipsoid with semi-axes ``a > b > c`` (Legendre's formula)."""
    from scipy.special import ellipeinc, ellipkinc

    phi = np.arccos(c / a)
    m = a * a * (b * b - c * c) / (b * b * (a * a - c * c))
    s = np.sin(phi)
    return float(2 * np.pi * c * c + 2 * np.pi * a * b / s
                 * (ellipeinc(phi, m) * s * s + ellipkinc(phi, m) * (1 - s * s)))


def ellipsoid_points(n: int | None = None, seed: int = 0, a: float = 3.0, b: float = 2.0,
                     c: float = 1.0, blue_noise: bool | None = None,
                     params: PointSamplingParams | None = None) -> PointShape:
    """Points of ``x²/a² + y²/b² + z²/c² = 1`` (``a > b > c``); ridge: the ellipse ``z = 0``.

    A uniform point ``u`` of the unit sphere maps to ``(a u0, b u1, c u2)`` with area
    element ``abc |(u0/a, u1/b, u2/c)|``, at most ``ab``: accepted with its ratio.
    """
    n, rng, p = _params(n, seed, blue_noise, params)
    if not (a > b > c > 0):
        raise PointShapeError("the ellipsoid needs semi-axes a > b > c > 0")
    ax = np.array([a, b, c])

    def raw(m: int) -> tuple[np.ndarray, np.ndarray]:
        u = rng.normal(size=(m, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        g = u / ax
        gn = np.linalg.norm(g, axis=1)
        return np.concatenate([u * ax, g / gn[:, None]], 1), gn * c

    area = ellipsoid_area(a, b, c)
    S = _sample(rng, n, p, area, lambda m: _rejection(rng, m, raw))
    ridge = FeatureCurve("section z = 0", RIDGE, "ellipse", radius=a, minor=b)
    return _finish("ellipsoid", S[:, :3], S[:, 3:], area, [ridge],
                   lambda q: ((q / ax) ** 2).sum(1) - 1,
                   f"ellipsoid {a:g}:{b:g}:{c:g}; ridge: the section z = 0")


def torus_points(n: int | None = None, seed: int = 0, R: float = 2.0, r: float = 0.6,
                 blue_noise: bool | None = None, params: PointSamplingParams | None = None
                 ) -> PointShape:
    """Points of the torus of :func:`voroskel.datasets.shapes.torus` (no feature curve: see
    the module conventions). Area element ``r (R + r cos v)``: ``v`` accepted with
    ``(R + r cos v) / (R + r)``."""
    n, rng, p = _params(n, seed, blue_noise, params)
    if not (R > 2 * r > 0):
        raise PointShapeError("the torus needs R > 2 r > 0 (else it has ravines)")

    def raw(m: int) -> tuple[np.ndarray, np.ndarray]:
        u, v = rng.uniform(0, 2 * np.pi, m), rng.uniform(0, 2 * np.pi, m)
        N = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], 1)
        P = np.stack([R * np.cos(u), R * np.sin(u), 0 * u], 1) + r * N
        return np.concatenate([P, N], 1), (R + r * np.cos(v)) / (R + r)

    area = 4 * np.pi**2 * R * r
    S = _sample(rng, n, p, area, lambda m: _rejection(rng, m, raw))
    return _finish("torus", S[:, :3], S[:, 3:], area, [],
                   lambda q: ((np.hypot(q[:, 0], q[:, 1]) - R) ** 2 + q[:, 2] ** 2) / r**2 - 1,
                   f"torus R = {R:g}, r = {r:g}; no ridge or ravine (featureless control)")


def box_points(n: int | None = None, seed: int = 0, size: Sequence[float] = (2.0, 2.0, 2.0),
               blue_noise: bool | None = None, params: PointSamplingParams | None = None
               ) -> PointShape:
    """Points of the box ``|x| <= sx/2, |y| <= sy/2, |z| <= sz/2``; ridges: its 12 edges
    (convex, 90 degrees). A face is drawn with probability proportional to its area,
    then a uniform point on it (its fixed coordinate set exactly)."""
    n, rng, p = _params(n, seed, blue_noise, params)
    half = np.asarray(size, dtype=np.float64) / 2
    if half.shape != (3,) or not (half > 0).all():
        raise PointShapeError("the box needs three positive side lengths")
    face_area = np.array([4 * half[1] * half[2], 4 * half[0] * half[2], 4 * half[0] * half[1]])
    area = 2 * float(face_area.sum())

    def draw(m: int) -> np.ndarray:
        axis = rng.choice(3, size=m, p=face_area / face_area.sum())
        sign = np.where(rng.uniform(size=m) < 0.5, -1.0, 1.0)
        P = rng.uniform(-1, 1, (m, 3)) * half
        rows = np.arange(m)
        P[rows, axis] = sign * half[axis]
        N = np.zeros((m, 3))
        N[rows, axis] = sign
        return np.concatenate([P, N], 1)

    S = _sample(rng, n, p, area, draw)
    curves = []
    for axis in range(3):  # the 4 edges parallel to each axis
        o1, o2 = [k for k in range(3) if k != axis]
        for s1 in (-1.0, 1.0):
            for s2 in (-1.0, 1.0):
                a, b = np.zeros(3), np.zeros(3)
                a[o1] = b[o1] = s1 * half[o1]
                a[o2] = b[o2] = s2 * half[o2]
                a[axis], b[axis] = -half[axis], half[axis]
                curves.append(FeatureCurve(f"edge along {'xyz'[axis]} ({s1:+g}, {s2:+g})",
                                           RIDGE, "segment", a=tuple(a), b=tuple(b)))
    return _finish("box", S[:, :3], S[:, 3:], area, curves,
                   lambda q: np.abs(q / half).max(1) - 1,
                   f"box {half[0] * 2:g} x {half[1] * 2:g} x {half[2] * 2:g}; ridges: its 12 edges")


def _meridian_distance(mer: PeanutMeridian, rho: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Distance of points ``(rho, z)`` of the half-plane to the peanut's meridian: the
    nearest of 8193 samples, then Newton steps on ``(m(s) - q) . m'(s) = 0`` (``m' =
    (cos θ, -sin θ)``, ``m'' = -k (sin θ, cos θ)``), kept inside the sample's interval."""
    S = mer.S
    t = np.linspace(0.0, 2 * S, 8193)
    r, zt = mer.rz(t)
    _, k = cKDTree(np.stack([r, zt], 1)).query(np.stack([rho, z], 1))
    s = t[k]
    lo, hi = np.maximum(s - (t[1] - t[0]), 0.0), np.minimum(s + (t[1] - t[0]), 2 * S)
    for _ in range(4):  # quadratic convergence from within a sample: 1e-6, 1e-12, ...
        ms_r, ms_z = mer.rz(s)
        th, kk = mer.angle(s), mer.curvature(s)
        dr, dz = rho - ms_r, z - ms_z
        f = -(dr * np.cos(th) - dz * np.sin(th))
        fp = 1 + kk * (dr * np.sin(th) + dz * np.cos(th))
        s = np.clip(s - f / np.where(np.abs(fp) > 1e-12, fp, 1e-12), lo, hi)
    ms_r, ms_z = mer.rz(s)
    return np.hypot(rho - ms_r, z - ms_z)


def peanut_points(n: int | None = None, seed: int = 0, meridian: PeanutMeridian | None = None,
                  blue_noise: bool | None = None, params: PointSamplingParams | None = None
                  ) -> PointShape:
    """Points of the peanut of :func:`voroskel.datasets.shapes.peanut`; ridges: the two
    parallels of maximal meridian curvature; ravine: the neck (smooth features, closed
    form in :mod:`voroskel.datasets.truth`).

    Arc length ``s`` uniform in ``[0, 2S]`` is accepted with ``r(s) / r_max`` (the area
    element is ``r ds dφ``), ``r`` from a cubic spline through 8193 exact samples
    (relative error below 1e-13: the density is uniform to that) and ``r_max`` its
    maximum raised by 1e-3 (any bound keeps the sampling exact); the Poisson-disk
    thinning also sees the spline's positions. The kept points are then placed
    exactly (:meth:`~voroskel.datasets.shapes.PeanutMeridian.rz`, to rounding), which
    costs a Gauss-Legendre integral per point. The residual is the distance to the
    meridian in the half-plane, relative to ``S``.
    """
    from scipy.interpolate import CubicSpline

    n, rng, p = _params(n, seed, blue_noise, params)
    mer = meridian or PeanutMeridian()
    S = mer.S
    tab = np.linspace(0.0, 2 * S, 8193)
    r_tab, z_tab = mer.rz(tab)
    r_of, z_of = CubicSpline(tab, r_tab), CubicSpline(tab, z_tab)
    r_max = 1.001 * float(r_tab.max())

    def raw(m: int) -> tuple[np.ndarray, np.ndarray]:
        s = rng.uniform(0.0, 2 * S, m)
        phi = rng.uniform(0.0, 2 * np.pi, m)
        r = r_of(s)
        P = np.stack([r * np.cos(phi), r * np.sin(phi), z_of(s), s, phi], 1)
        return P, r / r_max

    x, w = np.polynomial.legendre.leggauss(200)
    area = float(2 * np.pi * (mer.rz(S * (x + 1))[0] * w).sum() * S)
    sp = _sample(rng, n, p, area, lambda m: _rejection(rng, m, raw))[:, 3:]
    r, z = mer.rz(sp[:, 0])
    th, phi = mer.angle(sp[:, 0]), sp[:, 1]
    P = np.stack([r * np.cos(phi), r * np.sin(phi), z], 1)
    N = np.stack([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi), np.cos(th)], 1)
    (rr, rn), (zr, _) = mer.rz(np.array([mer.ridge_s, S]))
    curves = [FeatureCurve("northern ridge parallel", RIDGE, "circle", center=(0, 0, zr),
                           radius=rr),
              FeatureCurve("southern ridge parallel", RIDGE, "circle", center=(0, 0, -zr),
                           radius=rr),
              FeatureCurve("neck", RAVINE, "circle", radius=rn)]
    return _finish("peanut", P, N, area, curves,
                   lambda q: _meridian_distance(mer, np.hypot(q[:, 0], q[:, 1]), q[:, 2]) / S,
                   "smooth surface of revolution with two lobes; ridges: the parallels of "
                   "maximal meridian curvature; ravine: the neck")


def _in_polygon(P: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd test of 2D points ``P`` (m, 2) against a small closed polygon (k, 2)."""
    A, B = poly, np.roll(poly, -1, axis=0)
    crosses = (A[:, 1] > P[:, None, 1]) != (B[:, 1] > P[:, None, 1])
    dy = np.where(crosses, B[:, 1] - A[:, 1], 1.0)
    x_at = A[:, 0] + (P[:, None, 1] - A[:, 1]) * (B[:, 0] - A[:, 0]) / dy
    return (crosses & (P[:, None, 0] < x_at)).sum(1) % 2 == 1


def block_points(n: int | None = None, seed: int = 0, dims: BlockDims | None = None,
                 blue_noise: bool | None = None, params: PointSamplingParams | None = None
                 ) -> PointShape:
    """Points of the stepped block of :func:`voroskel.datasets.shapes.stepped_block`.

    Its faces, each sampled in proportion to its exact area: the seven faces of the
    extruded profile (the bottom without the bore's disk, the ledge without the
    counterbore's), the two end faces (the profile polygon), the counterbore's floor
    (an annulus) and the two cylinder walls (normals toward the axis: the material is
    outside). Uniform points of a face by rejection in its bounding rectangle (in its
    own 2D coordinates). Feature curves: the 25 creases of ``stepped_block`` (7 along
    ``y``, 14 outline segments, 4 circles), labelled by convexity as there.
    """
    n, rng, p = _params(n, seed, blue_noise, params)
    d = dims or BlockDims()
    prof, W = d.profile(), d.width
    bx, by, R1, R2, H1 = d.bore_x, d.bore_y, d.bore_r, d.counterbore_r, d.low
    zf = H1 - d.counterbore_depth
    if not (R1 < R2 < min(bx, d.step - bx, by, W - by) and 0 < zf < H1):
        raise PointShapeError("the counterbored bore must fit inside the ledge")
    k = len(prof)
    edge = np.roll(prof, -1, axis=0) - prof
    ln = np.linalg.norm(edge, axis=1)
    unit = edge / ln[:, None]
    hole = {BLOCK_FACES.index("bottom"): R1, BLOCK_FACES.index("ledge"): R2}
    x2, z2 = prof[:, 0], prof[:, 1]
    poly_area = 0.5 * abs(float((x2 * np.roll(z2, -1) - np.roll(x2, -1) * z2).sum()))
    # faces: k extrusion faces, 2 end faces, the floor, 2 walls
    areas = np.concatenate([ln * W - np.array([np.pi * hole.get(i, 0.0) ** 2
                                                for i in range(k)]),
                            [poly_area, poly_area, np.pi * (R2**2 - R1**2),
                             2 * np.pi * R1 * zf, 2 * np.pi * R2 * (H1 - zf)]])
    area = float(areas.sum())
    lo, hi = prof.min(0), prof.max(0)

    def face_points(f: int, m: int) -> tuple[np.ndarray, np.ndarray]:
        """``m`` uniform points of face ``f`` and their normals (some rejected: fewer)."""
        if f < k:  # extrusion face: along the profile edge x across y
            t, y = rng.uniform(0, ln[f], m), rng.uniform(0, W, m)
            xz = prof[f] + t[:, None] * unit[f]
            P = np.stack([xz[:, 0], y, xz[:, 1]], 1)
            if f in hole:
                P = P[np.hypot(P[:, 0] - bx, P[:, 1] - by) >= hole[f]]
            N = np.tile([unit[f, 1], 0.0, -unit[f, 0]], (len(P), 1))
            return P, N
        if f < k + 2:  # end face y = 0 or y = W
            xz = rng.uniform(lo, hi, (m, 2))
            xz = xz[_in_polygon(xz, prof)]
            y = 0.0 if f == k else W
            P = np.stack([xz[:, 0], np.full(len(xz), y), xz[:, 1]], 1)
            return P, np.tile([0.0, -1.0 if f == k else 1.0, 0.0], (len(P), 1))
        if f == k + 2:  # the floor annulus
            xy = rng.uniform(-R2, R2, (m, 2))
            rho = np.hypot(xy[:, 0], xy[:, 1])
            xy = xy[(rho >= R1) & (rho <= R2)]
            P = np.stack([bx + xy[:, 0], by + xy[:, 1], np.full(len(xy), zf)], 1)
            return P, np.tile([0.0, 0.0, 1.0], (len(P), 1))
        R, z0, z1 = (R1, 0.0, zf) if f == k + 3 else (R2, zf, H1)
        a = rng.uniform(0, 2 * np.pi, m)
        P = np.stack([bx + R * np.cos(a), by + R * np.sin(a), rng.uniform(z0, z1, m)], 1)
        return P, np.stack([-np.cos(a), -np.sin(a), np.zeros(m)], 1)

    def draw(m: int) -> np.ndarray:
        face = rng.choice(len(areas), size=m, p=areas / area)
        out = []
        for f in range(len(areas)):  # per face (12), never per point
            want = int((face == f).sum())
            got, total = [], 0
            while total < want:
                P, N = face_points(f, 2 * (want - total) + 16)
                got.append(np.concatenate([P, N], 1))
                total += len(P)
            out.append(np.concatenate(got)[:want] if got else np.zeros((0, 6)))
        S = np.concatenate(out)
        return S[rng.permutation(len(S))]  # random order (the Poisson-disk needs it)

    S = _sample(rng, n, p, area, draw)
    curves = []
    for i in range(k):
        u_in, u_out = unit[i - 1], unit[i]
        convex = bool(u_in[0] * u_out[1] - u_in[1] * u_out[0] > 0)
        curves.append(FeatureCurve(f"{BLOCK_CORNERS[i]} (along y)", RIDGE if convex else RAVINE,
                                   "segment", a=(prof[i, 0], 0.0, prof[i, 1]),
                                   b=(prof[i, 0], W, prof[i, 1])))
    for y in (0.0, W):
        for i in range(k):
            j = (i + 1) % k
            curves.append(FeatureCurve(f"{BLOCK_FACES[i]} at y = {y:g}", RIDGE, "segment",
                                       a=(prof[i, 0], y, prof[i, 1]),
                                       b=(prof[j, 0], y, prof[j, 1])))
    for name, R, z, lab in (("bore rim on the bottom", R1, 0.0, RIDGE),
                            ("bore rim on the counterbore floor", R1, zf, RIDGE),
                            ("counterbore floor corner", R2, zf, RAVINE),
                            ("counterbore rim on the ledge", R2, H1, RIDGE)):
        curves.append(FeatureCurve(name, lab, "circle", center=(bx, by, z), radius=R))
    # residual: the nearest of the faces' supporting planes and cylinders, relative to
    # the block's length (the tests check separately that points are inside their faces)
    nrm = np.stack([unit[:, 1], -unit[:, 0]], 1)
    off = (nrm * prof).sum(1)

    def residual(q: np.ndarray) -> np.ndarray:
        planes = np.abs(q[:, [0, 2]] @ nrm.T - off)
        ends = np.abs(np.stack([q[:, 1], q[:, 1] - W, q[:, 2] - zf], 1))
        rho = np.hypot(q[:, 0] - bx, q[:, 1] - by)
        walls = np.abs(np.stack([rho - R1, rho - R2], 1))
        return np.concatenate([planes, ends, walls], 1).min(1) / d.length

    return _finish("block", S[:, :3], S[:, 3:], area, curves, residual,
                   "stepped block with a chamfer and a counterbored bore; ridges: 23 convex "
                   "creases; ravines: the step's inner corner and the counterbore floor's "
                   "corner")


#: The point shapes by name (the comparison's sweep iterates over it).
POINT_SHAPES: dict[str, Callable[..., PointShape]] = {
    "ellipsoid": ellipsoid_points, "lens": lens_points, "twin": twin_points,
    "box": box_points, "torus": torus_points, "block": block_points,
    "peanut": peanut_points}


# --- noise ---------------------------------------------------------------------------------


def _check_sigma(sigma: float) -> None:
    if not (np.isfinite(sigma) and sigma >= 0):
        raise PointShapeError(f"the noise level must be finite and >= 0, got {sigma!r}")


def normal_noise(shape: PointShape, sigma: float, seed: int = 0) -> np.ndarray:
    """Points moved along their exact normals by ``N(0, (sigma D)²)``, ``D`` the bounding-box
    diagonal (PCED's noise; a median displacement ``m`` is ``sigma = m /``
    :data:`HALF_NORMAL_MEDIAN`). Row ``i`` is judged at ``shape.points[i]``."""
    _check_sigma(sigma)
    eps = np.random.default_rng(seed).normal(size=len(shape.points))
    return shape.points + (sigma * shape.diagonal * eps)[:, None] * shape.normals


def isotropic_noise(shape: PointShape, sigma: float, seed: int = 0) -> np.ndarray:
    """Points moved by ``N(0, (sigma D)² I)`` in 3D, ``D`` the bounding-box diagonal."""
    _check_sigma(sigma)
    eps = np.random.default_rng(seed).normal(size=shape.points.shape)
    return shape.points + sigma * shape.diagonal * eps


# --- scoring per-point labels ----------------------------------------------------------------


def label_scores(predicted: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """Precision, recall and Matthews correlation coefficient of per-point labels (the
    PCED protocol), e.g. ``predicted = ridge | ravine`` against ``np.logical_or(*shape.
    labels(t))``.

    Returns
    -------
    dict
        ``precision``, ``recall`` (NaN when their denominator is 0), ``mcc`` (0 when a
        row or column of the confusion matrix is empty, the usual convention), and the
        counts ``tp``, ``fp``, ``fn``, ``tn``.
    """
    pr, tr = np.asarray(predicted, dtype=bool), np.asarray(truth, dtype=bool)
    if pr.shape != tr.shape:
        raise PointShapeError(f"{pr.size} predicted labels for {tr.size} points")
    tp, fp = float(np.sum(pr & tr)), float(np.sum(pr & ~tr))
    fn, tn = float(np.sum(~pr & tr)), float(np.sum(~pr & ~tr))
    den = np.sqrt((tp + fp) * (tp + fn) * (tn + fp) * (tn + fn))
    nan = float("nan")
    return {"precision": tp / (tp + fp) if tp + fp else nan,
            "recall": tp / (tp + fn) if tp + fn else nan,
            "mcc": float((tp * tn - fp * fn) / den) if den > 0 else 0.0,
            "tp": tp, "fp": fp, "fn": fn, "tn": tn}


# --- scoring polylines through the points -------------------------------------------------


def polyline_edges(chains: Sequence[np.ndarray], labels: Sequence[int], n_points: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges and labels of polylines given as chains of point indices.

    Parameters
    ----------
    chains : sequence of (k_i,) int arrays
        Each polyline's points, in order (a closed one repeats its first index).
    labels : sequence of int
        :data:`RIDGE` or :data:`RAVINE` per chain.
    n_points : int

    Returns
    -------
    edges : (m, 2) int array
        Consecutive pairs (zero-length steps dropped).
    ridge, ravine : (m,) bool arrays
    """
    if len(chains) != len(labels):
        raise PointShapeError(f"{len(chains)} polylines but {len(labels)} labels")
    parts, labs = [np.zeros((0, 2), dtype=np.int64)], [np.zeros(0, dtype=np.int64)]
    for ch, lab in zip(chains, labels, strict=True):
        ch = np.asarray(ch, dtype=np.int64).ravel()
        if len(ch) and (ch.min() < 0 or ch.max() >= n_points):
            raise PointShapeError(f"a polyline names a point outside 0..{n_points - 1}")
        e = np.stack([ch[:-1], ch[1:]], 1)
        parts.append(e)
        labs.append(np.full(len(e), int(lab)))
    edges, lab = np.concatenate(parts), np.concatenate(labs)
    keep = edges[:, 0] != edges[:, 1]
    edges, lab = edges[keep], lab[keep]
    return edges, lab == RIDGE, lab == RAVINE


def evaluate_polylines(truth: Truth, V: np.ndarray, chains: Sequence[np.ndarray],
                       labels: Sequence[int], tol: float = 2.0) -> dict[str, float]:
    """One-to-one matched scores (:meth:`~voroskel.datasets.metrics.Evaluator.matched_scores`)
    of labelled polylines through the points ``V``.

    ``V`` are the positions where the points are judged: for a noisy cloud the clean
    positions (:meth:`PointShape.judge_at_clean`), for a clean one the points.
    """
    V = np.asarray(V, dtype=np.float64)
    edges, ridge, ravine = polyline_edges(chains, labels, len(V))
    return Evaluator(truth, V, edges, tol).matched_scores(ridge, ravine)


def truth_polylines(shape: PointShape, step: float = 0.1
                    ) -> tuple[np.ndarray, list[np.ndarray], list[int]]:
    """The exact curves in the form of a detection: stacked vertices, index chains, labels
    (a perfect detector's output, for checking the scoring)."""
    lines = [c.polyline(step * shape.spacing) for c in shape.curves]
    if not lines:
        return np.zeros((0, 3)), [], []
    offs = np.cumsum([0] + [len(p) for p in lines])
    chains = [np.arange(o, o + len(p)) for o, p in zip(offs[:-1], lines, strict=True)]
    for ch, p in zip(chains, lines, strict=True):
        if np.array_equal(p[0], p[-1]):
            ch[-1] = ch[0]  # a closed curve closes on its first vertex
    return np.concatenate(lines), chains, [c.label for c in shape.curves]
