"""Sharp-point detectors for point clouds (positions only), to compare voroskel with.

Two classic detectors that read nothing but the positions (never normals: on CAD samples
given normals reveal the creases), with their own small registry
:data:`POINT_DETECTORS`, one :class:`PointDetector` record each:

* ``surface_variation``: PCA of the ``k`` nearest neighbours, the surface variation
  ``σ = λ0 / (λ0 + λ1 + λ2)`` (Pauly, Gross, Kobbelt 2002; Pauly, Keiser, Gross 2003),
  a point sharp when ``σ`` reaches the value a ball centred on a 30° crease has.
* ``vcm_points``: the Voronoi covariance measure (Mérigot, Ovsjanikov, Guibas 2011) of
  the points themselves (:mod:`voroskel.baselines.covariance`: the Voronoi cells of the
  samples cut by a ball, summed over a convolution ball; no normals, no mesh), a point
  sharp when ``λ1 / (λ0 + λ1 + λ2)`` reaches CGAL's threshold, as the mesh version
  :mod:`voroskel.baselines.vcm` does on mesh vertices.

Conventions
-----------
* A detection is a :class:`PointLabels`: a bool label per input point, in input order,
  and the float score it thresholds (``label = score >= threshold``), so a sweep of
  thresholds costs nothing after one run.
* Eigenvalues are in increasing order ``λ0 <= λ1 <= λ2``.
* Lengths are in units of ``h``, the **median nearest-neighbour spacing** of the cloud
  (each point's distance to its nearest other point, coincident copies ignored), so
  every default is scale-free; on an even sampling ``h`` is the sampling step, the
  role the mean edge length plays for the mesh detectors.
* On grid-regular samples (CAD) the ``k``-th nearest neighbour is often a tie, which
  the KD-tree breaks by rounding: the surface variation of such a point may change when
  the cloud is moved or scaled (tested invariant on jittered samples only).
* Defaults were chosen a priori (reasons in each parameter's ``why``), not on the
  benchmark's models; the record's ``sweep`` serves the per-model tuned upper bound of a
  comparison, which no real use can reach.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from voroskel.baselines import covariance as vcov
from voroskel.errors import DegenerateInputError, InputError
from voroskel.points.creases import check_cloud

# --- the crease value of the surface variation -----------------------------------------

#: ``∫ t² - (∫ t)² / area`` of a unit half-disc ``{s² + t² <= 1, t >= 0}`` per unit area
#: of the full disc, over ``1/4``: the normal variance of two half-discs of a crease.
_HALF_DISC_NORMAL = 0.25 - 16.0 / (9.0 * np.pi**2)


def crease_surface_variation(angle_deg: float | np.ndarray) -> float | np.ndarray:
    """Surface variation ``λ0 / Σλ`` of a ball centred on a crease of exterior angle ``θ``.

    The ball meets the surface in two half-discs of radius ``r`` hinged on the crease
    line, each turned by ``θ/2`` from the common plane; with uniform area weight their
    covariance has eigenvalues ``r²/4`` (along the crease), ``r²/4 cos²(θ/2)`` (across)
    and ``r² sin²(θ/2) (1/4 - 16/(9π²))`` (along the bisector normal), so the ratio does
    not depend on ``r``: 0 for a flat surface, 0.0096 at 30°, 0.085 at 90°.

    Parameters
    ----------
    angle_deg : float or array
        Exterior (bending) angle in degrees, ``0`` flat, in ``[0, 180)``.

    Returns
    -------
    float or array
    """
    half = np.radians(np.asarray(angle_deg, dtype=np.float64)) / 2.0
    s2, c2 = np.sin(half) ** 2, np.cos(half) ** 2
    lam = np.stack([0.25 * np.ones_like(s2), 0.25 * c2, _HALF_DISC_NORMAL * s2])
    out = np.sort(lam, axis=0)[0] / lam.sum(axis=0)
    return float(out) if np.ndim(out) == 0 else out


# --- parameters ------------------------------------------------------------------------


def _why(cls: Any) -> dict[str, str]:
    return {f.name: f.metadata["why"] for f in fields(cls)}


@dataclass(frozen=True)
class SurfaceVariationParams:
    """Parameters of the PCA surface-variation detector (one ``why`` per field)."""

    k: int = field(default=16, metadata={
        "why": "the point and its 15 nearest neighbours: a ball of about 2.1 spacings on "
               "an even (hexagonal) sampling, the offset radius 2 h of the VCM baselines, "
               "within the 10-30 neighbours commonly used for PCA normals"})
    crease_angle_deg: float = field(default=30.0, metadata={
        "why": "a point is sharp when its neighbourhood bends at least as much as a ball "
               "centred on a 30 degree crease (the dihedral baseline's angle; CGAL's VCM "
               "threshold 0.16 stands for 26 degrees)"})

    @property
    def threshold(self) -> float:
        """The surface variation at which a point is sharp (:func:`crease_surface_variation`)."""
        return float(crease_surface_variation(self.crease_angle_deg))

    def __post_init__(self) -> None:
        if not (isinstance(self.k, int | np.integer) and self.k >= 4):
            raise InputError(f"k must be an integer of at least 4, got {self.k!r}")
        if not 0.0 < float(self.crease_angle_deg) < 180.0:
            raise InputError(f"crease_angle_deg must be in (0, 180), got {self.crease_angle_deg}")


@dataclass(frozen=True)
class VCMPointsParams:
    """Parameters of the point VCM detector, lengths in median spacings ``h``."""

    offset_radius: float = field(default=2.0, metadata={
        "why": "R = 2 h: CGAL's edges_example (R = 0.2 on fandisk, 1.85 mean edges), as the "
               "mesh VCM baseline, with the mean edge replaced by the median spacing"})
    convolution_radius: float = field(default=1.0, metadata={
        "why": "r = h: CGAL's example (0.92 mean edges), averages the quadrature error over "
               "a point's nearest neighbours"})
    spacing: float = field(default=0.25, metadata={
        "why": "quadrature step h/4 = R/8: about 2 % error per tensor "
               "(voroskel.baselines.covariance)"})
    threshold: float = field(default=0.16, metadata={
        "why": "CGAL's vcm_is_on_feature_edge threshold of its example: external angles of "
               "at least 26 degrees; about 0.06 on a flat, even sampling"})

    def __post_init__(self) -> None:
        for name in ("offset_radius", "convolution_radius", "spacing"):
            v = float(getattr(self, name))
            if not (v > 0 or (name == "convolution_radius" and v == 0)):
                raise InputError(f"{name} must be positive, got {v}")
        if not 0.0 <= float(self.threshold) <= 0.5:
            raise InputError(f"threshold must be in [0, 1/2], got {self.threshold}")


# --- results and records ---------------------------------------------------------------


@dataclass
class PointLabels:
    """Sharp points found by one detector on one cloud.

    Attributes
    ----------
    method : str
        Registry name of the detector.
    labels : (n,) bool array
        Sharp point, in input order (``score >= threshold``).
    score : (n,) float array
        What the threshold applies to (larger is sharper).
    threshold : float
    params : dict
        Parameters actually used, relative and absolute (JSON-able).
    timings : dict
        Seconds per stage; ``"total"`` is the whole detection.
    """

    method: str
    labels: np.ndarray
    score: np.ndarray
    threshold: float
    params: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PointDetector:
    """One detector of :data:`POINT_DETECTORS`.

    Attributes
    ----------
    name, label : str
        Registry key (``PointLabels.method``) and name in reports.
    defaults : frozen dataclass
        The default parameters, chosen a priori; :meth:`why` gives the reason of each.
    run : callable
        ``run(P, params) -> PointLabels``.
    score_name : str
        What the score is.
    sweep : tuple of float
        Thresholds of the score tried for the tuned upper bound of a comparison.
    summary : str
        The default parameters in words.
    """

    name: str
    label: str
    defaults: Any
    run: Callable[[np.ndarray, Any], PointLabels]
    score_name: str
    sweep: tuple[float, ...]
    summary: str

    def detect(self, P: np.ndarray, params: Any = None) -> PointLabels:
        """Labels and scores of the points ``P`` (``params`` defaults to :attr:`defaults`)."""
        t0 = time.perf_counter()
        out = self.run(P, self.defaults if params is None else params)
        out.timings["total"] = time.perf_counter() - t0
        return out

    def why(self) -> dict[str, str]:
        """Each default parameter's reason."""
        return _why(type(self.defaults))

    def default_params(self) -> dict[str, Any]:
        """The default parameters as a dict."""
        return asdict(self.defaults)


