"""Writing a :class:`~voroskel.pipeline.Result` to a folder of standard files.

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
``ridges.obj``             ridge polylines (OBJ ``l`` lines)
``ravines.obj``            ravine polylines
``summary.json``           counts, every threshold used, warnings, timings per stage
=========================  ==============================================================

The edge elements are not named ``edge``: trimesh refuses an ``edge`` element with
extra properties, while every reader skips an element it does not know (trimesh keeps
it in ``mesh.metadata["_ply_raw"]``).

Every file is written under a temporary name and renamed when complete. Nothing is
written before all checks pass: an existing output is replaced only with
``force=True``, and an output path that is an input file is refused.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from voroskel import properties as prop
from voroskel.errors import OutputError
from voroskel.io import read_ply_elements, write_json, write_ply, write_polylines_obj

OUTPUT_FILES = ("surface.ply", "inner_skeleton.ply", "outer_skeleton.ply",
                "ridges.obj", "ravines.obj", "summary.json")


def _skeleton_arrays(result: Any, side: str) -> dict[str, np.ndarray]:
    """Compacted arrays of one skeletal mesh: valid vertices, valid faces, edges."""
    sk = result.inner if side == "inner" else result.outer
    X = sk.points
    valid_v = sk.array(prop.V_VALID)
    valid_f = sk.array(prop.F_VALID)
    remap = np.full(len(X), -1, dtype=np.int64)
    remap[valid_v] = np.arange(int(valid_v.sum()))
    F = sk.faces[valid_f]
    ev = result.mesh.ev_indices()
    cos = sk.array(prop.E_COS_PHI)
    has = np.isfinite(cos)
    return {
        "V": X[valid_v],
        "F": remap[F],
        "surface_vertex": np.flatnonzero(valid_v).astype(np.int32),
        "distance": sk.array(prop.V_DISTANCE)[valid_v],
        "edges": remap[ev[has]],
        "cos_phi": cos[has],
        "strong": sk.array(prop.E_STRONG)[has],
        "weak": sk.array(prop.E_WEAK)[has],
        "hysteresis": sk.array(prop.E_HYSTERESIS)[has],
        "kept": sk.array(prop.E_KEPT)[has],
    }


def skeleton_arrays(result: Any, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(V, F, surface_vertex)`` of a skeletal mesh without its undefined poles.

    Parameters
    ----------
    result : Result
    side : {'inner', 'outer'}

    Returns
    -------
    V : (k, 3) float array
    F : (f, 3) int array
    surface_vertex : (k,) int array
        The surface vertex of each skeletal vertex.
    """
    a = _skeleton_arrays(result, side)
    return a["V"], a["F"], a["surface_vertex"]


def check_output_dir(
    outdir: str | os.PathLike[str], force: bool = False, inputs: tuple[Any, ...] = ()
) -> Path:
    """Refuse an output folder whose files exist (unless ``force``) or include an input."""
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a folder")
    targets = [out / name for name in OUTPUT_FILES]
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


