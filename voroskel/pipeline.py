"""The whole method, stage after stage: mesh -> poles -> skeletal meshes -> features.

:func:`extract` runs every stage in the paper's order; each stage is also a public
function of its own module, and :func:`prepare_surface`, :func:`compute_poles`,
:func:`process_skeleton` and :func:`extract_features` here run the groups of
stages that share data, for users who want to stop or change something midway.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import openmesh as om

from voroskel import features, orientation, sharpness, skeleton, smoothing, voronoi
from voroskel import properties as prop
from voroskel.io import MeshReport, as_arrays, mesh_from_arrays, repair_mesh
from voroskel.params import Params
from voroskel.poles import Poles, classify_poles, voronoi_poles
from voroskel.subdivision import loop_subdivide_arrays, rounds_for_counts

#: ``progress(stage, seconds, message)``: called with ``seconds=None`` when a stage
#: starts and with its duration when it ends.
ProgressCallback = Callable[[str, "float | None", str], None]

STAGES = (
    "load", "subdivide", "delaunay", "circumcenters", "orient", "poles", "skeleton",
    "smoothing", "sharpness", "hysteresis", "distance filter", "features",
)


@dataclass
class Topology:
    """Index arrays of a surface ``TriMesh``, extracted once and shared by the stages.

    Attributes
    ----------
    V : (n, 3) float array
    F : (f, 3) int64 array
    ev : (m, 2) int64 array
        Edge vertices (OpenMesh edge order).
    ef : (m, 2) int array
        Edge faces, -1 on the boundary.
    face_normals : (f, 3) float array
        Area-weighted face normals.
    """

    V: np.ndarray
    F: np.ndarray
    ev: np.ndarray
    ef: np.ndarray
    face_normals: np.ndarray

    @classmethod
    def of(cls, mesh: om.TriMesh) -> Topology:
        """Extract the arrays of ``mesh``."""
        V = np.array(mesh.points(), dtype=np.float64)
        F = mesh.fv_indices().astype(np.int64)
        return cls(V=V, F=F, ev=mesh.ev_indices().astype(np.int64), ef=mesh.ef_indices(),
                   face_normals=orientation.face_normals(V, F))


class _Timer:
    """Times stages into a dict and reports them to an optional progress callback."""

    def __init__(self, progress: ProgressCallback | None) -> None:
        self.progress = progress
        self.timings: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str, message: str = ""):
        if self.progress:
            self.progress(name, None, message)
        t0 = time.perf_counter()
        yield
        dt = time.perf_counter() - t0
        self.timings[name] = self.timings.get(name, 0.0) + dt
        if self.progress:
            self.progress(name, dt, message)


@dataclass
class SkeletonResult:
    """One skeletal mesh (inner or outer) and what was measured on it.

    Attributes
    ----------
    side : {'inner', 'outer'}
    points : (n, 3) float array
        Skeletal vertex positions after smoothing (NaN where the pole is undefined).
    faces : (f, 3) int array
        The surface's triangles.
    thresholds : dict
        ``T_strong``, ``T_weak``, ``T_dist`` and the percentiles they come from.
    counts : dict
        Valid vertices and triangles, interior edges with a cos phi, and the strong,
        weak, hysteresis and kept edges.
    arrays : dict
        Every per-element result by property name (see :mod:`voroskel.properties`).
    """

    side: str
    points: np.ndarray
    faces: np.ndarray
    thresholds: dict[str, float]
    counts: dict[str, int]
    arrays: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    _mesh: om.TriMesh | None = field(default=None, repr=False)

    @property
    def mesh(self) -> om.TriMesh:
        """The skeletal mesh as an OpenMesh ``TriMesh`` carrying every property.

        Same vertex, edge and face indices as the surface. Built on first access
        (with the properties of :attr:`arrays`), since the pipeline itself works on
        the arrays and most runs never need the half-edge structure.
        """
        if self._mesh is None:
            self._mesh = skeleton.skeletal_mesh_from_arrays(self.points, self.faces, self.arrays)
        return self._mesh

    def array(self, name: str) -> np.ndarray:
        """A per-element result by property name (read-only; see :mod:`voroskel.properties`)."""
        return self.arrays[name]


@dataclass
class Result:
    """Everything :func:`extract` computed.

    Attributes
    ----------
    surface : openmesh.TriMesh
        The (repaired, subdivided, outward-oriented) surface with pole and feature
        properties (``mesh`` is the same mesh before they are attached):
        ``v:normal``, ``v:pole_inner``, ``v:pole_outer``,
        ``v:pole_inner_valid``, ``v:pole_outer_valid``, ``v:radius_inner``,
        ``v:radius_outer``, ``v:on_hull``, ``e:ridge``, ``e:ravine``.
    inner, outer : SkeletonResult
    ridges, ravines : list of int arrays
        Polylines of surface vertex indices.
    params : Params
    report : MeshReport
        What the input check found and repaired.
    stats : dict
        Vertex counts, subdivision rounds, Delaunay statistics.
    timings : dict
        Seconds per stage.
    """

    mesh: om.TriMesh
    inner: SkeletonResult
    outer: SkeletonResult
    ridges: list[np.ndarray]
    ravines: list[np.ndarray]
    params: Params
    report: MeshReport
    stats: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    _attached: bool = field(default=False, repr=False)

    @property
    def surface(self) -> om.TriMesh:
        """The surface ``TriMesh``, with every ``v:`` and ``e:`` property attached.

        The properties are copied onto the mesh on first access (OpenMesh stores them
        element by element, which costs more than the rest of a small run).
        """
        if not self._attached:
            for name, val in self.arrays.items():
                prop.set_array(self.mesh, name, val)
            self._attached = True
        return self.mesh

    def array(self, name: str) -> np.ndarray:
        """A per-element result on the surface by property name (read-only)."""
        return self.arrays[name]

    @property
    def warnings(self) -> list[str]:
        """Every repair and oddity met on the way."""
        return list(self.report.warnings)

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary: counts, every threshold used, timings per stage."""
        from voroskel import __version__

        def finite(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        side = lambda s: {  # noqa: E731
            "thresholds": {k: finite(v) for k, v in s.thresholds.items()},
            "counts": s.counts,
        }
        return {
            "voroskel_version": __version__,
            "input": self.stats.get("input"),
            "mesh": {**self.report.to_dict(), **{k: v for k, v in self.stats.items()
                                                 if k != "input"}},
            "params": self.params.to_dict(),
            "inner": side(self.inner),
            "outer": side(self.outer),
            "features": {
                "ridge_edges": int(self.array(prop.E_RIDGE).sum()),
                "ravine_edges": int(self.array(prop.E_RAVINE).sum()),
                "ridge_polylines": len(self.ridges),
                "ravine_polylines": len(self.ravines),
            },
            "warnings": self.warnings,
            "timings_s": {k: round(v, 4) for k, v in self.timings.items()},
        }


def prepare_surface(
    mesh_or_path: Any, params: Params, timer: _Timer | None = None
) -> tuple[om.TriMesh, MeshReport, dict[str, Any]]:
    """Read or take the mesh, repair it and Loop-subdivide it to the target density.

    Returns
    -------
    surface : openmesh.TriMesh
    report : MeshReport
    stats : dict
        ``input``, ``input_vertices``, ``subdivision_rounds``, ``vertices``, ...
    """
    timer = timer or _Timer(None)
    with timer.stage("load"):
        V, F = as_arrays(mesh_or_path)
        V, F, report = repair_mesh(V, F)
    stats: dict[str, Any] = {
        "input": str(mesh_or_path) if isinstance(mesh_or_path, (str, os.PathLike))
        else type(mesh_or_path).__name__,
        "repaired_vertices": len(V),
        "repaired_faces": len(F),
    }
    # after repair every edge has one or two triangles: E = (3F + boundary) / 2
    n_edges = (3 * len(F) + report.boundary_edges) // 2
    rounds = (params.subdivide if params.subdivide is not None
              else rounds_for_counts(len(V), n_edges, len(F), params.min_vertices))
    with timer.stage("subdivide", f"{rounds} Loop rounds"):
        surface = mesh_from_arrays(*loop_subdivide_arrays(V, F, rounds))
    stats.update(subdivision_rounds=rounds, vertices=surface.n_vertices(),
                 faces=surface.n_faces(), edges=surface.n_edges())
    return surface, report, stats


def compute_poles(
    surface: om.TriMesh, params: Params, report: MeshReport | None = None,
    timer: _Timer | None = None,
) -> tuple[om.TriMesh, Poles, dict[str, Any]]:
    """Delaunay, circumcenters, outward orientation and the inner/outer poles.

    The surface may be rebuilt with some components flipped (outward orientation).
    The poles are returned as arrays (:func:`pole_arrays` names them as properties).

    Returns
    -------
    surface : openmesh.TriMesh
    poles : Poles
    stats : dict
        Tetrahedra, degenerate tetrahedra, hull vertices, points left out.
    """
    timer = timer or _Timer(None)
    report = report or MeshReport()
    V = np.array(surface.points(), dtype=np.float64)
    with timer.stage("delaunay", f"{len(V):,} points, backend {params.backend}"):
        tet = voronoi.delaunay(V, params.backend)
    with timer.stage("circumcenters", f"{len(tet.tets):,} tetrahedra"):
        centers, radii, ok = voronoi.circumcenters(V, tet.tets, params.degenerate_tolerance)
    with timer.stage("orient"):
        hull_n, on_hull = voronoi.hull_vertex_normals(V, tet.hull_facets)
        F = surface.fv_indices().astype(np.int64)
        F2, flipped, undecided = orientation.orient_outward(V, F, hull_n, on_hull,
                                                            surface.ef_indices())
        if flipped:
            report.flipped_components += flipped
            report.warnings.append(f"flipped {flipped} inward-facing components outward")
            surface = mesh_from_arrays(V, F2)
        if undecided:
            report.warnings.append(
                f"{undecided} open components touch no convex-hull vertex: their "
                "outward side cannot be decided and was kept as given"
            )
        normals = orientation.vertex_normals(V, F2)
    with timer.stage("poles"):
        plus, plus_dir, minus, usable, check = voronoi_poles(
            V, tet.tets, centers, radii, ok, hull_n, on_hull,
            None if tet.exact else tet.neighbors)
        poles, n_fallback = classify_poles(V, normals, plus, plus_dir, minus, on_hull,
                                           tet.tets, centers, radii, usable)
        diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    n_tets, n_missing = len(tet.tets), len(tet.missing)
    del tet, centers, radii, usable  # the per-tetrahedron arrays are done with
    if n_missing:
        report.warnings.append(f"{n_missing} points are not in the tetrahedralization")
    poles.normals = normals
    stats = {
        "tetrahedra": n_tets,
        "degenerate_tetrahedra": int((~ok).sum()),
        "non_delaunay_tetrahedra": check["non_delaunay_tetrahedra"],
        "tangent_plane_fallback_vertices": n_fallback,
        "hull_vertices": int(on_hull.sum()),
        "points_not_tetrahedralized": n_missing,
        "inner_poles": int(poles.inner_valid.sum()),
        "outer_poles": int(poles.outer_valid.sum()),
        "bbox_diagonal": diag,
    }
    return surface, poles, stats


def pole_arrays(poles: Poles) -> dict[str, np.ndarray]:
    """The surface's ``v:`` properties from the poles, by property name."""
    return {prop.V_NORMAL: poles.normals, prop.V_POLE_INNER: poles.inner,
            prop.V_POLE_OUTER: poles.outer, prop.V_POLE_INNER_VALID: poles.inner_valid,
            prop.V_POLE_OUTER_VALID: poles.outer_valid,
            prop.V_RADIUS_INNER: poles.radius_inner, prop.V_RADIUS_OUTER: poles.radius_outer,
            prop.V_ON_HULL: poles.on_hull}


def process_skeleton(
    surface: om.TriMesh, poles: Poles, side: str, params: Params,
    timer: _Timer | None = None, topology: Topology | None = None,
) -> SkeletonResult:
    """Skeletal mesh of one side, smoothed, with its sharp and kept edges.

    Parameters
    ----------
    surface : openmesh.TriMesh
    poles : Poles
    side : {'inner', 'outer'}
    params : Params
    timer : optional
        Collects the stage timings.
    topology : Topology, optional
        The surface's index arrays, if already extracted.

    Returns
    -------
    SkeletonResult
    """
    timer = timer or _Timer(None)
    top = topology or Topology.of(surface)
    pos = poles.inner if side == "inner" else poles.outer
    valid = poles.inner_valid if side == "inner" else poles.outer_valid
    V, F, ev = top.V, top.F, top.ev
    with timer.stage("skeleton", side):
        valid_f = valid[F].all(axis=1)
    with timer.stage("smoothing", f"{side}, {params.smooth_iterations} iterations"):
        X = smoothing.laplacian_smooth(pos, F, valid_f, params.smooth_iterations,
                                       params.smooth_step, params.smooth_weights,
                                       ev, top.ef)
    p_strong, p_weak = params.resolved_percentiles()
    with timer.stage("sharpness", side):
        normals = sharpness.skeletal_normals(X, V, F, valid_f, side, top.face_normals)
        cos = sharpness.cos_phi(normals, top.ef)
        t_strong, t_weak = sharpness.percentile_thresholds(cos, p_strong, p_weak)
        finite = np.isfinite(cos)
        strong = np.zeros(len(cos), dtype=bool)
        weak = np.zeros(len(cos), dtype=bool)
        np.less(cos, t_strong, out=strong, where=finite)
        np.less(cos, t_weak, out=weak, where=finite)
    with timer.stage("hysteresis", side):
        hyst = sharpness.hysteresis(ev, strong, weak, len(V))
    with timer.stage("distance filter", side):
        dist = features.skeleton_distances(X, V)
        pct = params.inner_distance_percentile if side == "inner" \
            else params.outer_distance_percentile
        t_dist = features.distance_threshold(dist, F, valid_f, pct)
        kept = features.distance_filter(ev, hyst, dist, t_dist) if params.distance_filter \
            else hyst.copy()
    arrays = {prop.V_VALID: valid, prop.V_DISTANCE: dist, prop.F_NORMAL: normals,
              prop.F_VALID: valid_f & np.isfinite(normals).all(axis=1),
              prop.E_COS_PHI: cos, prop.E_STRONG: strong, prop.E_WEAK: weak,
              prop.E_HYSTERESIS: hyst, prop.E_KEPT: kept}
    thresholds = {
        "strong_percentile": p_strong, "T_strong": t_strong,
        "weak_percentile": p_weak, "T_weak": t_weak,
        "distance_percentile": pct, "T_dist": t_dist,
    }
    counts = {
        "valid_vertices": int(valid.sum()),
        "valid_faces": int(valid_f.sum()),
        "edges_with_cos_phi": int(finite.sum()),
        "strong_edges": int(strong.sum()),
        "weak_edges": int(weak.sum()),
        "hysteresis_edges": int(hyst.sum()),
        "kept_edges": int(kept.sum()),
    }
    return SkeletonResult(side=side, points=X, faces=F, thresholds=thresholds, counts=counts,
                          arrays=arrays)


def extract_features(
    surface: om.TriMesh, inner: SkeletonResult, outer: SkeletonResult
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Ridges (under kept inner edges) and ravines (under kept outer edges).

    Returns
    -------
    ridge, ravine : (m,) bool arrays
        Per surface edge.
    ridges, ravines : lists of int arrays
        Their polylines.
    """
    ev = surface.ev_indices()
    ridge = inner.array(prop.E_KEPT)
    ravine = outer.array(prop.E_KEPT)
    n = surface.n_vertices()
    return ridge, ravine, features.polylines(ev, ridge, n), features.polylines(ev, ravine, n)


def extract(
    mesh_or_path: Any,
    params: Params | None = None,
    progress: ProgressCallback | None = None,
) -> Result:
    """Run the paper's whole method on a triangle mesh.

    Parameters
    ----------
    mesh_or_path : path, openmesh.TriMesh or (V, F) tuple
        The surface. A path is read with :func:`voroskel.io.read_mesh_arrays`.
    params : Params, optional
        Defaults from the paper (:class:`voroskel.params.Params`).
    progress : callable, optional
        ``progress(stage, seconds, message)``, see :data:`ProgressCallback`.

    Returns
    -------
    Result

    Raises
    ------
    voroskel.errors.InputError
        If the mesh cannot be read or processed (a one-line reason).

    Examples
    --------
    >>> import voroskel
    >>> from voroskel.shapes import torus
    >>> r = voroskel.extract(torus(), voroskel.Params(subdivide=0))
    >>> r.surface.n_vertices()
    10240
    """
    params = params or Params()
    timer = _Timer(progress)
    surface, report, stats = prepare_surface(mesh_or_path, params, timer)
    surface, poles, pstats = compute_poles(surface, params, report, timer)
    stats.update(pstats)
    top = Topology.of(surface)
    # The two skeletons are independent and numpy/scipy release the GIL in their array
    # work, so the outer one runs in a second thread. Its stage times are added to the
    # inner one's: per-stage numbers are then summed over both, the total is wall time.
    outer_timer = _Timer(None)
    with ThreadPoolExecutor(1) as pool:
        fut = pool.submit(process_skeleton, surface, poles, "outer", params, outer_timer, top)
        inner = process_skeleton(surface, poles, "inner", params, timer, top)
        outer = fut.result()
    for name, dt in outer_timer.timings.items():
        timer.timings[name] = timer.timings.get(name, 0.0) + dt
    with timer.stage("features"):
        ridge, ravine, ridges, ravines = extract_features(surface, inner, outer)
    arrays = {**pole_arrays(poles), prop.E_RIDGE: ridge, prop.E_RAVINE: ravine}
    return Result(mesh=surface, inner=inner, outer=outer, ridges=ridges, ravines=ravines,
                  params=params, report=report, stats=stats, timings=timer.timings,
                  arrays=arrays)