# --- helpers ---------------------------------------------------------------------------


def median_spacing(P: np.ndarray, tree: cKDTree | None = None) -> float:
    """Median distance of each point to its nearest other point (coincident copies ignored).

    Raises
    ------
    DegenerateInputError
        When all points coincide.
    """
    tree = cKDTree(P) if tree is None else tree
    # enough neighbours to pass a few coincident copies; a point with more copies than
    # that drops out of the median, which ignores it anyway
    d, _ = tree.query(P, k=min(len(P), 9))
    d = np.where(d > 0, d, np.inf).min(axis=1)
    d = d[np.isfinite(d)]
    if len(d) == 0:
        raise DegenerateInputError("all points coincide")
    return float(np.median(d))


# --- detectors -------------------------------------------------------------------------


def surface_variation(P: np.ndarray, k: int = 16) -> np.ndarray:
    """``λ0 / (λ0 + λ1 + λ2)`` of the covariance of each point's ``k`` nearest points.

    Parameters
    ----------
    P : (n, 3) float array
    k : int
        Neighbourhood size, the point itself included (``n >= k``).

    Returns
    -------
    (n,) float array
        In ``[0, 1/3]``; 0 where the neighbourhood is a single point.
    """
    P = np.asarray(P, dtype=np.float64)
    _, idx = cKDTree(P).query(P, k=k)
    X = P[idx]
    X = X - X.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", X, X) / k
    lam = np.maximum(np.linalg.eigvalsh(cov), 0.0)
    tr = lam.sum(axis=1)
    return np.divide(lam[:, 0], tr, out=np.zeros(len(tr)), where=tr > 0)


