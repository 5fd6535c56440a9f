"""The whole method, stage after stage: mesh -> poles -> skeletal meshes -> features.

:func:`extract` runs every stage in the paper's order; each stage is also a public
function of its own module, and :func:`prepare_surface`, :func:`compute_poles`,
:func:`process_skeleton` and :func:`extract_features` here run the groups of
stages that share data, for users who want to stop or change something midway.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import itertools
import os
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np

from voroskel import _native
from voroskel._native import delaunay_worker
from voroskel.backends import BASE_BYTES, get_backend, resolve_backend
from voroskel.errors import InputError, counted
from voroskel.lines.polyline import from_chain, vertex_corners
from voroskel.lines.subedge import FeatureLines, feature_lines
from voroskel.mesh import adjacency, orientation
from voroskel.mesh import properties as prop
from voroskel.mesh.adapters import as_arrays
from voroskel.mesh.adjacency import Topology
from voroskel.mesh.repair import MeshReport, repair_mesh
from voroskel.mesh.subdivision import (
    loop_levels,
    loop_subdivide_arrays,
    rounds_for_counts,
    subdivided_counts,
)
from voroskel.params import Params
from voroskel.result import Result, SkeletonResult, read_only
from voroskel.skeleton import features, sharpness, smoothing, voronoi
from voroskel.skeleton.poles import Poles, classify_poles, voronoi_poles
from voroskel.skeleton.skeletal import valid_faces

if TYPE_CHECKING:  # a TriMesh is only an optional input: OpenMesh loads when one is given
    import openmesh as om

#: ``progress(stage, seconds, message)``: called with ``seconds=None`` when a stage
#: starts and with its duration when it ends.
ProgressCallback = Callable[[str, "float | None", str], None]



class Stage(str, enum.Enum):
    """The timed stages, in the order :func:`extract` runs them (their ``value`` is the
    name used in timings, progress messages and ``summary.json``)."""

    LOAD = "load"
    SUBDIVIDE = "subdivide"
    DELAUNAY = "delaunay"
    CIRCUMCENTERS = "circumcenters"
    ORIENT = "orient"
    POLES = "poles"
    SKELETON = "skeleton"
    SMOOTHING = "smoothing"
    SHARPNESS = "sharpness"  # normals, cos phi, thresholds and hysteresis
    DISTANCE_FILTER = "distance filter"
    NOISE = "noise"  # the robust method only, from here to MERGE
    CREASES = "creases"
    CRESTS = "crests"
    MERGE = "merge"  # creases over crests, one curve set
    FEATURES = "features"


#: Stage names in run order, from :class:`Stage` (the code can time no other name).
STAGES = tuple(s.value for s in Stage)
#: The stages only the robust method runs.
ROBUST_STAGES = (Stage.NOISE.value, Stage.CREASES.value, Stage.CRESTS.value,
                 Stage.MERGE.value)


class _Timer:
    """Times stages into a dict and reports them to an optional progress callback."""

    def __init__(self, progress: ProgressCallback | None) -> None:
        self.progress = progress
        self.timings: dict[str, float] = {}

    @contextmanager
    def stage(self, stage: Stage, message: str = "") -> Iterator[None]:
        name = stage.value
        if self.progress:
            self.progress(name, None, message)
        t0 = time.perf_counter()
        yield
        dt = time.perf_counter() - t0
        self.timings[name] = self.timings.get(name, 0.0) + dt
        if self.progress:
            self.progress(name, dt, message)


def prepare_surface(
    mesh_or_path: Any, params: Params, timer: _Timer | None = None
) -> tuple[Topology, MeshReport, dict[str, Any]]:
    """Read or take the mesh, repair it and Loop-subdivide it to the target density.

    Returns
    -------
    surface : Topology
    report : MeshReport
    stats : dict
        ``input``, ``input_vertices``, ``subdivision_rounds``, ``vertices``, ...
    """
    timer = timer or _Timer(None)
    with timer.stage(Stage.LOAD):
        V, F = as_arrays(mesh_or_path)
        V, F, report, edges = repair_mesh(V, F, return_topology=True,
                                          merge_tolerance=params.merge_tolerance)
    stats: dict[str, Any] = {
        "input": str(mesh_or_path) if isinstance(mesh_or_path, (str, os.PathLike))
        else type(mesh_or_path).__name__,
        "repaired_vertices": len(V),
        "repaired_faces": len(F),
        "input_edges": len(edges.edges),
        "sharp_input_edges": sharp_edge_count(V, F, edges.edge_faces,
                                              params.sharp_dihedral_deg),
    }
    rounds = (params.subdivide if params.subdivide is not None
              else rounds_for_counts(len(V), len(edges.edges), len(F), params.min_vertices))
    if rounds:  # refuse, before any work, a subdivision the machine cannot hold
        check_memory(subdivided_counts(len(V), len(edges.edges), len(F), rounds), rounds,
                     params)
    with timer.stage(Stage.SUBDIVIDE, counted(rounds, "Loop round")):
        if not rounds:
            surface = Topology.from_arrays(V, F, edges)
        elif params.method == "robust":
            # the robust detectors run on the input and their edges are carried through
            # every level (carry_features): keep each level's edges
            levels = [Topology.from_arrays(V, F, edges)]
            for Vk, Fk in loop_levels(V, F, rounds):
                levels.append(Topology.from_arrays(Vk, Fk, manifold=True))
            surface = dataclasses.replace(levels[-1], coarser=tuple(levels[:-1]))
        else:
            surface = Topology.from_arrays(*loop_subdivide_arrays(V, F, rounds),
                                           manifold=True)
        V, F = surface.V, surface.F
    stats.update(subdivision_rounds=rounds, vertices=len(V), faces=len(F),
                 edges=len(surface.ev))
    return surface, report, stats


def sharp_edge_count(V: np.ndarray, F: np.ndarray, edge_faces: np.ndarray,
                     angle_deg: float = Params.sharp_dihedral_deg) -> int:
    """Interior edges whose two triangles meet at more than ``angle_deg`` degrees."""
    inner = edge_faces[(edge_faces >= 0).all(axis=1)]
    if not len(inner):
        return 0
    n = orientation.face_normals(V, F)
    n /= np.maximum(orientation.row_norms(n), 1e-300)[:, None]
    cos = np.einsum("ij,ij->i", n[inner[:, 0]], n[inner[:, 1]])
    return int((cos < np.cos(np.radians(angle_deg))).sum())


def few_lines_warning(n_vertices: int, line_edges: int, sharp_input_edges: int,
                      input_edges: int, params: Params) -> str | None:
    """One line when a result has almost no lines for its size, else None.

    Parameters
    ----------
    n_vertices : int
        Of the surface the lines lie on.
    line_edges : int
        Ridge and ravine edges together.
    sharp_input_edges, input_edges : int
        Sharp edges of the input (:func:`sharp_edge_count`) and all its edges: with the
        paper's recipe on a CAD-like input the advice names the robust default.
    params : Params
        ``method``, ``few_lines_per_sqrt_vertex``, ``cad_sharp_share``,
        ``sharp_dihedral_deg``.
    """
    method = params.method
    if n_vertices == 0 or line_edges >= params.few_lines_per_sqrt_vertex * np.sqrt(n_vertices):
        return None
    line = (f"almost no lines for a mesh of this size: {counted(line_edges, 'feature edge')} "
            f"on {counted(n_vertices, 'vertex', 'vertices')}")
    if method == "paper" and sharp_input_edges >= params.cad_sharp_share * max(input_edges, 1):
        return (f"{line}; the input has {counted(sharp_input_edges, 'sharp edge')} (over "
                f"{params.sharp_dihedral_deg:g} degrees): the paper's recipe misses the creases of "
                "CAD-like parts, the robust default (--method robust) finds them")
    if method == "paper":
        return f"{line}; the robust default (--method robust) may find more"
    return (f"{line}: the surface may have no ridges or ravines at the detectors' scale; "
            "--sensitivity 2 draws weaker ones")


def memory_available() -> int | None:
    """Bytes this process can still get: the system's available memory (``MemAvailable``,
    which counts reclaimable caches), or what the control group's limit leaves, whichever
    is less; None where neither can be read (not Linux)."""
    found = []
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:  # cgroup v2: a container's own limit
        with open("/sys/fs/cgroup/memory.max") as f:
            limit = f.read().strip()
        with open("/sys/fs/cgroup/memory.current") as f:
            used = int(f.read().strip())
        if limit != "max":
            found.append(max(int(limit) - used, 0))
    except (OSError, ValueError):
        pass
    return min(found) if found else None


def memory_estimate(n_vertices: int, params: Params) -> int:
    """Peak bytes a run on a surface of ``n_vertices`` will need, from the backend's
    measured bytes per vertex (:attr:`voroskel.backends.Backend.bytes_per_vertex`)."""
    backend = get_backend(params.backend)
    per_vertex = backend.bytes_per_vertex.get(params.method, 0)
    return BASE_BYTES + per_vertex * n_vertices


def check_memory(n_vertices: int, rounds: int, params: Params,
                 available: int | None = None) -> None:
    """Refuse a subdivision whose run cannot fit in memory.

    Parameters
    ----------
    n_vertices : int
        Vertices after the ``rounds`` Loop rounds.
    rounds : int
    params : Params
    available : int, optional
        Bytes available (default: :func:`memory_available`; nothing is checked where
        that is unknown).

    Raises
    ------
    InputError
        If the estimate (:func:`memory_estimate`) exceeds what is available: one line
        with both and how to ask for less.
    """
    available = memory_available() if available is None else available
    need = memory_estimate(n_vertices, params)
    if available is None or need <= available:
        return
    asked = (f"--subdivide {params.subdivide}" if params.subdivide is not None
             else f"--min-vertices {params.min_vertices:,}")
    raise InputError(
        f"{counted(rounds, 'Loop round')} ({asked}) would make {n_vertices:,} vertices, "
        f"needing about {_gib(need)} of memory ({resolve_backend(params.backend)}, "
        f"{params.method} method) where {_gib(available)} is available: ask for fewer "
        "rounds (--subdivide) or vertices (--min-vertices)")


def _gib(n: int) -> str:
    return f"{n / 2**30:,.1f} GB"


def compute_poles(
    surface: Topology, params: Params, report: MeshReport | None = None,
    timer: _Timer | None = None, tet: voronoi.Tetrahedralization | None = None,
) -> tuple[Topology, Poles, dict[str, Any]]:
    """Delaunay, circumcenters, outward orientation and the inner/outer poles.

    The surface is rebuilt with some components flipped (outward orientation) when
    needed; otherwise the same ``surface`` object is returned. The poles are returned
    as arrays (:func:`pole_arrays` names them as properties).

    Parameters
    ----------
    surface : Topology
    params : Params
    report : MeshReport, optional
        Collects the warnings.
    timer : optional
        Collects the stage timings.
    tet : Tetrahedralization, optional
        The Delaunay tetrahedralization of ``surface.V`` by ``params.backend``, if
        already made (:func:`voroskel.skeleton.voronoi.delaunay_in_child`).

    Returns
    -------
    surface : Topology
    poles : Poles
    stats : dict
        Tetrahedra, degenerate tetrahedra, hull vertices, points left out.
    """
    timer = timer or _Timer(None)
    report = report or MeshReport()
    V = surface.V
    backend = resolve_backend(params.backend)
    if tet is None:
        with timer.stage(Stage.DELAUNAY, _delaunay_message(len(V), backend)):
            tet = voronoi.delaunay(V, backend)
    with timer.stage(Stage.CIRCUMCENTERS, f"{len(tet.tets):,} tetrahedra"):
        centers, radii, ok = voronoi.circumcenters(V, tet.tets, params.degenerate_tolerance)
    with timer.stage(Stage.ORIENT):
        hull_n, on_hull = voronoi.hull_vertex_normals(V, tet.hull_facets)
        F2, flipped, undecided = orientation.orient_outward(
            V, surface.F, hull_n, on_hull, surface.ef, surface.components,
            surface.face_normals)
        if flipped:
            report.flipped_components += flipped
            report.warnings.append(f"flipped {flipped} inward-facing components outward")
            surface = dataclasses.replace(Topology.from_arrays(V, F2), coarser=surface.coarser)
        if undecided:
            report.warnings.append(
                f"{undecided} open components touch no convex-hull vertex: their "
                "outward side cannot be decided and was kept as given"
            )
        normals = orientation.vertex_normals(V, surface.F, surface.face_normals)
    with timer.stage(Stage.POLES):
        plus, plus_dir, minus, usable, check = voronoi_poles(
            V, tet.tets, centers, radii, ok, hull_n, on_hull,
            None if tet.exact else tet.neighbors, params.empty_ball_rounds,
            params.empty_ball_tolerance)
        poles, n_fallback = classify_poles(V, normals, plus, plus_dir, minus, on_hull,
                                           tet.tets, centers, radii, usable)
        diag = orientation.bbox_diagonal(V)
    n_tets, n_missing = len(tet.tets), len(tet.missing)
    del tet, centers, radii, usable  # the per-tetrahedron arrays are done with
    if n_missing:
        report.warnings.append(f"{counted(n_missing, 'point')} not in the tetrahedralization")
    poles.normals = normals
    stats = {
        "delaunay_backend": backend,
        "compiled_kernels": _native.enabled() and all(
            _native.built(m) for m in ("_mesh", "_poles", "_crests")),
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


def _delaunay_message(n: int, backend: str) -> str:
    return f"{n:,} points, backend {backend}"


def pole_arrays(poles: Poles) -> dict[str, np.ndarray]:
    """The surface's ``v:`` properties from the poles, by property name."""
    return {prop.V_NORMAL: poles.normals, prop.V_POLE_INNER: poles.inner,
            prop.V_POLE_OUTER: poles.outer, prop.V_POLE_INNER_VALID: poles.inner_valid,
            prop.V_POLE_OUTER_VALID: poles.outer_valid,
            prop.V_RADIUS_INNER: poles.radius_inner, prop.V_RADIUS_OUTER: poles.radius_outer,
            prop.V_ON_HULL: poles.on_hull}