def write_outputs(
    result: Any, outdir: str | os.PathLike[str], force: bool = False,
    inputs: tuple[Any, ...] = (),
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

    Returns
    -------
    dict
        File role (``surface``, ``inner_skeleton``, ...) to path.

    Raises
    ------
    OutputError
        If outputs exist and ``force`` is False, or an output would overwrite an input.
    """
    out = check_output_dir(outdir, force, inputs)
    out.mkdir(parents=True, exist_ok=True)
    # Write everything into a hidden folder beside the outputs and move the files into
    # place only when all are complete: an interrupted run leaves no partial set of
    # outputs (and, with force, the previous set as it was).
    stage = Path(tempfile.mkdtemp(prefix=".voroskel-", dir=out))
    try:
        staged = _write_files(result, stage, out)
        for p in staged.values():
            os.replace(p, out / p.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {k: out / p.name for k, p in staged.items()}


def _write_files(result: Any, stage: Path, out: Path) -> dict[str, Path]:
    """Write every output file into ``stage``; the summary names their places in ``out``."""
    s = result.mesh
    V = np.array(s.points())
    F = s.fv_indices()
    ev = s.ev_indices()
    paths = {name.split(".")[0]: stage / name for name in OUTPUT_FILES}
    normals = result.array(prop.V_NORMAL)
    r_in = np.nan_to_num(result.array(prop.V_RADIUS_INNER), nan=-1.0)
    r_out = np.nan_to_num(result.array(prop.V_RADIUS_OUTER), nan=-1.0)
    summary = result.summary()
    comments = [f"voroskel {summary['voroskel_version']}"]
    write_ply(paths["surface"], V, F,
              vertex_data={"nx": normals[:, 0], "ny": normals[:, 1], "nz": normals[:, 2],
                           "radius_inner": r_in, "radius_outer": r_out},
              edges=ev, edge_element="mesh_edge",
              edge_data={"ridge": result.array(prop.E_RIDGE),
                         "ravine": result.array(prop.E_RAVINE)},
              comments=[*comments, "radius -1: pole undefined"])
    for side in ("inner", "outer"):
        a = _skeleton_arrays(result, side)
        write_ply(paths[f"{side}_skeleton"], a["V"], a["F"],
                  vertex_data={"surface_vertex": a["surface_vertex"], "distance": a["distance"]},
                  edges=a["edges"], edge_element="skeletal_edge",
                  edge_data={k: a[k] for k in ("cos_phi", "strong", "weak", "hysteresis",
                                               "kept")},
                  comments=[*comments, f"{side} skeletal mesh"])
    write_polylines_obj(paths["ridges"], V, result.ridges, "ridges")
    write_polylines_obj(paths["ravines"], V, result.ravines, "ravines")
    summary["outputs"] = {k: str(out / v.name) for k, v in paths.items()}
    write_json(paths["summary"], summary)
    return paths


def read_polylines_obj(path: str | os.PathLike[str]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Vertices and polylines (0-based index arrays) of an OBJ of ``l`` lines."""
    verts: list[list[float]] = []
    lines: list[np.ndarray] = []
    for row in Path(path).read_text().splitlines():
        w = row.split()
        if w and w[0] == "v":
            verts.append([float(x) for x in w[1:4]])
        elif w and w[0] == "l":
            lines.append(np.array([int(x.split("/")[0]) - 1 for x in w[1:]], dtype=np.int64))
    return np.array(verts, dtype=np.float64).reshape(-1, 3), lines


def read_outputs(outdir: str | os.PathLike[str]) -> dict[str, Any]:
    """Read back a folder written by :func:`write_outputs` (see :func:`_read_outputs`).

    Raises
    ------
    InputError
        If the folder does not hold a complete voroskel result.
    """
    try:
        return _read_outputs(outdir)
    except (OSError, KeyError, ValueError, IndexError) as exc:
        from voroskel.errors import InputError

        raise InputError(f"{outdir}: not a complete folder written by voroskel extract "
                         f"({type(exc).__name__}: {exc})") from None


def _read_outputs(outdir: str | os.PathLike[str]) -> dict[str, Any]:
    """Read back a folder written by :func:`write_outputs`.

    Returns
    -------
    dict
        ``surface``: ``V``, ``F``, ``normals``, ``radius_inner``, ``radius_outer``
        (NaN where undefined), ``edges``, ``ridge``, ``ravine``;
        ``inner`` / ``outer``: ``V``, ``F``, ``surface_vertex``, ``distance``,
        ``edges``, ``cos_phi``, ``strong``, ``weak``, ``hysteresis``, ``kept``;
        ``ridges`` / ``ravines``: polylines as surface vertex indices;
        ``summary``: the JSON summary.
    """
    import json

    from scipy.spatial import cKDTree

    out = Path(outdir)
    el = read_ply_elements(out / "surface.ply")
    v, e = el["vertex"], el["mesh_edge"]
    V = np.stack([v["x"], v["y"], v["z"]], axis=1)

    def undefined_as_nan(r: np.ndarray) -> np.ndarray:
        return np.where(r == -1, np.nan, r)

    res: dict[str, Any] = {"surface": {
        "V": V, "F": np.asarray(el["face"]["vertex_indices"], dtype=np.int64),
        "normals": np.stack([v["nx"], v["ny"], v["nz"]], axis=1),
        "radius_inner": undefined_as_nan(v["radius_inner"]),
        "radius_outer": undefined_as_nan(v["radius_outer"]),
        "edges": np.stack([e["vertex1"], e["vertex2"]], axis=1).astype(np.int64),
        "ridge": e["ridge"].astype(bool), "ravine": e["ravine"].astype(bool),
    }}
    for side in ("inner", "outer"):
        el = read_ply_elements(out / f"{side}_skeleton.ply")
        v, e = el["vertex"], el["skeletal_edge"]
        res[side] = {
            "V": np.stack([v["x"], v["y"], v["z"]], axis=1),
            "F": np.asarray(el["face"]["vertex_indices"], dtype=np.int64).reshape(-1, 3),
            "surface_vertex": v["surface_vertex"].astype(np.int64),
            "distance": v["distance"],
            "edges": np.stack([e["vertex1"], e["vertex2"]], axis=1).astype(np.int64),
            "cos_phi": e["cos_phi"],
            **{k: e[k].astype(bool) for k in ("strong", "weak", "hysteresis", "kept")},
        }
    tree = cKDTree(V)
    for kind in ("ridges", "ravines"):
        W, lines = read_polylines_obj(out / f"{kind}.obj")
        idx = tree.query(W)[1] if len(W) else np.zeros(0, dtype=np.int64)
        res[kind] = [idx[p] for p in lines]
    res["summary"] = json.loads((out / "summary.json").read_text())
    return res