def _run_surface_variation(P: np.ndarray, p: SurfaceVariationParams) -> PointLabels:
    P = check_cloud(P, max(5, p.k))
    t0 = time.perf_counter()
    score = surface_variation(P, p.k)
    t = p.threshold
    return PointLabels("surface_variation", score >= t, score, t,
                       params={**asdict(p), "threshold": t},
                       timings={"pca": time.perf_counter() - t0})


def _run_vcm_points(P: np.ndarray, p: VCMPointsParams) -> PointLabels:
    P = check_cloud(P, 5)
    timings: dict[str, float] = {}
    h = median_spacing(P, cKDTree(P))
    R, r = p.offset_radius * h, p.convolution_radius * h
    cov, empty = vcov.timed_vcm(P, R, r, p.spacing * h, timings)
    t2 = time.perf_counter()
    score = vcov.feature_measure(cov)
    timings["eigen"] = time.perf_counter() - t2
    t = float(p.threshold)
    return PointLabels("vcm_points", score >= t, score, t,
                       params={**asdict(p), "h": h, "offset_radius_abs": R,
                               "convolution_radius_abs": r, "empty_cells": int(empty.sum())},
                       timings=timings)


_SV = SurfaceVariationParams()
_VCM = VCMPointsParams()

#: Every point-cloud baseline by name, in report order.
POINT_DETECTORS: dict[str, PointDetector] = {d.name: d for d in (
    PointDetector(
        name="surface_variation", label="PCA surface variation", defaults=_SV,
        run=_run_surface_variation, score_name="lambda0_over_trace",
        # the crease values of 10-90 degrees, then up towards the 1/3 of isotropic noise
        sweep=(*(round(float(x), 5) for x in crease_surface_variation(
            np.array([10.0, 15, 20, 25, 30, 40, 50, 60, 75, 90]))),
            0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.22, 0.25, 0.28),
        summary=f"λ0/Σλ of the {_SV.k} nearest points ≥ {_SV.threshold:.4f} (a ball centred "
        f"on a {_SV.crease_angle_deg:g}° crease)"),
    PointDetector(
        name="vcm_points", label="Voronoi covariance (VCM) on points", defaults=_VCM,
        run=_run_vcm_points, score_name="vcm_ratio",
        sweep=(0.06, 0.08, 0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.22, 0.25, 0.28, 0.32, 0.36, 0.4),
        summary=f"VCM of the points (ours, after CGAL's compute_vcm), R = "
        f"{_VCM.offset_radius:g} h, r = {_VCM.convolution_radius:g} h (h the median spacing); "
        f"λ1/Σλ ≥ {_VCM.threshold:g}"),
)}

__all__ = [
    "POINT_DETECTORS",
    "PointDetector",
    "PointLabels",
    "SurfaceVariationParams",
    "VCMPointsParams",
    "crease_surface_variation",
    "median_spacing",
    "surface_variation",
]