def process_skeleton(
    surface: Topology | om.TriMesh, poles: Poles, side: str, params: Params,
    timer: _Timer | None = None,
) -> SkeletonResult:
    """Skeletal mesh of one side, smoothed, with its sharp and kept edges.

    Parameters
    ----------
    surface : Topology or openmesh.TriMesh
        The surface (its arrays are extracted from a ``TriMesh``).
    poles : Poles
    side : {'inner', 'outer'}
    params : Params
    timer : optional
        Collects the stage timings.

    Returns
    -------
    SkeletonResult

    Raises
    ------
    InputError
        If ``side`` is neither ``'inner'`` nor ``'outer'``.
    """
    pos, valid = poles.side(side)
    timer = timer or _Timer(None)
    top = surface if isinstance(surface, Topology) else Topology.of(surface)
    V, F, ev = top.V, top.F, top.ev
    with timer.stage(Stage.SKELETON, side):
        valid_f = valid_faces(valid, F)
    with timer.stage(Stage.SMOOTHING, f"{side}, {counted(params.smooth_iterations, 'iteration')}"):
        X = smoothing.laplacian_smooth(pos, F, valid_f, params.smooth_iterations,
                                       params.smooth_step, params.smooth_weights,
                                       ev, top.ef)
    p_strong, p_weak = params.resolved_percentiles()
    with timer.stage(Stage.SHARPNESS, side):
        normals = sharpness.skeletal_normals(X, V, F, valid_f, side, top.face_normals)
        cos = sharpness.cos_phi(normals, top.ef)
        sharp = sharpness.sharp_edges(cos, ev, len(V), p_strong, p_weak)
    with timer.stage(Stage.DISTANCE_FILTER, side):
        dist = features.skeleton_distances(X, V)
        pct = params.distance_percentile(side)
        t_dist = features.distance_threshold(dist, F, valid_f, pct)
        kept = features.distance_filter(ev, sharp.hysteresis, dist, t_dist) \
            if params.distance_filter else sharp.hysteresis.copy()
    arrays = {prop.V_VALID: valid.copy(), prop.V_DISTANCE: dist, prop.F_NORMAL: normals,
              prop.F_VALID: valid_f, prop.E_COS_PHI: cos, prop.E_STRONG: sharp.strong,
              prop.E_WEAK: sharp.weak, prop.E_HYSTERESIS: sharp.hysteresis,
              prop.E_KEPT: kept}
    thresholds = {
        "strong_percentile": p_strong, "T_strong": sharp.t_strong,
        "weak_percentile": p_weak, "T_weak": sharp.t_weak,
        "distance_percentile": pct, "T_dist": t_dist,
    }
    counts = {
        "valid_vertices": int(valid.sum()),
        "valid_faces": int(valid_f.sum()),
        "edges_with_cos_phi": int(np.isfinite(cos).sum()),
        "strong_edges": int(sharp.strong.sum()),
        "weak_edges": int(sharp.weak.sum()),
        "hysteresis_edges": int(sharp.hysteresis.sum()),
        "kept_edges": int(kept.sum()),
    }
    return SkeletonResult(side=side, points=read_only(X), faces=F, thresholds=thresholds,
                          counts=counts,
                          arrays={k: read_only(v) for k, v in arrays.items()})


