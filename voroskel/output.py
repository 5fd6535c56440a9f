"""Writing a :class:`~voroskel.result.Result` to a folder of standard files, and back.

=========================  ==============================================================
file                       content
=========================  ==============================================================
``surface.ply``            the processed surface; vertex properties ``nx ny nz``,
                           ``radius_inner``, ``radius_outer`` (-1 where the pole is
                           undefined); a ``mesh_edge`` element with every edge and
                           its ``ridge`` and ``ravine`` labels (0/1)
``inner_skeleton.ply``     the inner skeletal mesh: only vertices with a pole and only
                           valid triangles; vertex properties ``surface_vertex`` (index
                           into ``surface.ply``) and ``distance``; a ``skeletal_edge``
                           element with ``cos_phi``, ``strong``, ``weak``, ``hysteresis``,
                           ``kept`` for every edge that has a cos phi
``outer_skeleton.ply``     the same for the outer skeleton
``ridges.obj``             ridge polylines (OBJ ``l`` lines: pyvista, MeshLab, Blender)
``ravines.obj``            ravine polylines
``ridges.ply``             the same ridge edges as a PLY of vertices and a plain ``edge``
                           element (what trimesh loads as lines, a ``Path3D``)
``ravines.ply``            the same for the ravines
``ridge_lines.ply``        the ridge curves with their strength
                           (:mod:`voroskel.lines.io`): for the robust method sub-edge
                           curves on the input surface, each point with the triangle of
                           ``lines_surface.ply`` it lies in and its barycentric
                           coordinates; for the paper's the chains of ``ridges.ply``
``ridge_lines.obj``        the same curves as OBJ ``l`` lines, a comment per line with its
                           strength
``ravine_lines.ply``       the same for the ravines
``ravine_lines.obj``
``lines_surface.ply``      the surface the curves lie on (a header comment says which:
                           the repaired input for the robust method, ``surface.ply``'s
                           surface for the paper's)
``summary.json``           counts, every threshold used, warnings, timings per stage
=========================  ==============================================================

The edge files (``ridges.*``, ``ravines.*``, the ``ridge``/``ravine`` labels of
``surface.ply``) are the feature edges of the processed (Loop-subdivided) surface, for
users who want edges; the curves (``*_lines.*``) are the lines to draw.

With ``vtp=True`` (``--vtp``) the same result is also written as VTK XML PolyData
for ParaView and ``pyvista.read`` (:data:`VTP_FILES`; binary, one file per object
so that each is its own source in ParaView's pipeline, to show, colour and tube on
its own):

=========================  ==============================================================
``surface.vtp``            the surface triangles; point data ``Normals`` (marked as the
                           normals), ``radius_inner``, ``radius_outer`` (**NaN** where the
                           pole is undefined: ParaView's NaN colour, outside the colour
                           range; ``surface.ply`` has -1 there), ``feature_strength``
                           (robust method)
``ridges.vtp``             the ridge polylines as polyline cells over the vertices they
                           use (shared at junctions); point data ``surface_vertex``
                           (index into the surface); cell data ``polyline_id`` (index
                           in ``result.ridges``) and ``kind`` (1: ridge)
``ravines.vtp``            the same for the ravines (``kind`` 2)
``inner_skeleton.vtp``     the triangles of ``inner_skeleton.ply`` and its kept sharp
                           edges as line cells; point data ``distance`` and
                           ``surface_vertex``; cell data ``kept_edge`` (1 on the lines,
                           0 on the triangles: VTK numbers the lines first)
``outer_skeleton.vtp``     the same for the outer skeleton
=========================  ==============================================================

The feature lines are not repeated in ``surface.vtp``: opened with the ridge and
ravine files they would be drawn twice, and a cell array telling them apart would
need a value on every triangle too.

The edge elements are not named ``edge``: trimesh refuses an ``edge`` element with
extra properties, while every reader skips an element it does not know (trimesh keeps
it in ``mesh.metadata["_ply_raw"]``).

Every file is written under a temporary name and renamed when complete. Nothing is
written before all checks pass: an existing output (a VTP file included, with or
without ``vtp``) is replaced only with ``force=True``, and an output path that is an
input file is refused. A forced run without ``vtp`` removes the VTP files of the
result it replaces (they would describe another result).

:func:`read_outputs` reads a folder back into the arrays of :func:`compact_skeleton`
and :func:`surface_export`: the in-memory result and a folder on disk give the same
keys (property names such as ``e:cos_phi`` for properties, plus ``V``, ``F``,
``edges`` and ``surface_vertex``).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from voroskel.errors import InputError, OutputError
from voroskel.mesh import properties as prop
from voroskel.mesh.properties import SIDES
from voroskel.mesh.read import read_ply_elements
from voroskel.mesh.repair import MeshReport
from voroskel.mesh.vtk_xml import edge_cells, polyline_cells, triangle_cells, write_vtp
from voroskel.mesh.write import read_polylines_obj, write_json, write_ply, write_polylines_obj
from voroskel.result import Result, SkeletonResult, StoredResult, read_only

#: The files :func:`write_cloud_outputs` writes for a point cloud, ``summary.json`` last.
CLOUD_FILES = ("points.ply", "ridges.obj", "ravines.obj", "ridges.ply", "ravines.ply",
               "ridge_lines.ply", "ridge_lines.obj", "ravine_lines.ply", "ravine_lines.obj",
               "inner_poles.ply", "outer_poles.ply", "summary.json")
#: The files of a point cloud's reconstruction, written besides when it was made
#: (``--reconstruct``, or the labels of its surface).
CLOUD_SURFACE_FILES = ("surface.ply", "inner_skeleton.ply", "outer_skeleton.ply")
OUTPUT_FILES = ("surface.ply", "inner_skeleton.ply", "outer_skeleton.ply",
                "ridges.obj", "ravines.obj", "ridges.ply", "ravines.ply",
                "ridge_lines.ply", "ridge_lines.obj", "ravine_lines.ply", "ravine_lines.obj",
                "lines_surface.ply", "summary.json")
#: The VTK XML PolyData files written besides with ``vtp=True`` (``--vtp``).
VTP_FILES = ("surface.vtp", "inner_skeleton.vtp", "outer_skeleton.vtp", "ridges.vtp",
             "ravines.vtp")
#: Threads writing the output files at once.
WRITERS = 2


def _role(name: str) -> str:
    """The key of an output file in ``summary.json``'s ``outputs`` (``ridges_ply``,
    ``surface_vtp``, ...)."""
    stem, suffix = name.split(".")
    if suffix == "vtp":
        return f"{stem}_vtp"
    if stem in ("ridge_lines", "ravine_lines"):
        return f"{stem}_{suffix}"
    return f"{stem}_ply" if stem in ("ridges", "ravines") and suffix == "ply" else stem


def output_files(vtp: bool = False) -> tuple[str, ...]:
    """The files one result writes, ``summary.json`` last (written and moved into
    place last: a folder holding it holds the whole result)."""
    return (*OUTPUT_FILES[:-1], *(VTP_FILES if vtp else ()), OUTPUT_FILES[-1])
#: Edge properties of a skeletal mesh, in the order of the ``skeletal_edge`` element.
SKELETON_EDGE_PROPERTIES = (prop.E_COS_PHI, prop.E_STRONG, prop.E_WEAK, prop.E_HYSTERESIS,
                            prop.E_KEPT)


def _ply_name(name: str) -> str:
    """PLY column of a property: its name without the ``e:`` / ``v:`` prefix."""
    return name.split(":", 1)[1]


def surface_export(result: Result) -> dict[str, np.ndarray]:
    """The surface's arrays as ``surface.ply`` holds them.

    Returns
    -------
    dict
        ``V``, ``F``, ``edges`` (OpenMesh order), ``v:normal``, ``v:radius_inner``,
        ``v:radius_outer`` (NaN where undefined), ``e:ridge``, ``e:ravine``, and for the
        robust method ``v:feature_strength``.
    """
    keys = (prop.V_NORMAL, prop.V_RADIUS_INNER, prop.V_RADIUS_OUTER, prop.E_RIDGE,
            prop.E_RAVINE)
    out = {"V": result.vertices, "F": result.faces, "edges": result.edges,
           **{k: result.array(k) for k in keys}}
    if prop.V_FEATURE_STRENGTH in result.arrays:
        out[prop.V_FEATURE_STRENGTH] = result.array(prop.V_FEATURE_STRENGTH)
    return out


def compact_skeleton(result: Result, side: str) -> dict[str, np.ndarray]:
    """One skeletal mesh without its undefined poles, as ``<side>_skeleton.ply`` holds it.

    Parameters
    ----------
    result : Result
    side : {'inner', 'outer'}

    Returns
    -------
    dict
        ``V`` (k, 3) the defined poles (smoothed); ``F`` the valid triangles in those
        indices; ``surface_vertex`` (k,) the surface vertex of each; ``v:distance``;
        ``f:normal`` of the valid triangles; ``edges`` (j, 2) the skeletal edges that
        have a cos phi, in compact indices, with their ``e:cos_phi``, ``e:strong``,
        ``e:weak``, ``e:hysteresis`` and ``e:kept``.
    """
    sk = result.skeleton(side)
    valid_v = sk.array(prop.V_VALID)
    valid_f = sk.array(prop.F_VALID)
    remap = np.full(len(sk.points), -1, dtype=np.int64)
    remap[valid_v] = np.arange(int(valid_v.sum()))
    has = np.isfinite(sk.array(prop.E_COS_PHI))
    return {
        "V": sk.points[valid_v],
        "F": remap[sk.faces[valid_f]],
        "surface_vertex": np.flatnonzero(valid_v),
        prop.V_DISTANCE: sk.array(prop.V_DISTANCE)[valid_v],
        prop.F_NORMAL: sk.array(prop.F_NORMAL)[valid_f],
        "edges": remap[result.edges[has]],
        **{k: sk.array(k)[has] for k in SKELETON_EDGE_PROPERTIES},
    }


def check_output_dir(
    outdir: str | os.PathLike[str], force: bool = False, inputs: tuple[Any, ...] = (),
    files: tuple[str, ...] | None = None,
) -> Path:
    """Refuse an output folder that cannot be made, holds outputs (unless ``force``) or an input.

    Raises
    ------
    OutputError
        If ``outdir`` or a folder above it is a file, it cannot be created or written
        to, its outputs exist and ``force`` is False, or an output is an input file.
        The VTP files count as outputs whether this run writes them or not (a forced
        run without them removes them). ``files``: the names that count as outputs
        instead (:func:`write_cloud_outputs`).
    """
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a folder")
    # the nearest folder that exists must be a writable folder for ours to be made
    above = out
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():
        raise OutputError(f"{out}: cannot be created, {above} is a file, not a folder")
    try:  # a real test: permissions alone do not tell (root, /proc, read-only mounts)
        os.rmdir(tempfile.mkdtemp(prefix=".voroskel-check-", dir=above))
    except OSError as exc:
        raise OutputError(f"{out}: cannot be created: no folder can be made in {above} "
                          f"({exc.strerror or exc})") from None
    targets = [out / name for name in (output_files(vtp=True) if files is None else files)]
    for inp in inputs:
        if isinstance(inp, (str, os.PathLike)) and Path(inp).exists():
            for t in targets:
                if t.exists() and os.path.samefile(t, inp):
                    raise OutputError(f"{t}: refusing to overwrite the input file")
    existing = [t.name for t in targets if t.exists()]
    if existing and not force:
        raise OutputError(
            f"{out}: already holds {', '.join(existing)}; use --force to replace them"
        )
    return out


def meshes_beside(outdir: str | os.PathLike[str]) -> list[Path]:
    """The mesh files (by suffix, :data:`voroskel.mesh.read.SUPPORTED_SUFFIXES`) that an
    output folder already holds, other than voroskel's own outputs, sorted."""
    from voroskel.mesh.read import SUPPORTED_SUFFIXES

    out = Path(outdir)
    if not out.is_dir():
        return []
    own = output_files(vtp=True)
    return sorted(p for p in out.iterdir() if p.is_file() and p.name not in own
                  and p.suffix.lower() in SUPPORTED_SUFFIXES)


