"""Ridges and ravines of a point cloud: poles, orientation, Cocone, then the mesh pipeline.

A first end-to-end path for clouds without connectivity (issue 23). The cloud is read
and its duplicates merged (:mod:`voroskel.points.read`), its Voronoi poles found
(:func:`~voroskel.points.poles.point_poles`) and their lines oriented outward
(:func:`~voroskel.points.orient.orient_poles`, or by the normals stored in the file with
``use_normals``); the Cocone (:func:`~voroskel.points.cocone.cocone_surface`) gives a
triangle mesh on the points themselves, and :func:`voroskel.pipeline.extract` runs on it
without subdivision. Its ridge and ravine edges are read back as labels of the points
that are their vertices.

Known limit: the labels are only as good as the reconstruction. On the clean clouds of
the PCED development split (CAD parts) the default (robust) method labels the sharp
points with a median MCC of 0.52 (0.62 with its creases only: the benchmark's truth has
no smooth crest lines); under the benchmark's noise the Cocone falls apart (0.12), so a
high noise estimate or a broken-up reconstruction is said in a warning
(:attr:`CloudParams.noise_warning`, :attr:`CloudParams.fragment_warning`). Points the
Cocone leaves out (holes at undersampled creases) get no label.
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
from voroskel.mesh import properties as prop
from voroskel.params import Params
from voroskel.pipeline import ProgressCallback
from voroskel.points.cocone import CoconeError, CoconeParams, cocone_surface
from voroskel.points.orient import OrientedPoles, orient_poles
from voroskel.points.poles import PointParams, PointPoles, point_poles
from voroskel.points.read import PointCloud, PointCloudError, as_point_cloud, read_point_cloud
from voroskel.result import Result


@dataclass(frozen=True)
class CloudParams:
    """Parameters of the cloud pipeline beyond :class:`voroskel.params.Params`.

    To be hooked into :class:`voroskel.params.Params` as a section (with
    :class:`~voroskel.points.poles.PointParams` and
    :class:`~voroskel.points.cocone.CoconeParams`).
    """

    #: Poles and orientation of the cloud.
    points: PointParams = field(default_factory=PointParams)
    #: The Cocone reconstruction.
    cocone: CoconeParams = field(default_factory=CoconeParams)
    #: Fewest reconstruction triangles the mesh pipeline is run on: four make the
    #: smallest closed surface (a tetrahedron); fewer hold no ridge worth a line.
    min_triangles: int = 4
    #: The robust noise estimate ``sigma / h`` of the reconstruction above which the
    #: result is said to be unreliable: on the nine PCED development clouds it measured
    #: 0-0.17 clean and 0.22-0.41 under the benchmark's noise (but 0 on two noisy ones,
    #: whose reconstruction broke up too far to fit: hence also ``fragment_warning``).
    noise_warning: float = 0.2
    #: Boundary edges of the reconstruction per point above which it has fallen apart
    #: (said in the same warning): 0.02-0.22 on the clean PCED development clouds and
    #: 0.06 on a clean sampled box, 0.66-1.0 on the noisy ones (with ``noise_warning``:
    #: all nine noisy clouds warned, no clean one).
    fragment_warning: float = 0.4


@dataclass
class CloudResult:
    """Per-point labels, feature polylines and the reconstruction of a point cloud.

    Attributes
    ----------
    points : (n, 3) float array
        Every input point, in input order.
    ridge, ravine : (n,) uint8 arrays
        1 where the point is a vertex of a ridge (ravine) edge of the reconstruction.
    feature_strength : (n,) float array
        The robust method's ``v:feature_strength`` at the point (0 for points not in the
        reconstruction, and for the paper's method).
    normals : (n, 3) float array
        Estimated outward unit normals (the oriented pole lines; zero where a point has
        no pole vector).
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
    vertex_point : (k,) int array
        The distinct point (index into ``cloud.points``) of each vertex of ``result``.
    params : Params
    cloud_params : CloudParams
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
    cloud_params: CloudParams = field(repr=False)
    use_normals: bool = False
    warnings: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    reconstruction: dict[str, Any] = field(default_factory=dict)
    input: str = "array"

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary: version, parameters, counts, warnings, timings and the
        reconstruction (with the mesh pipeline's own summary of it)."""
        cp = dataclasses.asdict(self.cloud_params)
        rec = {k: v for k, v in self.reconstruction.items() if k != "seconds"}
        if self.result is not None:
            s = self.result.summary()
            rec["mesh"] = s["mesh"]
            rec["features"] = s["features"]
        return {
            "voroskel_version": __version__,
            "input": self.input,
            "input_kind": "point cloud",
            "params": self.params.to_dict(),
            "cloud_params": cp,
            "use_normals": self.use_normals,
            "counts": self.counts(),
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
        }

    def __repr__(self) -> str:
        c = self.counts()
        return (f"CloudResult({counted(c['points'], 'point')}, {c['ridge_points']:,} ridge "
                f"and {c['ravine_points']:,} ravine points, "
                f"{counted(c['ridge_polylines'] + c['ravine_polylines'], 'polyline')})")


def given_normal_orientation(pp: PointPoles, given: np.ndarray) -> OrientedPoles:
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
    stats = {"source": "given normals", "flipped": int((signs < 0).sum()),
             "fallback": int(n_fallback)}
    return OrientedPoles(points=pp.points, index=pp.index, normals=normals, poles=poles,
                         stats=stats)


def extract_cloud(path_or_array: Any, params: Params | None = None, *,
                  use_normals: bool = False, progress: ProgressCallback | None = None,
                  cloud_params: CloudParams | None = None) -> CloudResult:
    """Ridge and ravine labels of every point of a cloud, through its Cocone surface.

    Parameters
    ----------
    path_or_array : path, (n, 3) array-like or PointCloud
        A point-cloud file (:func:`voroskel.points.read.read_point_cloud`: PLY without
        faces, ``.xyz``, ``.pts``, ``.npy``) or the points.
    params : Params, optional
        The mesh pipeline's parameters (``backend`` is the Delaunay of the poles too);
        ``subdivide`` is set to 0: the reconstruction's vertices are the points.
    use_normals : bool
        Orient the pole lines by the normals stored in the file (if it has any) instead
        of propagating the orientation from the convex hull.
    progress : callable, optional
        ``progress(stage, seconds, message)`` (:data:`voroskel.pipeline.ProgressCallback`).
    cloud_params : CloudParams, optional

    Returns
    -------
    CloudResult

    Raises
    ------
    PointCloudError
        If the cloud cannot be read or gives no Delaunay tetrahedralization.
    """
    from voroskel.pipeline import extract

    params = (params or Params()).replace(subdivide=0)
    cp = cloud_params or CloudParams()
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
    if use_normals and cloud.normals is not None:
        oriented = stage("orient", lambda: given_normal_orientation(pp, cloud.normals),
                         "by the given normals")
    else:
        if use_normals:
            warnings.append("--use-normals: the input has no normals; oriented from the "
                            "convex hull instead")
        oriented = stage("orient", lambda: orient_poles(pp, cp.points))
    try:
        F, info = stage("cocone", lambda: cocone_surface(X, pp, oriented.normals, cp.cocone))
    except CoconeError as exc:
        F, info = np.zeros((0, 3), dtype=np.int64), {"error": str(exc)}
    result = None
    vertex_point = np.zeros(0, dtype=np.int64)
    if len(F) < cp.min_triangles:
        warnings.append(f"the Cocone reconstruction has {counted(len(F), 'triangle')} "
                        f"(fewer than {cp.min_triangles}): no ridges or ravines"
                        + (f" ({info['error']})" if "error" in info else ""))
    else:
        try:
            result = stage("mesh pipeline", lambda: extract((X, F), params, progress))
        except InputError as exc:  # the reconstruction is the input here, not the user's
            warnings.append(f"the mesh pipeline refused the Cocone reconstruction ({exc}): "
                            "no ridges or ravines")
    m = len(X)
    ridge_d = np.zeros(m, dtype=np.uint8)
    ravine_d = np.zeros(m, dtype=np.uint8)
    strength_d = np.zeros(m)
    ridges: list[np.ndarray] = []
    ravines: list[np.ndarray] = []
    if result is not None:
        vertex_point = _vertex_points(X, result.vertices)
        for key, lab in ((prop.E_RIDGE, ridge_d), (prop.E_RAVINE, ravine_d)):
            lab[vertex_point[result.edges[result.array(key)].ravel()]] = 1
        if prop.V_FEATURE_STRENGTH in result.arrays:
            strength_d[vertex_point] = result.array(prop.V_FEATURE_STRENGTH)
        # chains of input rows: each distinct point stands for its first row
        row = cloud.index[vertex_point]
        ridges = [row[p] for p in result.ridges]
        ravines = [row[p] for p in result.ravines]
        # the mesh pipeline's own warnings, about the reconstruction; its unused vertices
        # are the points left out, said below in the cloud's terms
        warnings.extend(f"on the Cocone surface: {w}" for w in result.warnings
                        if not w.endswith("that no triangle uses"))
        noise = result.stats.get("robust", {}).get("noise_sigma_over_h")
        fragments = info.get("boundary_edges", 0) / m
        why = []
        if noise is not None and noise > cp.noise_warning:
            why.append(f"robust noise estimate sigma/h {noise:.2f} > {cp.noise_warning:g}")
        if fragments > cp.fragment_warning:
            why.append(f"{fragments:.2f} boundary edges per point > {cp.fragment_warning:g}")
        if why:
            warnings.append(
                f"the cloud looks noisy ({'; '.join(why)}; clean CAD samplings measure "
                "below both): the Cocone reconstruction of a noisy cloud falls apart and "
                "its ridges and ravines are unreliable (median MCC 0.12 on the noisy PCED "
                "development clouds, 0.52 on the clean ones)")
    left_out = info.get("points_without_triangle", m)
    if len(F) and left_out:
        warnings.append(f"{counted(left_out, 'point')} of {m:,} left out of the Cocone "
                        "reconstruction (no label)")
    if info.get("boundary_edges"):
        warnings.append(f"the Cocone reconstruction has "
                        f"{counted(info['boundary_edges'], 'boundary edge')} (holes, "
                        "usually at undersampled creases: lines there may be missing)")
    inv = cloud.inverse
    P_in = X[inv]
    return CloudResult(points=P_in, ridge=ridge_d[inv], ravine=ravine_d[inv],
                       feature_strength=strength_d[inv], normals=oriented.normals[inv],
                       ridges=ridges, ravines=ravines, cloud=cloud, poles=pp,
                       oriented=oriented, faces=F, result=result, vertex_point=vertex_point,
                       params=params, cloud_params=cp, use_normals=use_normals,
                       warnings=warnings, timings=timings, reconstruction=info, input=name)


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