def extract_features(
    edges: np.ndarray, n_vertices: int, inner: SkeletonResult, outer: SkeletonResult
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Ridges (under kept inner edges) and ravines (under kept outer edges).

    Parameters
    ----------
    edges : (m, 2) int array
        The surface's edges (OpenMesh order, the skeletal meshes' too).
    n_vertices : int
    inner, outer : SkeletonResult

    Returns
    -------
    ridge, ravine : (m,) bool arrays
        Per surface edge (copies: the skeletons keep their own ``e:kept``).
    ridges, ravines : lists of int arrays
        Their polylines.
    """
    ridge = inner.array(prop.E_KEPT).copy()
    ravine = outer.array(prop.E_KEPT).copy()
    return (ridge, ravine, adjacency.polylines(edges, ridge, n_vertices),
            adjacency.polylines(edges, ravine, n_vertices))


def sparse_input_warning(n_input: int, rounds: int) -> str:
    """The warning of a robust run on an input sparse enough to need ``rounds`` rounds."""
    return (f"the robust detectors ran on the input's {n_input:,} vertices (the surface "
            f"needed {counted(rounds, 'Loop round')}): detail a few input edges wide is "
            "below their scale; --preset paper works on the subdivided surface and may show "
            "more on a clean, coarse mesh")


def detector_mesh(surface: Topology, normals: np.ndarray | None) -> Topology:
    """The mesh the robust detectors run on: the repaired input, oriented as ``normals``.

    That is ``surface.coarser[0]`` (``surface`` itself when it was not subdivided),
    with its components turned to agree with the outward vertex normals of ``surface``
    (:func:`voroskel.robust.detect.align_orientation`); the same object when they all agree
    or ``normals`` is None.
    """
    base = surface.coarser[0] if surface.coarser else surface
    if not surface.coarser or normals is None:
        return base
    from voroskel.robust import detect as robust

    assert base.components is not None  # the repaired input knows its components
    F = robust.align_orientation(base.V, base.F, base.components, normals)
    return base if F is base.F else Topology.from_arrays(base.V, F)


class _Superseded(Exception):
    """The detectors' mesh turned out to need another orientation: their run stops."""