def write_outputs(
    result: Result, outdir: str | os.PathLike[str], force: bool = False,
    inputs: tuple[Any, ...] = (), vtp: bool = False,
) -> dict[str, Path]:
    """Write the surface, both skeletal meshes, the polylines and the summary.

    Parameters
    ----------
    result : Result
    outdir : path-like
        Created if missing.
    force : bool
        Replace existing outputs.
    inputs : tuple
        Input paths that must never be overwritten.
    vtp : bool
        Also write :data:`VTP_FILES`, VTK XML PolyData for ParaView (see the module
        docstring).

    Returns
    -------
    dict
        File role (``surface``, ``inner_skeleton``, ``surface_vtp``, ...) to path, as
        ``summary.json`` lists them under ``outputs``.

    Raises
    ------
    OutputError
        If outputs exist and ``force`` is False, an output would overwrite an input,
        or the folder cannot be made or written to (nothing is left half written).
    """
    out = check_output_dir(outdir, force, inputs)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the output folder "
                          f"({exc.strerror or exc})") from None
    # VTP files of the result being replaced (force) would outlive it
    staged = _staged(out, lambda stage: _write_files(result, stage, out, vtp),
                     () if vtp else VTP_FILES)
    return {k: out / p.name for k, p in staged.items()}


def _staged(out: Path, write: Any, stale: tuple[str, ...]) -> dict[str, Path]:
    """Run ``write(stage)`` (returning role to staged path, ``summary.json`` last) on a
    hidden folder in ``out``, then move its files into place and remove the ``stale``
    files of a replaced result just before the summary.

    Raises
    ------
    OutputError
        If a file cannot be written or moved (the staged files are removed).
    """
    # Write everything into a hidden folder beside the outputs and move the files into
    # place only when all are complete: an interrupted run leaves no partial set of
    # outputs (and, with force, the previous set as it was).
    try:
        stage = Path(tempfile.mkdtemp(prefix=".voroskel-", dir=out))
        try:
            staged = write(stage)
            for p in staged.values():
                if p.name == OUTPUT_FILES[-1]:
                    for name in stale:
                        if (out / name).exists():
                            os.unlink(out / name)
                os.replace(p, out / p.name)  # summary.json last
        finally:
            shutil.rmtree(stage, ignore_errors=True)
    except OSError as exc:  # a full disk, a folder made read-only meanwhile, ...
        raise OutputError(f"{out}: the outputs could not be written "
                          f"({exc.strerror or exc})") from None
    return staged


