"""Ridges and ravines of a point cloud: poles, orientation, crease labels, polylines.

The path for clouds without connectivity (issue 23). The cloud is read and its
duplicates merged (:mod:`voroskel.points.read`), its Voronoi poles found
(:func:`~voroskel.points.poles.point_poles`) and their lines oriented outward
(:func:`~voroskel.points.orient.orient_poles`, or by the normals stored in the file with
``use_normals``): the pole clouds of the paper's Section 2. Then, by default
(``Params.cloud.labels = "points"``, ``--cloud-labels``), the robust crease method runs
on the points' own KD-tree neighbourhoods
(:func:`~voroskel.points.creases.detect_point_creases`: per-point ridge and ravine
labels, a strength, outward normals) and the labelled points are chained into polylines
(:func:`~voroskel.points.curves.point_polylines`).

With ``reconstruct`` (``--reconstruct``), or ``labels = "surface"`` (always for the
paper's method), the Cocone (:func:`~voroskel.points.cocone.cocone_surface`) also gives a
triangle mesh on the points themselves and :func:`voroskel.pipeline.extract` runs on it
without subdivision: the paper's skeletal meshes of the cloud, and with ``"surface"`` the
labels are the vertices of its ridge and ravine edges.

Measured on the PCED development split (CAD parts; median MCC of the per-point sharp
labels): 0.81 clean and 0.22 under the benchmark's noise from the points, against 0.52
and 0.12 through the Cocone, whose reconstruction falls apart under noise. A high noise
estimate is said in a warning (``Params.cloud.noise_warning``; for the surface
``surface_noise_warning``, ``fragment_warning``: :class:`voroskel.params.CloudParams`). The
point method finds creases only: smooth crest lines need ``labels = "surface"``.
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from voroskel._version import __version__
from voroskel.errors import InputError, counted
from voroskel.lines.polyline import Polyline, line_strength, records
from voroskel.mesh import properties as prop
from voroskel.params import CloudParams, Params, PointCreaseParams
from voroskel.pipeline import ProgressCallback
from voroskel.points.cocone import CoconeError, cocone_surface
from voroskel.points.creases import PointCreases, detect_point_creases
from voroskel.points.curves import point_polylines
from voroskel.points.orient import OrientedPoles, orient_poles
from voroskel.points.poles import PointPoles, point_poles
from voroskel.points.read import PointCloud, PointCloudError, as_point_cloud, read_point_cloud
from voroskel.result import Result


@dataclass
class CloudResult:
    """Per-point labels, feature polylines and the reconstruction of a point cloud.

    Attributes
    ----------
    points : (n, 3) float array
        Every input point, in input order.
    ridge, ravine : (n,) uint8 arrays
        1 where the point is sharp and convex (concave): labelled by the crease method
        on the points, or with ``labels="surface"`` a vertex of a ridge (ravine) edge of
        the reconstruction.
    feature_strength : (n,) float array
        In units of the strength a line's seed needs, as the mesh pipeline's
        ``v:feature_strength``: the crease measure ``m2`` over its seed strength (with
        ``labels="surface"`` the mesh pipeline's own, 0 off the reconstruction and for
        the paper's method).
    normals : (n, 3) float array
        Estimated outward unit normals: the crease method's PCA normals, or with
        ``labels="surface"`` the oriented pole lines (zero where a point has none).
    ridges, ravines : list of int arrays
        Polylines as chains of input point indices.
    cloud : PointCloud
        The distinct points and the maps between them and the input rows.
    poles : PointPoles
    oriented : OrientedPoles
    faces : (m, 3) int array
        The Cocone triangles, indexing ``cloud.points`` (empty if it gave none).
    result : Result or None
        The mesh pipeline's result on the reconstruction (None if it was not run).
    creases : PointCreases or None
        The crease labels of the distinct points (None with ``labels="surface"``).
    vertex_point : (k,) int array
        The distinct point (index into ``cloud.points``) of each vertex of ``result``.
    params : Params
        Every parameter of the run, the cloud's in ``params.cloud``
        (:attr:`cloud_params`).
    use_normals : bool
    warnings : list of str
    timings : dict
        Seconds per stage (``read``, ``poles``, ``orient``, ``cocone``, ``mesh pipeline``).
    reconstruction : dict
        The Cocone's info (:func:`~voroskel.points.cocone.cocone_surface`).
    input : str
    """

    points: np.ndarray
    ridge: np.ndarray
    ravine: np.ndarray
    feature_strength: np.ndarray
    normals: np.ndarray
    ridges: list[np.ndarray]
    ravines: list[np.ndarray]
    cloud: PointCloud = field(repr=False)
    poles: PointPoles = field(repr=False)
    oriented: OrientedPoles = field(repr=False)
    faces: np.ndarray = field(repr=False)
    result: Result | None = field(repr=False)
    vertex_point: np.ndarray = field(repr=False)
    params: Params = field(repr=False)
    creases: PointCreases | None = field(default=None, repr=False)
    use_normals: bool = False
    warnings: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    reconstruction: dict[str, Any] = field(default_factory=dict)
    input: str = "array"

    @property
    def ridge_lines(self) -> list[Polyline]:
        """The ridge polylines as :class:`~voroskel.lines.polyline.Polyline` (the type
        of the mesh curves): through the input points (``index`` their rows), each with
        its strength over the cloud's spacing (:meth:`spacing`)."""
        return self._lines("ridge", self.ridges)

    @property
    def ravine_lines(self) -> list[Polyline]:
        """The ravine polylines (see :attr:`ridge_lines`)."""
        return self._lines("ravine", self.ravines)

    def spacing(self) -> float:
        """The length unit of the lines' strengths: the crease labels' point spacing
        ``h_c``, or with the surface's labels the mean step of the polylines."""
        if self.creases is not None:
            return float(self.creases.noise.h_c)
        steps = [np.linalg.norm(np.diff(self.points[c], axis=0), axis=1)
                 for c in (*self.ridges, *self.ravines)]
        return float(np.concatenate(steps).mean()) if steps else 1.0

    def _lines(self, kind: str, chains: list[np.ndarray]) -> list[Polyline]:
        h = self.spacing()
        out = []
        for c in chains:
            pts = self.points[c]
            out.append(Polyline(points=pts, kind=kind,
                                strength=line_strength(pts, self.feature_strength[c], h),
                                closed=bool(len(c) > 2 and c[0] == c[-1]), index=c))
        return out

    @property
    def cloud_params(self) -> CloudParams:
        """The point-cloud parameters of the run (``params.cloud``)."""
        return self.params.cloud

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary: version, parameters, counts, warnings, timings and the
        reconstruction (with the mesh pipeline's own summary of it).

        ``params`` holds every parameter, the cloud's under ``cloud``; ``cloud_params``
        repeats that section for the readers of voroskel 0.4.0's summaries.
        """
        params = self.params.to_dict()
        rec = {k: v for k, v in self.reconstruction.items() if k != "seconds"}
        if self.result is not None:
            s = self.result.summary()
            rec["mesh"] = s["mesh"]
            rec["features"] = s["features"]
        labels = {"source": "points" if self.creases is not None else "surface"}
        if self.creases is not None:
            n = self.creases.noise
            labels.update(noise_sigma=n.sigma, spacing=n.h_c,
                          noise_sigma_over_spacing=n.sigma / n.h_c if n.h_c > 0 else None,
                          radius_scale=self.creases.scale)
        return {
            "voroskel_version": __version__,
            "input": self.input,
            "input_kind": "point cloud",
            "params": params,
            "cloud_params": params["cloud"],
            "labels": labels,
            "use_normals": self.use_normals,
            "counts": self.counts(),
            "lines": {"ridges": records(self.ridge_lines),
                      "ravines": records(self.ravine_lines)},
            "poles": dict(self.poles.stats),
            "orientation": dict(self.oriented.stats),
            "reconstruction": rec,
            "warnings": list(self.warnings),
            "timings_s": {k: round(v, 4) for k, v in self.timings.items()},
        }

    def counts(self) -> dict[str, int]:
        """Points, merged duplicates, labelled points and polylines."""
        in_rec = np.zeros(len(self.cloud.points), dtype=bool)
        in_rec[self.vertex_point] = True
        return {
            "points": len(self.points),
            "distinct_points": len(self.cloud.points),
            "merged_duplicates": int(self.cloud.n_merged),
            "reconstructed_points": int(in_rec[self.cloud.inverse].sum()),
            "ridge_points": int(self.ridge.sum()),
            "ravine_points": int(self.ravine.sum()),
            "ridge_polylines": len(self.ridges),
            "ravine_polylines": len(self.ravines),
            "ridge_edges": self._edge_count(prop.E_RIDGE, self.ridges),
            "ravine_edges": self._edge_count(prop.E_RAVINE, self.ravines),
        }

    def _edge_count(self, key: str, chains: list[np.ndarray]) -> int:
        """The edges ``ridges.ply`` / ``ravines.ply`` hold: the polylines' distinct
        steps, or with the surface's labels its ridge (ravine) edges."""
        if self.creases is None:
            return int(self.result.array(key).sum()) if self.result is not None else 0
        steps = [np.sort(np.stack([c[:-1], c[1:]], 1), axis=1) for c in chains]
        if not steps:
            return 0
        return len(np.unique(np.concatenate(steps), axis=0))

    def __repr__(self) -> str:
        c = self.counts()
        return (f"CloudResult({counted(c['points'], 'point')}, {c['ridge_points']:,} ridge "
                f"and {c['ravine_points']:,} ravine points, "
                f"{counted(c['ridge_polylines'] + c['ravine_polylines'], 'polyline')})")


def given_normal_orientation(pp: PointPoles, given: np.ndarray,
                             source: str = "given normals") -> OrientedPoles:
    """Orient the pole lines of ``pp`` by given normals instead of the spanning tree.

    Each pole line takes the sign that agrees with the given normal of its point; a point
    without a pole line keeps a zero normal (as :func:`orient_poles` gives it), and a
    zero or non-finite given normal leaves the line as ``p+`` points.
    """
    from voroskel.skeleton.poles import classify_poles

    g = np.nan_to_num(np.asarray(given, dtype=np.float64))
    dot = np.einsum("ij,ij->i", pp.direction, g)
    signs = np.where(dot < 0, -1.0, 1.0)
    normals = pp.direction * signs[:, None]
    poles, n_fallback = classify_poles(pp.points, normals, pp.plus, pp.direction, pp.minus,
                                       pp.on_hull, pp.tets, pp.centers, pp.radii, pp.usable)
    stats = {"source": source, "flipped": int((signs < 0).sum()),
             "fallback": int(n_fallback)}
    return OrientedPoles(points=pp.points, index=pp.index, normals=normals, poles=poles,
                         stats=stats)


def extract_cloud(path_or_array: Any, params: Params | None = None, *,
                  use_normals: bool = False, progress: ProgressCallback | None = None,
                  cloud_params: CloudParams | None = None) -> CloudResult:
    """Ridge and ravine labels and polylines of every point of a cloud (module docstring).

    Parameters
    ----------
    path_or_array : path, (n, 3) array-like or PointCloud
        A point-cloud file (:func:`voroskel.points.read.read_point_cloud`: PLY without
        faces, ``.xyz``, ``.pts``, ``.npy``) or the points.
    params : Params, optional
        Every parameter: the cloud's in ``params.cloud``, the mesh pipeline's for the
        reconstruction (``backend`` is the Delaunay of the poles too); ``subdivide`` is
        set to 0: the reconstruction's vertices are the points.
    use_normals : bool
        Orient the pole lines by the normals stored in the file (if it has any) instead
        of propagating the orientation from the convex hull (the crease labels never
        read given normals).
    progress : callable, optional
        ``progress(stage, seconds, message)`` (:data:`voroskel.pipeline.ProgressCallback`).
    cloud_params : CloudParams, optional
        Replaces ``params.cloud`` when given.

    Returns
    -------
    CloudResult

    Raises
    ------
    PointCloudError
        If the cloud cannot be read or gives no Delaunay tetrahedralization.
    """
    params = (params or Params()).replace(subdivide=0)
    if cloud_params is not None:
        params = dataclasses.replace(params, cloud=cloud_params)
    cp = params.cloud
    timings: dict[str, float] = {}
    warnings: list[str] = []

    def stage(name: str, fn: Any, message: str = "") -> Any:
        if progress:
            progress(name, None, message)
        t0 = time.perf_counter()
        out = fn()
        timings[name] = time.perf_counter() - t0
        if progress:
            progress(name, timings[name], message)
        return out

    if isinstance(path_or_array, PointCloud):
        cloud, name = path_or_array, "PointCloud"
    elif isinstance(path_or_array, (str, os.PathLike)):
        cloud = stage("read", lambda: read_point_cloud(path_or_array,
                                                         cp.points.merge_tolerance))
        name = str(path_or_array)
    else:
        cloud, name = stage("read", lambda: as_point_cloud(
            path_or_array, merge_tolerance=cp.points.merge_tolerance)), "array"
    X = cloud.points
    pp = stage("poles", lambda: point_poles(cloud, params.backend, cp.points),
               counted(len(X), "point"))
    labels = "surface" if params.method == "paper" else cp.labels  # Params checked it
    m = len(X)
    ridge_d = np.zeros(m, dtype=np.uint8)
    ravine_d = np.zeros(m, dtype=np.uint8)
    strength_d = np.zeros(m)
    ridges: list[np.ndarray] = []
    ravines: list[np.ndarray] = []
    creases = None
    if labels == "points" and m < cp.min_crease_points:
        warnings.append(f"{counted(m, 'distinct point')}: the crease labels need at least "
                        f"{cp.min_crease_points}; no ridges or ravines")
    elif labels == "points":
        creases = stage("creases", lambda: detect_point_creases(X, _sensitive(cp.creases,
                                                                              params)))
        if use_normals and cloud.normals is not None:
            creases = _given_sides(creases, cloud.normals)
        ridge_d[:] = creases.ridge
        ravine_d[:] = creases.ravine
        strength_d = np.maximum(creases.strength, 0.0) / _sensitive(
            cp.creases, params).seed_strength  # m2 of a flat ball rounds to -1e-15
        normals_d = creases.normals
        ridges, ravines = stage("curves", lambda: tuple(
            [cloud.index[c] for c in point_polylines(X, mask, creases.noise.h_c, cp.curves)]
            for mask in (creases.ridge, creases.ravine)))
    if use_normals and cloud.normals is not None:
        oriented = stage("orient", lambda: given_normal_orientation(pp, cloud.normals),
                         "by the given normals")
    elif creases is not None:  # the crease method's outward normals: one spanning tree
        oriented = stage("orient", lambda: given_normal_orientation(
            pp, creases.normals, "crease normals"), "by the crease method's normals")
    else:
        if use_normals:
            warnings.append("--use-normals: the input has no normals; oriented from the "
                            "convex hull instead")
        oriented = stage("orient", lambda: orient_poles(pp, cp.points))
    if creases is None:
        normals_d = oriented.normals
    F = np.zeros((0, 3), dtype=np.int64)
    info: dict[str, Any] = {}
    result = None
    vertex_point = np.zeros(0, dtype=np.int64)
    if labels == "surface" or cp.reconstruct:
        F, info, result, vertex_point = _reconstruct(X, pp, oriented, params, cp, stage,
                                                     progress, warnings)
    if labels == "surface" and result is not None:
        for key, lab in ((prop.E_RIDGE, ridge_d), (prop.E_RAVINE, ravine_d)):
            lab[vertex_point[result.edges[result.array(key)].ravel()]] = 1
        if prop.V_FEATURE_STRENGTH in result.arrays:
            strength_d[vertex_point] = result.array(prop.V_FEATURE_STRENGTH)
        # chains of input rows: each distinct point stands for its first row
        row = cloud.index[vertex_point]
        ridges = [row[p] for p in result.ridges]
        ravines = [row[p] for p in result.ravines]
    if creases is not None and creases.noise.h_c > 0:
        noise = creases.noise.sigma / creases.noise.h_c
        if noise > cp.noise_warning:
            warnings.append(
                f"the cloud looks noisy (noise along the normal {noise:.2f} spacings > "
                f"{cp.noise_warning:g}; clean samplings measure below): its crease labels "
                "are less reliable (median MCC 0.22 on the noisy PCED development clouds, "
                "0.81 on the clean ones)")
    inv = cloud.inverse
    P_in = X[inv]
    return CloudResult(points=P_in, ridge=ridge_d[inv], ravine=ravine_d[inv],
                       feature_strength=strength_d[inv], normals=normals_d[inv],
                       ridges=ridges, ravines=ravines, cloud=cloud, poles=pp,
                       oriented=oriented, faces=F, result=result, vertex_point=vertex_point,
                       creases=creases,
                       params=params, use_normals=use_normals,
                       warnings=warnings, timings=timings, reconstruction=info, input=name)


def _given_sides(creases: PointCreases, given: np.ndarray) -> PointCreases:
    """The crease labels with the outward side of the given normals: where a given normal
    disagrees with the estimated one, the normal turns round and convex and concave swap
    (a ridge seen from the other side is a ravine)."""
    g = np.nan_to_num(np.asarray(given, dtype=np.float64))
    flip = np.einsum("ij,ij->i", creases.normals, g) < 0
    if not flip.any():
        return creases
    normals = np.where(flip[:, None], -creases.normals, creases.normals)
    ridge = np.where(flip, creases.ravine, creases.ridge)
    ravine = np.where(flip, creases.ridge, creases.ravine)
    return dataclasses.replace(creases, normals=normals, ridge=ridge, ravine=ravine)


def _sensitive(cp: PointCreaseParams, params: Params) -> PointCreaseParams:
    """The crease strengths scaled by the robust method's sensitivity, as on meshes."""
    s = params.robust.sensitivity
    if s == 1.0:
        return cp
    return dataclasses.replace(cp, band_strength=cp.band_strength / s,
                               seed_strength=cp.seed_strength / s)


def _reconstruct(X: np.ndarray, pp: PointPoles, oriented: OrientedPoles, params: Params,
                 cp: CloudParams, stage: Any, progress: ProgressCallback | None,
                 warnings: list[str]
                 ) -> tuple[np.ndarray, dict[str, Any], Result | None, np.ndarray]:
    """The Cocone surface of the points and the mesh pipeline on it (warnings appended)."""
    from voroskel.pipeline import extract

    try:
        F, info = stage("cocone", lambda: cocone_surface(X, pp, oriented.normals, cp.cocone))
    except CoconeError as exc:
        F, info = np.zeros((0, 3), dtype=np.int64), {"error": str(exc)}
    result = None
    vertex_point = np.zeros(0, dtype=np.int64)
    m = len(X)
    if len(F) < cp.min_triangles:
        warnings.append(f"the Cocone reconstruction has {counted(len(F), 'triangle')} "
                        f"(fewer than {cp.min_triangles}): no surface lines or skeleton"
                        + (f" ({info['error']})" if "error" in info else ""))
    else:
        try:
            result = stage("mesh pipeline", lambda: extract((X, F), params, progress))
        except InputError as exc:  # the reconstruction is the input here, not the user's
            warnings.append(f"the mesh pipeline refused the Cocone reconstruction ({exc}): "
                            "no surface lines or skeleton")
    if result is not None:
        vertex_point = _vertex_points(X, result.vertices)
        # the mesh pipeline's own warnings, about the reconstruction; its unused vertices
        # are the points left out, said below in the cloud's terms
        warnings.extend(f"on the Cocone surface: {w}" for w in result.warnings
                        if not w.endswith("that no triangle uses"))
        noise = result.stats.get("robust", {}).get("noise_sigma_over_h")
        fragments = info.get("boundary_edges", 0) / m
        why = []
        if noise is not None and noise > cp.surface_noise_warning:
            why.append(f"robust noise estimate sigma/h {noise:.2f} > "
                       f"{cp.surface_noise_warning:g}")
        if fragments > cp.fragment_warning:
            why.append(f"{fragments:.2f} boundary edges per point > {cp.fragment_warning:g}")
        if why:
            warnings.append(
                f"the Cocone surface looks noisy ({'; '.join(why)}; clean CAD samplings "
                "measure below both): the reconstruction of a noisy cloud falls apart and "
                "its lines and skeleton are unreliable (median MCC 0.12 on the noisy PCED "
                "development clouds, 0.52 on the clean ones)")
    left_out = info.get("points_without_triangle", m)
    if len(F) and left_out:
        warnings.append(f"{counted(left_out, 'point')} of {m:,} left out of the Cocone "
                        "reconstruction")
    if info.get("boundary_edges"):
        warnings.append(f"the Cocone reconstruction has "
                        f"{counted(info['boundary_edges'], 'boundary edge')} (holes, "
                        "usually at undersampled creases: lines there may be missing)")
    return F, info, result, vertex_point


def _vertex_points(X: np.ndarray, V: np.ndarray) -> np.ndarray:
    """The point of ``X`` at each vertex of ``V`` (the mesh pipeline's repair keeps the
    positions of the vertices it keeps but may drop and renumber them)."""
    from scipy.spatial import cKDTree

    dist, idx = cKDTree(X).query(V)
    scale = max(float(np.ptp(X, axis=0).max()), 1.0)
    if len(V) and dist.max() > 1e-9 * scale:
        raise PointCloudError("the reconstruction's vertices are not the cloud's points")
    return idx.astype(np.int64)


def is_point_cloud_file(path: str | os.PathLike[str]) -> bool:
    """Whether a file is a point cloud for :func:`extract_cloud` rather than a mesh.

    ``.xyz``, ``.pts`` and ``.npy`` are clouds; a ``.ply`` is one when its header has a
    vertex element with ``x y z`` and no face element or an empty one (only the header
    is read).
    Anything else, and an unreadable file, is left to the mesh reader and its messages.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in (".xyz", ".pts", ".npy"):
        return True
    if suffix != ".ply" or not p.is_file():
        return False
    try:
        with open(p, "rb") as fh:
            head = fh.read(65536)
    except OSError:
        return False
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        return False
    counts: dict[str, int] = {}
    vertex_props: set[str] = set()
    element = None
    for line in head[:end].decode("ascii", "replace").splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == "element" and parts[2].isdigit():
            element = parts[1]
            counts[element] = int(parts[2])
        elif len(parts) >= 3 and parts[0] == "property" and element == "vertex":
            vertex_props.add(parts[-1])
    return ("vertex" in counts and set("xyz") <= vertex_props
            and counts.get("face", 0) == 0)