def _detect(base: Topology, params: Params, timer: _Timer,
            stop: threading.Event | None = None) -> Any:
    """:func:`voroskel.robust.detect.detect` on ``base``, timed; ``stop`` set: it ends at the
    next stage with :class:`_Superseded`."""
    from voroskel.robust import detect as robust

    def stage(name: str) -> Any:
        if stop is not None and stop.is_set():
            raise _Superseded
        return timer.stage(Stage(name))

    return robust.detect(base, params.robust, stage=stage)


def robust_lines(found: Any, base: Topology, params: Params) -> FeatureLines:
    """The sub-edge polylines (:func:`voroskel.lines.subedge.feature_lines`) of the
    robust detectors' edges on the mesh they ran on, with the edge masks they keep."""
    p = params.robust.scaled()
    creases = np.zeros(len(base.V), dtype=bool)
    creases[base.ev[found.crease_ridge | found.crease_ravine].ravel()] = True
    return feature_lines(base, {"ridge": found.ridge, "ravine": found.ravine},
                         {"ridge": found.shift_ridge, "ravine": found.shift_ravine},
                         found.pinned, found.strength, float(found.noise.h_c), p.lines,
                         p.through_junction_deg, creases)


def carry_features(found: Any, base: Topology, surface: Topology
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
    """The robust detectors' edges on ``base`` carried through every Loop round to the
    edges of ``surface`` (a marked edge becomes its halves), and their per-vertex
    strength (a new vertex takes the mean of its edge's ends)."""
    from voroskel.mesh.subdivision import refine_edge_mask, refine_vertex_values

    ridge, ravine, strength = found.ridge, found.ravine, found.strength
    for coarse, fine in itertools.pairwise([base, *surface.coarser[1:], surface]
                                           if surface.coarser else [base]):
        ridge = refine_edge_mask(coarse.ev, len(coarse.V), fine.ev, ridge)
        ravine = refine_edge_mask(coarse.ev, len(coarse.V), fine.ev, ravine)
        strength = refine_vertex_values(len(coarse.V), fine.ev, strength)
    return ridge, ravine, strength, found.info


def extract(
    mesh_or_path: Any,
    params: Params | None = None,
    progress: ProgressCallback | None = None,
    *,
    preset: str | None = None,
    **changes: Any,
) -> Result:
    """Skeletons, ridges and ravines of a triangle mesh: the whole pipeline.

    The skeletal meshes are the paper's (Voronoi poles joined by the mesh's
    connectivity, smoothed, their sharp edges); the ridges and ravines are those of
    ``params.method``: the robust detectors (the default) or the paper's sharp
    skeletal edges (``preset="paper"``).

    Parameters
    ----------
    mesh_or_path : path, openmesh.TriMesh, (V, F) tuple, trimesh.Trimesh or pyvista.PolyData
        The surface. A path (``.obj``, ``.off``, ``.ply``, ``.stl``) is read with
        :func:`voroskel.mesh.read_mesh_arrays`; ``(V, F)`` are an (n, 3) float and an
        (m, 3) int array; a ``trimesh.Trimesh`` or a triangle ``pyvista.PolyData`` is
        taken as it is (:func:`voroskel.mesh.as_arrays`). Every input is checked and
        repaired first (:func:`voroskel.mesh.repair_mesh`).
    params : Params, optional
        Every parameter (:class:`voroskel.params.Params`; its defaults are the robust
        method with the paper's skeleton parameters).
    progress : callable, optional
        ``progress(stage, seconds, message)``, see :data:`ProgressCallback`.
    preset : str, optional
        Start from a named parameter set instead of ``params``
        (:data:`voroskel.presets.PRESETS`: ``"paper"`` is the paper's whole recipe).
    **changes
        Parameters to change, by their flat names (the option names with ``_``), e.g.
        ``extract("scan.ply", preset="paper", subdivide=0)`` or
        ``extract("scan.ply", sensitivity=1.5, crests_rho_min=5.0)``.

    Returns
    -------
    Result

    Raises
    ------
    voroskel.errors.InputError
        If the mesh cannot be read or processed, ``params`` and ``preset`` are both
        given, or a keyword is not a parameter (a one-line reason).

    Examples
    --------
    The inner poles of a torus (major radius 2, minor 0.6) lie on its core circle:

    >>> import voroskel
    >>> from voroskel.datasets.shapes import torus, torus_core_distance
    >>> r = voroskel.extract(torus(), subdivide=0)
    >>> len(r.vertices)
    10240
    >>> bool(torus_core_distance(r.array("v:pole_inner")).max() < 0.01)
    True
    """
    if preset is not None:
        if params is not None:
            raise InputError("extract() takes params or preset, not both")
        params = Params.preset(preset)
    params = params or Params()
    if changes:
        params = params.replace(**changes)
    get_backend(params.backend).load()  # a missing package is said before any work
    try:
        return _extract(mesh_or_path, params, progress)
    except InputError as exc:  # an error about a file starts with its path
        where = str(mesh_or_path) if isinstance(mesh_or_path, (str, os.PathLike)) else ""
        if where and not str(exc).startswith(where):
            raise type(exc)(f"{where}: {exc}") from None
        raise


def _start_worker(params: Params) -> delaunay_worker.Job | None:
    """A Delaunay worker (:mod:`voroskel._native.delaunay_worker`) for the robust method,
    started before the mesh is read so that its start-up (Python, numpy, the backend's
    imports) overlaps the reading; None where it cannot run or the system refuses it."""
    if params.method != "robust" or not delaunay_worker.available():
        return None
    try:
        return voronoi.start_delaunay_worker(params.backend)
    except OSError:
        return None


def _delaunay_beside(job: delaunay_worker.Job, points: np.ndarray, params: Params,
                     timer: _Timer, start_threads: Callable[[], Any]
                     ) -> tuple[Any, Any, dict[str, Any]]:
    """The Delaunay of ``points`` in the started worker ``job``, with ``start_threads()``
    called while it runs; it must be called from the thread that waits for the result.

    Returns
    -------
    (tet, started, worker)
        The Tetrahedralization, what ``start_threads`` returned, and the worker's
        seconds and peak memory (for the summary).
    """
    backend = resolve_backend(params.backend)
    with timer.stage(Stage.DELAUNAY, _delaunay_message(len(points), backend)):
        job.submit(points)
        started = start_threads()
        tet, info = job.result()
    return tet, started, {"seconds": info.seconds,
                          "peak_extra_bytes": info.peak_extra_bytes}


def _extract(mesh_or_path: Any, params: Params, progress: ProgressCallback | None
             ) -> Result:
    """:func:`extract` once the parameters and the backend are known to be usable."""
    timer = _Timer(progress)
    job = _start_worker(params)
    with job or contextlib.nullcontext():  # a worker nobody waits for is ended
        return _extract_with(job, mesh_or_path, params, timer, progress)


def _extract_with(job: delaunay_worker.Job | None, mesh_or_path: Any, params: Params,
                  timer: _Timer, progress: ProgressCallback | None) -> Result:
    """:func:`_extract` with the Delaunay worker ``job`` (if any) started."""
    top, report, stats = prepare_surface(mesh_or_path, params, timer)
    robust = params.method == "robust"
    # The robust detectors need no Delaunay, only the outward orientation, which flips
    # the input's components in few cases: with the Delaunay in a worker process
    # (TetGen holds the interpreter lock) they run beside it on the input as oriented,
    # and only if the orientation then turns any of their mesh are they run again. The
    # two skeletons are independent too and numpy/scipy release the GIL in their array
    # work, so the outer one runs in a second thread. Stage times of every thread are
    # added up: per-stage numbers are summed over threads, the total is wall time.
    outer_timer = _Timer(progress)  # the display is thread-safe: all report their stages
    robust_timer = _Timer(progress)
    stop = threading.Event()  # ends the detectors' early run at its next stage
    # three workers: a superseded early run must not hold up the outer skeleton
    with ThreadPoolExecutor(3) as pool:
        try:
            early = tet = beside = None
            if job is not None:
                guess = detector_mesh(top, None)
                beside = _delaunay_beside(job, top.V, params, timer, lambda: pool.submit(
                    _detect, guess, params, robust_timer, stop))
            if beside is not None:
                tet, early, stats["delaunay_worker"] = beside
            top, poles, pstats = compute_poles(top, params, report, timer, tet=tet)
            stats.update(pstats)
            del tet
            found = None
            if robust:
                base = detector_mesh(top, poles.normals)
                if early is not None and base is guess:
                    found = early
                else:  # the early run (if any) is of a mesh oriented otherwise
                    stop.set()
                    robust_timer = _Timer(progress)
                    found = pool.submit(_detect, base, params, robust_timer)
            fut = pool.submit(process_skeleton, top, poles, "outer", params, outer_timer)
            inner = process_skeleton(top, poles, "inner", params, timer)
            outer = fut.result()
            if found is not None:
                detected = found.result()
                beside_delaunay = found is early
        except BaseException:  # leaving the pool waits for its threads: end them soon
            stop.set()
            raise
    for other in (outer_timer, robust_timer):
        for name, dt in other.timings.items():
            timer.timings[name] = timer.timings.get(name, 0.0) + dt
    if params.method == "robust":
        if stats["subdivision_rounds"] >= params.robust.sparse_rounds:
            report.warnings.append(sparse_input_warning(stats["repaired_vertices"],
                                                        stats["subdivision_rounds"]))
        with timer.stage(Stage.FEATURES):
            lines = robust_lines(detected, base, params)
            detected = dataclasses.replace(detected, ridge=lines.ridge, ravine=lines.ravine)
            ridge, ravine, strength, stats["robust"] = carry_features(detected, base, top)
            stats["robust"]["detected_beside_delaunay"] = beside_delaunay
            stats["robust"]["lines"] = lines.info
            through = params.robust.through_junction_deg
            ridges = adjacency.polylines(top.ev, ridge, len(top.V), top.V, through)
            ravines = adjacency.polylines(top.ev, ravine, len(top.V), top.V, through)
            line_surface = (base.V, base.F)
            ridge_lines, ravine_lines = lines.ridges, lines.ravines
    else:
        with timer.stage(Stage.FEATURES):
            ridge, ravine, ridges, ravines = extract_features(top.ev, len(top.V), inner, outer)
            corner = vertex_corners(top.F, len(top.V))
            line_surface = (top.V, top.F)
            ridge_lines, ravine_lines = (
                [from_chain(top.V, c, kind, top.F, corner) for c in chains]
                for kind, chains in (("ridge", ridges), ("ravine", ravines)))
    few = few_lines_warning(len(top.V), int(ridge.sum() + ravine.sum()),
                            stats["sharp_input_edges"], stats["input_edges"], params)
    if few:
        report.warnings.append(few)
    arrays = {**pole_arrays(poles), prop.E_RIDGE: ridge, prop.E_RAVINE: ravine}
    if params.method == "robust":
        arrays[prop.V_FEATURE_STRENGTH] = strength
    for polyline in (*ridges, *ravines):
        read_only(polyline)
    for line in (*ridge_lines, *ravine_lines):
        for a in (line.points, line.faces, line.bary, line.index):
            if a is not None:
                read_only(a)
    return Result(vertices=read_only(top.V), faces=read_only(top.F), edges=read_only(top.ev),
                  edge_faces=read_only(top.ef), inner=inner, outer=outer, ridges=ridges,
                  ravines=ravines, params=params, report=report, stats=stats,
                  timings=timer.timings,
                  arrays={k: read_only(v) for k, v in arrays.items()},
                  ridge_lines=ridge_lines, ravine_lines=ravine_lines,
                  line_vertices=read_only(line_surface[0]),
                  line_faces=read_only(line_surface[1]))