def write_cloud_outputs(
    cloud: Any, outdir: str | os.PathLike[str], force: bool = False,
    inputs: tuple[Any, ...] = (),
) -> dict[str, Path]:
    """Write the outputs of a point cloud (:data:`CLOUD_FILES`), staged like
    :func:`write_outputs`.

    =====================  ================================================================
    ``points.ply``         every input point in input order; vertex properties ``ridge``,
                           ``ravine`` (uchar 0/1), ``feature_strength`` (float; 0 off the
                           reconstruction), ``nx ny nz`` (float: the estimated outward
                           normal, 0 where the point has no pole vector)
    ``ridges.obj``         ridge polylines and feature edges as for a mesh; their vertices
    ``ridges.ply``         are input points
    ``ravines.obj``        the same for the ravines
    ``ravines.ply``
    ``ridge_lines.ply``    the same polylines in the curve files of a mesh
    ``ridge_lines.obj``    (:mod:`voroskel.lines.io`), each with its strength; ``face`` is
    ``ravine_lines.ply``   -1 (the points are input points, on no surface)
    ``ravine_lines.obj``
    ``inner_poles.ply``    the poles with ``radius`` and ``index`` (the input row;
    ``outer_poles.ply``    :func:`voroskel.points.orient.write_pole_clouds`)
    ``summary.json``       :meth:`voroskel.cloud.CloudResult.summary`, ``input_kind`` and
                           the ``outputs``
    =====================  ================================================================

    With a reconstruction (:data:`CLOUD_SURFACE_FILES`):

    ========================  =============================================================
    ``surface.ply``           the Cocone reconstruction as the mesh pipeline processed it,
                              written as for a mesh, plus ``index`` (the input row of each
                              vertex); the bare Cocone triangles when the pipeline did not
                              run
    ``inner_skeleton.ply``    the paper's skeletal meshes of the reconstruction, as for a
    ``outer_skeleton.ply``    mesh (when the mesh pipeline ran)
    ========================  =============================================================

    The ``ridges.ply`` edges are consecutive points of the polylines, or with the
    surface's labels the ridge edges of the reconstruction.

    Parameters
    ----------
    cloud : voroskel.cloud.CloudResult
    outdir : path-like
    force : bool
        Replace existing outputs (of a cloud or a mesh: the skeleton and VTP files of a
        replaced mesh result are removed).
    inputs : tuple
        Input paths that must never be overwritten.

    Returns
    -------
    dict
        File role (``points``, ``ridges``, ``ridges_ply``, ``inner_poles``, ...) to path.

    Raises
    ------
    OutputError
        As :func:`write_outputs`.
    """
    every = tuple(dict.fromkeys((*CLOUD_FILES, *CLOUD_SURFACE_FILES,
                                 *output_files(vtp=True))))
    out = check_output_dir(outdir, force, inputs, files=every)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the output folder "
                          f"({exc.strerror or exc})") from None
    written = cloud_files(cloud)
    stale = tuple(n for n in every if n not in written)
    staged = _staged(out, lambda stage: _write_cloud_files(cloud, stage, out), stale)
    return {k: out / p.name for k, p in staged.items()}


def cloud_files(cloud: Any) -> tuple[str, ...]:
    """The files :func:`write_cloud_outputs` writes for ``cloud`` (summary last)."""
    surface: tuple[str, ...] = ()
    if cloud.result is not None:
        surface = CLOUD_SURFACE_FILES
    elif len(cloud.faces):
        surface = CLOUD_SURFACE_FILES[:1]
    return (*CLOUD_FILES[:-1], *surface, CLOUD_FILES[-1])


def _write_cloud_files(cloud: Any, stage: Path, out: Path) -> dict[str, Path]:
    """Write :func:`cloud_files` into ``stage``; the summary names their places in ``out``."""
    from voroskel.points.orient import write_pole_clouds

    paths = {_role(name): stage / name for name in cloud_files(cloud)}
    summary = cloud.summary()
    comments = [f"voroskel {summary['voroskel_version']}", "point cloud"]
    P, N = cloud.points, cloud.normals.astype(np.float32)
    write_ply(paths["points"], P,
              vertex_data={"ridge": cloud.ridge.astype(np.uint8),
                           "ravine": cloud.ravine.astype(np.uint8),
                           "feature_strength": cloud.feature_strength.astype(np.float32),
                           "nx": N[:, 0], "ny": N[:, 1], "nz": N[:, 2]},
              comments=[*comments, "every input point in input order"])
    result = cloud.result
    row = cloud.cloud.index[cloud.vertex_point]  # input row of each surface vertex
    from_surface = cloud.creases is None
    for kind, key in (("ridges", prop.E_RIDGE), ("ravines", prop.E_RAVINE)):
        chains = getattr(cloud, kind)
        write_polylines_obj(paths[kind], P, chains, kind)
        if from_surface:
            e = (row[result.edges[result.array(key)]] if result is not None
                 else np.zeros((0, 2), dtype=np.int64))
        else:  # the polylines' own steps, each once
            e = np.concatenate([np.zeros((0, 2), dtype=np.int64)]
                               + [np.stack([c[:-1], c[1:]], 1) for c in chains])
            e = np.unique(np.sort(e, axis=1), axis=0)
        used, local = np.unique(e, return_inverse=True)
        write_ply(paths[f"{kind}_ply"], P[used], None, edges=local.reshape(-1, 2),
                  edge_element="edge", comments=[*comments, f"{kind}: feature edges"])
    from voroskel.lines.io import write_lines_obj, write_lines_ply

    for kind, lines in (("ridge", cloud.ridge_lines), ("ravine", cloud.ravine_lines)):
        c = [*comments, f"{kind} curves through the input points"]
        write_lines_ply(paths[f"{kind}_lines_ply"], lines, c)
        write_lines_obj(paths[f"{kind}_lines_obj"], lines, f"{kind}s", c)
    poles = write_pole_clouds(stage, cloud.oriented)
    if result is not None:
        _write_surface_ply(paths["surface"], surface_export(result),
                           [*comments, "Cocone reconstruction"],
                           extra={"index": row.astype(np.int32)})
        for side in ("inner", "outer"):
            _write_skeleton_ply(paths[f"{side}_skeleton"], result, side,
                                [*comments, "of the Cocone reconstruction"])
    elif "surface" in paths:  # the pipeline did not run: the bare triangles
        X, n = cloud.cloud.points, cloud.oriented.normals
        write_ply(paths["surface"], X, cloud.faces,
                  vertex_data={"nx": n[:, 0], "ny": n[:, 1], "nz": n[:, 2],
                               "index": cloud.cloud.index.astype(np.int32)},
                  comments=[*comments, "Cocone reconstruction (the mesh pipeline did not "
                            "run on it)"])
    summary["counts"]["inner_poles"] = poles["inner"]
    summary["counts"]["outer_poles"] = poles["outer"]
    summary["outputs"] = {k: str(out / v.name) for k, v in paths.items()}
    write_json(paths["summary"], summary)
    return paths


def _write_files(result: Result, stage: Path, out: Path, vtp: bool = False
                 ) -> dict[str, Path]:
    """Write every output file into ``stage``; the summary names their places in ``out``.

    The files are independent, and numpy and file writes release the GIL: they are
    written by :data:`WRITERS` threads, the largest first (a fresh page-cache page is
    as costly to fault in as a fresh array page, and the faults of two threads overlap).
    """
    paths = {_role(name): stage / name for name in output_files(vtp)}
    surf = surface_export(result)
    summary = result.summary()
    comments = [f"voroskel {summary['voroskel_version']}"]

    def surface() -> None:
        rounds = int(result.stats.get("subdivision_rounds", 0))
        _write_surface_ply(paths["surface"], surf, [
            *comments, f"surface: the repaired input after {rounds} Loop subdivision "
            "round(s), the skeletons' surface"])

    def skeleton(side: str) -> None:
        _write_skeleton_ply(paths[f"{side}_skeleton"], result, side, comments)

    def feature_lines() -> None:
        for kind, key in (("ridges", prop.E_RIDGE), ("ravines", prop.E_RAVINE)):
            write_polylines_obj(paths[kind], surf["V"], getattr(result, kind), kind)
            e = surf["edges"][surf[key]]
            used, local = np.unique(e, return_inverse=True)
            write_ply(paths[f"{kind}_ply"], surf["V"][used], None,
                      edges=local.reshape(-1, 2), edge_element="edge",
                      comments=[*comments, f"{kind}: feature edges"])

    def curves() -> None:
        _write_curves(result, paths, comments)

    jobs = [lambda: skeleton("inner"), lambda: skeleton("outer"), surface, feature_lines,
            curves]
    if vtp:
        jobs += [lambda: _write_vtp_files(result, surf, paths, comments[0])]
    with ThreadPoolExecutor(WRITERS) as pool:
        for done in [pool.submit(job) for job in jobs]:
            done.result()  # the first error, after every writer has stopped
    summary["outputs"] = {k: str(out / v.name) for k, v in paths.items()}
    write_json(paths["summary"], summary)
    return paths


def _write_curves(result: Result, paths: dict[str, Path], comments: list[str]) -> None:
    """The ``*_lines`` files and ``lines_surface.ply`` (see the module docstring)."""
    from voroskel.lines.io import write_lines_obj, write_lines_ply

    where = ("the repaired, outward-oriented input mesh (the robust detectors' surface)"
             if result.lines_on == "input" else "the processed surface of surface.ply")
    for kind, lines in (("ridge", result.ridge_lines), ("ravine", result.ravine_lines)):
        c = [*comments, f"{kind} curves on {where}"]
        write_lines_ply(paths[f"{kind}_lines_ply"], lines, c)
        write_lines_obj(paths[f"{kind}_lines_obj"], lines, f"{kind}s", c)
    V = result.line_vertices if result.line_vertices is not None else result.vertices
    F = result.line_faces if result.line_faces is not None else result.faces
    write_ply(paths["lines_surface"], V, F, comments=[*comments, f"surface: {where}"])


def _write_skeleton_ply(path: Path, result: Result, side: str, comments: list[str]) -> None:
    """Write ``inner_skeleton.ply`` or ``outer_skeleton.ply`` of ``result``."""
    a = compact_skeleton(result, side)
    write_ply(path, a["V"], a["F"],
              vertex_data={"surface_vertex": a["surface_vertex"],
                           "distance": a[prop.V_DISTANCE]},
              edges=a["edges"], edge_element="skeletal_edge",
              edge_data={_ply_name(k): a[k] for k in SKELETON_EDGE_PROPERTIES},
              comments=[*comments, f"{side} skeletal mesh"])


def _write_surface_ply(path: Path, surf: dict[str, np.ndarray], comments: list[str],
                       extra: dict[str, np.ndarray] | None = None) -> None:
    """Write ``surface.ply`` from the arrays of :func:`surface_export` (``extra``: more
    vertex properties, after the others)."""
    normals = surf[prop.V_NORMAL]
    write_ply(path, surf["V"], surf["F"],
              vertex_data={"nx": normals[:, 0], "ny": normals[:, 1], "nz": normals[:, 2],
                           **{_ply_name(k): np.nan_to_num(surf[k], nan=-1.0)
                              for k in (prop.V_RADIUS_INNER, prop.V_RADIUS_OUTER)},
                           **({_ply_name(prop.V_FEATURE_STRENGTH):
                               surf[prop.V_FEATURE_STRENGTH]}
                              if prop.V_FEATURE_STRENGTH in surf else {}),
                           **(extra or {})},
              edges=surf["edges"], edge_element="mesh_edge",
              edge_data={_ply_name(k): surf[k] for k in (prop.E_RIDGE, prop.E_RAVINE)},
              comments=[*comments, "radius -1: pole undefined"])


def _write_vtp_files(result: Result, surf: dict[str, np.ndarray], paths: dict[str, Path],
                     comment: str) -> None:
    """Write :data:`VTP_FILES` to their ``paths`` (see the module docstring)."""
    point_data = {"Normals": surf[prop.V_NORMAL],
                  # NaN kept: ParaView leaves it out of the colour range
                  **{_ply_name(k): surf[k] for k in (prop.V_RADIUS_INNER, prop.V_RADIUS_OUTER,
                                                     prop.V_FEATURE_STRENGTH) if k in surf}}
    write_vtp(paths["surface_vtp"], surf["V"], polys=triangle_cells(surf["F"]),
              point_data=point_data, normals="Normals", comment=f"{comment} surface")
    for code, kind in enumerate(("ridges", "ravines"), start=1):
        lines = getattr(result, kind)
        conn, ends = polyline_cells(lines)
        # the vertices the polylines use, once each: chains meeting at a junction share it
        used, local = np.unique(conn, return_inverse=True)
        write_vtp(paths[f"{kind}_vtp"], surf["V"][used], lines=(local, ends),
                  point_data={"surface_vertex": used},
                  cell_data={"polyline_id": np.arange(len(lines), dtype=np.int64),
                             "kind": np.full(len(lines), code, dtype=np.uint8)},
                  comment=f"{comment} {kind}: kind {code}")
    for side in SIDES:
        a = compact_skeleton(result, side)
        kept = a["edges"][a[prop.E_KEPT]]
        write_vtp(paths[f"{side}_skeleton_vtp"], a["V"], polys=triangle_cells(a["F"]),
                  lines=edge_cells(kept),
                  point_data={"distance": a[prop.V_DISTANCE],
                              "surface_vertex": a["surface_vertex"]},
                  cell_data={"kept_edge": np.repeat(np.array([1, 0], dtype=np.uint8),
                                                    [len(kept), len(a["F"])])},
                  comment=f"{comment} {side} skeletal mesh; lines: kept sharp edges")


def read_outputs(outdir: str | os.PathLike[str]) -> StoredResult:
    """Read back a folder written by :func:`write_outputs`.

    Returns
    -------
    StoredResult
        Read-only, with the accessors of :class:`voroskel.result.Result`
        (``vertices``, ``faces``, ``edges``, ``array(name)``, ``skeleton(side)``,
        ``ridges``, ``ravines``, ``params``, ``warnings``, ``summary()``, ``mesh``), and
        the keys of the dict earlier versions returned: ``surface`` (the keys of
        :func:`surface_export`), ``inner`` / ``outer`` (the keys of
        :func:`compact_skeleton` except ``f:normal``, not written), ``ridges`` /
        ``ravines`` (polylines as surface vertex indices), ``summary`` (the JSON).

    Raises
    ------
    InputError
        If the folder does not hold a complete voroskel result.
    """
    try:
        files = _read_outputs(Path(outdir))
        return _stored_result(files, str(outdir))
    except (OSError, KeyError, ValueError, IndexError, TypeError) as exc:
        raise InputError(f"{outdir}: not a complete folder written by voroskel extract "
                         f"({type(exc).__name__}: {exc})") from None


def _stored_result(files: dict[str, Any], folder: str) -> StoredResult:
    """The :class:`StoredResult` of what :func:`_read_outputs` read."""
    from voroskel.mesh.topology import edge_topology
    from voroskel.params import Params

    summary = files.pop("summary")
    s = files["surface"]
    V, F, edges = s["V"], s["F"], s["edges"]
    n, nf, ne = len(V), len(F), len(edges)
    edge_faces = edge_topology(F, n).edge_faces if nf else np.zeros((0, 2), np.int64)
    # faces and edges of the skeletons back to the surface's indices, by their vertices
    face_key = _keys(np.sort(F, axis=1), n)
    edge_key = _keys(np.sort(edges, axis=1), n)
    sides = {}
    for side in SIDES:
        k = files[side]
        sv = k["surface_vertex"]
        points = np.full((n, 3), np.nan)
        points[sv] = k["V"]
        valid = np.zeros(n, dtype=bool)
        valid[sv] = True
        distance = np.full(n, np.nan)
        distance[sv] = k[prop.V_DISTANCE]
        valid_f = np.zeros(nf, dtype=bool)
        valid_f[_find(face_key, _keys(np.sort(sv[k["F"]], axis=1), n))] = True
        at = _find(edge_key, _keys(np.sort(sv[k["edges"]], axis=1), n))
        arrays = {prop.V_VALID: valid, prop.V_DISTANCE: distance, prop.F_VALID: valid_f}
        for name in SKELETON_EDGE_PROPERTIES:
            full = (np.full(ne, np.nan) if name == prop.E_COS_PHI
                    else np.zeros(ne, dtype=bool))
            full[at] = k[name]
            arrays[name] = full
        info = summary.get(side, {})
        sides[side] = SkeletonResult(
            side=side, points=read_only(points), faces=F,
            thresholds={a: (np.nan if b is None else b)
                        for a, b in info.get("thresholds", {}).items()},
            counts=dict(info.get("counts", {})),
            arrays={a: read_only(b) for a, b in arrays.items()})
    mesh = dict(summary.get("mesh", {}))
    names = {f.name for f in dataclasses.fields(MeshReport)}
    report = MeshReport(**{a: b for a, b in mesh.items() if a in names})
    report.warnings = list(summary.get("warnings", []))
    stats = {a: b for a, b in mesh.items() if a not in names}
    stats["input"] = summary.get("input")
    for arr in (V, F, edges, edge_faces):
        read_only(arr)
    # the curves are attributes, not keys of the dict of earlier versions
    curves = {k: files.pop(k) for k in ("ridge_lines", "ravine_lines", "lines_surface")
              if k in files}
    return StoredResult(
        vertices=V, faces=F, edges=edges, edge_faces=edge_faces,
        inner=sides["inner"], outer=sides["outer"],
        ridges=[read_only(p) for p in files["ridges"]],
        ravines=[read_only(p) for p in files["ravines"]],
        params=Params.from_dict(summary.get("params", {})), report=report, stats=stats,
        timings=dict(summary.get("timings_s", {})),
        arrays={a: read_only(np.array(s[a])) for a in
                (prop.V_NORMAL, prop.V_RADIUS_INNER, prop.V_RADIUS_OUTER, prop.E_RIDGE,
                 prop.E_RAVINE, prop.V_FEATURE_STRENGTH) if a in s},
        folder=folder, stored=summary, files=files,
        ridge_lines=curves.get("ridge_lines", []), ravine_lines=curves.get("ravine_lines", []),
        line_vertices=read_only(curves["lines_surface"][0]) if "lines_surface" in curves
        else None,
        line_faces=read_only(curves["lines_surface"][1]) if "lines_surface" in curves
        else None)


def _keys(pairs: np.ndarray, n: int) -> np.ndarray:
    """One integer per sorted row of vertex indices (rows of 2 or 3, ``n`` vertices)."""
    key = np.zeros(len(pairs), dtype=np.int64)
    for c in range(pairs.shape[1]):
        key = key * n + pairs[:, c]
    return key


def _find(keys: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Index in ``keys`` (unique) of every ``wanted`` key.

    Raises
    ------
    ValueError
        If one is missing (the files do not belong together).
    """
    order = np.argsort(keys, kind="stable")
    pos = np.searchsorted(keys[order], wanted)
    pos = np.minimum(pos, max(len(keys) - 1, 0))
    if len(wanted) and (not len(keys) or (keys[order][pos] != wanted).any()):
        raise ValueError("a skeleton's triangles or edges are not the surface's")
    return order[pos]


def _read_outputs(out: Path) -> dict[str, Any]:
    import json

    from scipy.spatial import cKDTree

    el = read_ply_elements(out / "surface.ply")
    v, e = el["vertex"], el["mesh_edge"]
    V = np.stack([v["x"], v["y"], v["z"]], axis=1)

    def undefined_as_nan(r: np.ndarray) -> np.ndarray:
        return np.where(r == -1, np.nan, r)

    res: dict[str, Any] = {"surface": {
        "V": V, "F": np.asarray(el["face"]["vertex_indices"], dtype=np.int64).reshape(-1, 3),
        "edges": np.stack([e["vertex1"], e["vertex2"]], axis=1).astype(np.int64),
        prop.V_NORMAL: np.stack([v["nx"], v["ny"], v["nz"]], axis=1),
        **{k: undefined_as_nan(v[_ply_name(k)])
           for k in (prop.V_RADIUS_INNER, prop.V_RADIUS_OUTER)},
        **{k: e[_ply_name(k)].astype(bool) for k in (prop.E_RIDGE, prop.E_RAVINE)},
    }}
    if _ply_name(prop.V_FEATURE_STRENGTH) in v:  # robust results
        res["surface"][prop.V_FEATURE_STRENGTH] = np.asarray(
            v[_ply_name(prop.V_FEATURE_STRENGTH)], dtype=np.float64)
    if (out / "ridge_lines.ply").is_file():  # 0.5 and later: the curves and their surface
        from voroskel.lines.io import read_lines_ply

        for kind in ("ridge", "ravine"):
            res[f"{kind}_lines"] = read_lines_ply(out / f"{kind}_lines.ply", kind)
        ls = read_ply_elements(out / "lines_surface.ply")
        res["lines_surface"] = (
            np.stack([ls["vertex"][c] for c in ("x", "y", "z")], axis=1),
            np.asarray(ls["face"]["vertex_indices"], dtype=np.int64).reshape(-1, 3))
    for side in SIDES:
        el = read_ply_elements(out / f"{side}_skeleton.ply")
        v, e = el["vertex"], el["skeletal_edge"]
        res[side] = {
            "V": np.stack([v["x"], v["y"], v["z"]], axis=1),
            "F": np.asarray(el["face"]["vertex_indices"], dtype=np.int64).reshape(-1, 3),
            "surface_vertex": v["surface_vertex"].astype(np.int64),
            prop.V_DISTANCE: v["distance"],
            "edges": np.stack([e["vertex1"], e["vertex2"]], axis=1).astype(np.int64),
            prop.E_COS_PHI: e["cos_phi"],
            **{k: e[_ply_name(k)].astype(bool) for k in SKELETON_EDGE_PROPERTIES[1:]},
        }
    tree = cKDTree(V)
    for kind in ("ridges", "ravines"):
        W, lines = read_polylines_obj(out / f"{kind}.obj")
        idx = tree.query(W)[1] if len(W) else np.zeros(0, dtype=np.int64)
        res[kind] = [idx[p] for p in lines]
    res["summary"] = json.loads((out / "summary.json").read_text())
    return res
