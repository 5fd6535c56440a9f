"""``voroskel view``: look at a result interactively, or render it off screen.

``voroskel view MESH`` runs the pipeline on MESH (with the usual parameter options)
and ``voroskel view OUTDIR`` reads a folder written by ``voroskel extract``. The window
(pyvista) shows the surface with its ridges (white) and ravines (black); check boxes
toggle the inner and outer skeletal meshes and the two pole clouds, and two sliders set
the strong and weak percentiles of the hysteresis thresholds, recomputing the features
on the spot from the stored cos phi values (the distance filter keeps its T_dist).
``--screenshot FILE`` renders the same scene off screen to an image and exits (an
existing image needs ``--force``); ``--views N`` puts N views turning about the up axis
in one image. The camera faces the model's front (:func:`front_direction`), a legend
names the line colours, and the background (``--background``) is a blue as far from
the white ridges as from the black ravines. Without a display (Linux without X or
Wayland) the window is refused in one line that points to ``--screenshot``.

The lines drawn are the result's feature curves (:func:`folder_curves`: a folder's
``ridge_lines.ply`` and ``ravine_lines.ply``, or ``result.ridge_lines`` /
``result.ravine_lines``) on the curves' own surface (``lines_surface.ply``: for the
robust method the input surface, for the paper's the processed one); the skeletons are
drawn as before. A folder written by voroskel 0.4, without the curve files, shows its
edge chains (``ridges.obj``, ``ravines.obj``) on ``surface.ply``; so do the paper's
lines once the percentiles change (options or sliders: they are recomputed edges).
``--color-lines strength`` colours each curve by its strength (ridges on a warm colour
map, ravines on a cool one, one scalar bar each, in place of the legend) instead of
white ridges and black ravines (``kind``, the default); it needs curves with strengths
(not the paper's, nor those of a folder written before the curve files were). A point
cloud's polylines are coloured the same way by their ``*_lines`` strengths (its points
keep their kinds' colours).

Point clouds (:mod:`voroskel.cloud`): ``voroskel view CLOUD`` runs the cloud path on a
point-cloud file (:func:`voroskel.cloud.is_point_cloud_file`; ``--use-normals`` as for
extract) and ``voroskel view OUTDIR`` reads a folder whose ``summary.json`` says
``input_kind: point cloud``. The scene is the points, ridge points in the ridge colour,
ravine points in the ravine colour and the rest grey, with the ridge and ravine
polylines; ``--poles`` (a check box in the window) adds the inner and outer pole
clouds. The camera, ``--screenshot``, ``--views``, the legend and the background are
the meshes'; the front is the stored convention (a cloud has no faces to find its own).

pyvista is an optional dependency (``pip install '.[viewer]' in the voroskel checkout``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from voroskel.cli.options import add_common_options
from voroskel.errors import InputError, OutputError
from voroskel.mesh import properties as prop
from voroskel.mesh.properties import SIDES
from voroskel.params import PARAM_FIELDS, Params

if TYPE_CHECKING:  # the command line registers `view` without loading the pipeline
    from voroskel.cloud import CloudResult
    from voroskel.lines.polyline import Polyline
    from voroskel.result import Result

RIDGE_COLOR = "white"
RAVINE_COLOR = "black"
#: A steel blue of relative luminance 0.18, where the contrast ratio with white and
#: with black is the same (4.6:1): both line colours stay visible at the silhouettes.
BACKGROUND_COLOR = "#5a7898"
SURFACE_COLOR = "#b8ab99"
INNER_COLOR = "#6fa8dc"
OUTER_COLOR = "#e69138"
#: The points of a cloud that are neither ridge nor ravine points: a mid grey, apart
#: from the white ridges, the black ravines and the blue background.
POINT_COLOR = "#a0a0a0"
#: ``--color-lines``: white ridges and black ravines, or each curve by its strength.
COLOR_LINES = ("kind", "strength")
#: The strength colour maps: warm ridges, cool ravines, so that the kinds stay apart
#: (neither map ends in the background's steel blue nor in the surface's beige).
RIDGE_CMAP = "autumn"
RAVINE_CMAP = "winter"
#: The colour of a curve without a strength (NaN) under ``--color-lines strength``.
NO_STRENGTH_COLOR = POINT_COLOR


@dataclass
class SideData:
    """What the viewer needs of one skeleton, in surface vertex indices.

    Attributes
    ----------
    V, F : arrays
        The compact skeletal mesh (vertices with a pole, valid triangles).
    edges : (k, 2) int array
        Surface vertex pairs of the skeletal edges that have a cos phi.
    cos_phi : (k,) float array
    distance : (n,) float array
        Skeletal vertex to surface vertex distance per surface vertex (NaN: no pole).
    t_dist : float
        The distance threshold of the run (NaN without a distance filter).
    """

    V: np.ndarray
    F: np.ndarray
    edges: np.ndarray
    cos_phi: np.ndarray
    distance: np.ndarray
    t_dist: float


@dataclass
class Curves:
    """The feature curves the viewer draws and the surface they lie on.

    Attributes
    ----------
    ridges, ravines : list of Polyline
        :class:`voroskel.lines.polyline.Polyline`, each with its ``strength`` (NaN when
        unknown); a closed one repeats its first point.
    V, F : arrays or None
        The curves' own surface (``lines_surface.ply``, ``result.line_vertices`` /
        ``result.line_faces``) whose triangles the curves' ``faces`` index; None: the
        viewer's surface (:attr:`ViewData.V`).
    source : {'lines', 'edges'}
        ``'lines'``: the ``*_lines`` curves; ``'edges'``: the edge chains of
        ``ridges.obj`` / ``ravines.obj`` of a folder without them (voroskel 0.4).
    """

    ridges: list[Polyline]
    ravines: list[Polyline]
    V: np.ndarray | None = None
    F: np.ndarray | None = None
    source: str = "lines"

    def strengths(self) -> np.ndarray:
        """The strengths of all curves, ridges first."""
        return np.array([x.strength for x in (*self.ridges, *self.ravines)], dtype=float)


def _read_lines_ply(path: Path, kind: str) -> list[Polyline]:
    """The polylines of a ``*_lines.ply`` (:mod:`voroskel.lines.io`), a closed one with
    its first point repeated at the end (as :class:`Polyline` holds it)."""
    from voroskel.lines.polyline import Polyline
    from voroskel.mesh.read import read_ply_elements

    el = read_ply_elements(path)
    v = el["vertex"]
    P = np.stack([np.asarray(v[c], dtype=np.float64) for c in "xyz"], axis=1)
    line = np.asarray(v["polyline"], dtype=np.int64)
    face = np.asarray(v["face"], dtype=np.int64)
    bary = np.stack([np.asarray(v[f"bary{i}"], dtype=np.float64) for i in range(3)], axis=1)
    strength = np.asarray(v["strength"], dtype=np.float64)
    e = el.get("edge", {})
    first = np.asarray(e.get("vertex1", np.zeros(0)), dtype=np.int64)
    # an open line of k points has k - 1 edges, a closed one also the edge back: k
    edges_of = np.bincount(line[first], minlength=int(line.max()) + 1 if len(line) else 0)
    out = []
    for i in range(int(line.max()) + 1 if len(line) else 0):
        idx = np.flatnonzero(line == i)
        if len(idx) == 0:
            continue
        closed = len(idx) > 2 and edges_of[i] == len(idx)
        if closed:
            idx = np.r_[idx, idx[0]]
        f = face[idx]
        placed = (f >= 0).all()
        out.append(Polyline(points=P[idx], kind=kind, strength=float(strength[idx[0]]),
                            closed=bool(closed), faces=f if placed else None,
                            bary=bary[idx] if placed else None))
    return out


def folder_curves(outdir: str | Path) -> Curves:
    """The curves a result folder draws, with their strengths.

    ``ridge_lines.ply`` and ``ravine_lines.ply`` on ``lines_surface.ply`` (when it is
    there), or, in a folder without them (voroskel 0.4), the edge chains of
    ``ridges.obj`` and ``ravines.obj`` (strength NaN) on ``surface.ply``.

    Raises
    ------
    InputError
        If a file is unreadable.
    """
    from voroskel.lines.polyline import Polyline
    from voroskel.mesh.read import read_ply_elements
    from voroskel.mesh.write import read_polylines_obj

    out = Path(outdir)
    try:
        if all((out / f"{k}_lines.ply").is_file() for k in ("ridge", "ravine")):
            ridges, ravines = (_read_lines_ply(out / f"{k}_lines.ply", k)
                               for k in ("ridge", "ravine"))
            V = F = None
            if (out / "lines_surface.ply").is_file():
                el = read_ply_elements(out / "lines_surface.ply")
                V = np.stack([np.asarray(el["vertex"][c], dtype=np.float64) for c in "xyz"],
                             axis=1)
                F = np.asarray(el["face"]["vertex_indices"], dtype=np.int64).reshape(-1, 3)
            return Curves(ridges, ravines, V, F, "lines")
        chains = {}
        for kind in ("ridge", "ravine"):
            W, lines = read_polylines_obj(out / f"{kind}s.obj")
            chains[kind] = [Polyline(points=W[c], kind=kind,
                                     closed=bool(len(c) > 2 and c[0] == c[-1]))
                            for c in lines if len(c) >= 2]
        return Curves(chains["ridge"], chains["ravine"], source="edges")
    except (OSError, KeyError, ValueError, IndexError) as exc:
        raise InputError(f"{out}: the feature lines cannot be read "
                         f"({type(exc).__name__}: {exc})") from None


def result_curves(result: Result) -> Curves:
    """The curves of an in-memory result: ``ridge_lines`` / ``ravine_lines`` on
    ``line_vertices`` / ``line_faces`` (the processed surface when those are None); a
    result read from a folder: :func:`folder_curves` of its folder."""
    folder = getattr(result, "folder", None)
    if folder is not None and not (result.ridge_lines or result.ravine_lines):
        return folder_curves(folder)
    return Curves(list(result.ridge_lines), list(result.ravine_lines),
                  result.line_vertices, result.line_faces, "lines")


@dataclass
class ViewData:
    """Surface and both skeletons, as arrays."""

    V: np.ndarray
    F: np.ndarray
    normals: np.ndarray
    inner: SideData
    outer: SideData
    strong_percentile: float
    weak_percentile: float
    distance_filter: bool
    #: ``'paper'``: the lines are the skeletons' sharp edges at the percentiles, which
    #: the sliders move; ``'robust'``: the stored lines (:mod:`voroskel.robust`), which
    #: do not depend on the percentiles.
    method: str = "paper"
    #: The stored ridges and ravines, surface vertex pairs.
    ridges: np.ndarray | None = None
    ravines: np.ndarray | None = None
    #: The curves drawn (:class:`Curves`); None: the edges of :func:`shown_lines`.
    curves: Curves | None = None


def _view_data(surface: dict[str, np.ndarray], sides: dict[str, dict[str, np.ndarray]],
               summary: dict[str, Any]) -> ViewData:
    """Viewer data from the arrays :func:`voroskel.output.read_outputs` gives (the same
    keys as :func:`~voroskel.output.surface_export` and
    :func:`~voroskel.output.compact_skeleton` of an in-memory result)."""
    n = len(surface["V"])
    p = summary["params"]
    out = {}
    for side in SIDES:
        b = sides[side]
        sv = b["surface_vertex"]
        dist = np.full(n, np.nan)
        dist[sv] = b[prop.V_DISTANCE]
        t = summary[side]["thresholds"]["T_dist"]
        out[side] = SideData(b["V"], b["F"], sv[b["edges"]], b[prop.E_COS_PHI], dist,
                             float(t) if (p["distance_filter"] and t is not None)
                             else float("nan"))
    edges = np.asarray(surface["edges"])
    return ViewData(surface["V"], surface["F"], surface[prop.V_NORMAL], out["inner"],
                    out["outer"], p["strong_percentile_used"], p["weak_percentile_used"],
                    p["distance_filter"], summary.get("features", {}).get("method", "paper"),
                    edges[np.asarray(surface[prop.E_RIDGE], dtype=bool)],
                    edges[np.asarray(surface[prop.E_RAVINE], dtype=bool)])


def shown_lines(data: ViewData, strong: float | None = None, weak: float | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """The ridges and ravines the viewer draws, as surface vertex pairs.

    In the paper's method, recomputed from the skeletons at the percentiles (the data's
    own unless given); in the robust method, the stored lines.
    """
    if data.method != "paper" and data.ridges is not None and data.ravines is not None:
        return data.ridges, data.ravines
    strong = data.strong_percentile if strong is None else strong
    weak = data.weak_percentile if weak is None else weak
    n = len(data.V)
    return feature_edges(data.inner, n, strong, weak), feature_edges(data.outer, n, strong,
                                                                     weak)


def from_result(result: Result) -> ViewData:
    """Viewer data from a :class:`voroskel.result.Result`."""
    from voroskel.output import compact_skeleton, surface_export

    data = _view_data(surface_export(result),
                      {side: compact_skeleton(result, side) for side in SIDES},
                      result.summary())
    return dataclasses.replace(data, curves=result_curves(result))


def from_outdir(outdir: str | Path) -> ViewData:
    """Viewer data from a folder written by :func:`voroskel.write_outputs`."""
    from voroskel.output import read_outputs

    res = read_outputs(outdir)
    return dataclasses.replace(_view_data(res["surface"], res, res["summary"]),
                               curves=folder_curves(outdir))


@dataclass
class CloudViewData:
    """A point cloud's labelled points, polylines and pole clouds, as arrays.

    Attributes
    ----------
    V : (n, 3) float array
        The points, in input order.
    ridge, ravine : (n,) bool arrays
        The ridge and ravine points.
    normals : (n, 3) float array
        Estimated outward normals (zero where unknown).
    ridges, ravines : (k, 3) float array and list of int arrays
        Each: the polylines' vertices and the polylines as chains of indices into them.
    inner_poles, outer_poles : (j, 3) float arrays
        The defined poles.
    """

    V: np.ndarray
    ridge: np.ndarray
    ravine: np.ndarray
    normals: np.ndarray
    ridges: tuple[np.ndarray, list[np.ndarray]]
    ravines: tuple[np.ndarray, list[np.ndarray]]
    inner_poles: np.ndarray
    outer_poles: np.ndarray
    #: No faces: the camera takes the stored front convention (:func:`camera_direction`).
    F: None = None
    #: The strength of each ridge and ravine polyline (``--color-lines strength``); None
    #: for a folder without ``*_lines`` files (written before they were).
    ridge_strength: np.ndarray | None = None
    ravine_strength: np.ndarray | None = None


def from_cloud_result(cloud: CloudResult) -> CloudViewData:
    """Viewer data from a :class:`voroskel.cloud.CloudResult`."""
    poles = cloud.oriented.poles
    P = cloud.points
    return CloudViewData(P, cloud.ridge.astype(bool), cloud.ravine.astype(bool),
                         cloud.normals, (P, list(cloud.ridges)), (P, list(cloud.ravines)),
                         poles.inner[poles.inner_valid], poles.outer[poles.outer_valid],
                         ridge_strength=np.array([x.strength for x in cloud.ridge_lines]),
                         ravine_strength=np.array([x.strength for x in cloud.ravine_lines]))


def is_cloud_outdir(outdir: str | Path) -> bool:
    """Whether ``outdir``'s ``summary.json`` is a point cloud's (``input_kind``)."""
    import json

    try:
        summary = json.loads((Path(outdir) / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(summary, dict) and summary.get("input_kind") == "point cloud"


def from_cloud_outdir(outdir: str | Path) -> CloudViewData:
    """Viewer data from a folder written by :func:`voroskel.output.write_cloud_outputs`.

    Raises
    ------
    InputError
        If a file of the result is missing or unreadable.
    """
    from voroskel.mesh.read import read_ply_elements
    from voroskel.mesh.write import read_polylines_obj

    out = Path(outdir)
    try:
        v = read_ply_elements(out / "points.ply")["vertex"]
        V = np.stack([np.asarray(v[c], dtype=np.float64) for c in "xyz"], axis=1)
        normals = np.stack([np.asarray(v[c], dtype=np.float64) for c in ("nx", "ny", "nz")],
                           axis=1)
        lines = {k: read_polylines_obj(out / f"{k}.obj") for k in ("ridges", "ravines")}
        # the same polylines with their strengths, in folders written since they are
        strength: dict[str, np.ndarray | None] = {}
        for k in ("ridge", "ravine"):
            path = out / f"{k}_lines.ply"
            s = (np.array([x.strength for x in _read_lines_ply(path, k)])
                 if path.is_file() else None)
            strength[k] = s if s is not None and len(s) == len(lines[f"{k}s"][1]) else None
        poles = {}
        for side in SIDES:
            pole = read_ply_elements(out / f"{side}_poles.ply").get("vertex", {})
            poles[side] = (np.stack([np.asarray(pole[c], dtype=np.float64) for c in "xyz"], 1)
                           if pole else np.zeros((0, 3)))
        return CloudViewData(V, np.asarray(v["ridge"]) > 0, np.asarray(v["ravine"]) > 0,
                             normals, lines["ridges"], lines["ravines"], poles["inner"],
                             poles["outer"], ridge_strength=strength["ridge"],
                             ravine_strength=strength["ravine"])
    except (OSError, KeyError, ValueError, IndexError) as exc:
        raise InputError(f"{out}: not a complete point-cloud folder written by voroskel "
                         f"extract ({type(exc).__name__}: {exc})") from None


def _polylines(pv: Any, V: np.ndarray, chains: list[np.ndarray]) -> Any:
    """The polylines of index ``chains`` into ``V`` as one PolyData of line cells."""
    cells = np.concatenate([np.r_[len(c), c] for c in chains]) if chains else []
    return pv.PolyData(V, lines=np.asarray(cells, dtype=np.int64))


def build_cloud_scene(data: CloudViewData, plotter: Any, show_poles: bool = False,
                      line_width: float = 3.0, color_lines: str = "kind",
                      scalar_bar: bool = True) -> dict[str, Any]:
    """Add a cloud's points, polylines and (hidden unless ``show_poles``) pole clouds to
    a pyvista plotter; returns the actors by name, as :func:`build_scene`.

    ``color_lines='strength'`` colours the polylines by their strengths (the points keep
    their kinds' colours), as :func:`build_scene` does a mesh's curves.
    """
    import pyvista as pv

    diag = float(np.linalg.norm(np.ptp(data.V, axis=0)))
    plain = ~(data.ridge | data.ravine)
    actors: dict[str, Any] = {"bounds": pv.PolyData(data.V).bounds}
    size = max(2.0, line_width)
    if plain.any():
        actors["points"] = plotter.add_mesh(pv.PolyData(data.V[plain]), color=POINT_COLOR,
                                            point_size=size, render_points_as_spheres=True,
                                            name="points")
    strengths = [s for s in (data.ridge_strength, data.ravine_strength) if s is not None]
    clim, log = strength_range(np.concatenate(strengths) if strengths else np.zeros(0))
    # the labelled points drawn a little larger, unlit: their colour is the legend's
    for mask, (LV, chains), color, key, strength in (
            (data.ridge, data.ridges, RIDGE_COLOR, "ridges", data.ridge_strength),
            (data.ravine, data.ravines, RAVINE_COLOR, "ravines", data.ravine_strength)):
        if mask.any():
            actors[f"{key} points"] = plotter.add_mesh(
                pv.PolyData(data.V[mask]), color=color, point_size=1.5 * size,
                render_points_as_spheres=True, lighting=False, name=f"{key} points")
        if not chains:
            continue
        mesh = _polylines(pv, LV, chains)
        if color_lines == "strength" and strength is not None:
            mesh.cell_data["strength"] = np.asarray(strength, dtype=np.float64)
            actors[key] = plotter.add_mesh(mesh, line_width=line_width, name=key,
                                           **_strength_style(key, clim, log, scalar_bar))
        else:
            actors[key] = plotter.add_mesh(mesh, color=color, line_width=line_width,
                                           lighting=False, name=key)
    centre = data.V.mean(axis=0)
    for X, color, key in ((data.inner_poles, INNER_COLOR, "inner poles"),
                          (data.outer_poles, OUTER_COLOR, "outer poles")):
        # outer poles of nearly flat parts lie far away: show those near the model
        near = X[np.linalg.norm(X - centre, axis=1) < 1.5 * diag] if len(X) else X
        if len(near):
            a = plotter.add_mesh(pv.PolyData(near), color=color, point_size=3,
                                 render_points_as_spheres=True, name=key)
            a.SetVisibility(show_poles)
            actors[key] = a
    return actors


def feature_edges(side: SideData, n_vertices: int, strong: float, weak: float) -> np.ndarray:
    """Surface edges kept for one skeleton at the given percentiles (hysteresis, filter).

    ``weak`` below ``strong`` is taken as ``strong`` (two independent sliders).

    Returns
    -------
    (j, 2) int array
        Surface vertex pairs: ridges for the inner skeleton, ravines for the outer.
    """
    from voroskel.skeleton import features, sharpness

    if len(side.cos_phi) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    kept = sharpness.sharp_edges(side.cos_phi, side.edges, n_vertices, strong,
                                 max(weak, strong)).hysteresis
    if np.isfinite(side.t_dist):
        kept = features.distance_filter(side.edges, kept, side.distance, side.t_dist)
    return side.edges[kept]


def _lines(pv: Any, V: np.ndarray, edges: np.ndarray) -> Any:
    cells = np.hstack([np.full((len(edges), 1), 2), edges]).ravel()
    return pv.PolyData(V, lines=cells)


def _faces(F: np.ndarray) -> np.ndarray:
    return np.hstack([np.full((len(F), 1), 3), F]).ravel()


def drawn_surface(data: ViewData) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The surface the viewer draws, its triangles and vertex normals (None: not
    stored): the curves' own (:class:`Curves`) when they have one, else the result's."""
    c = data.curves
    if c is not None and c.V is not None and c.F is not None:
        return c.V, c.F, None
    return data.V, data.F, data.normals


def _lifted_curves(data: ViewData, lift: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The ridge and ravine curves' points a hair (``lift``) off the drawn surface.

    A point placed in a triangle of the curves' own surface moves along that triangle's
    normal; any other point along the normal of the nearest vertex of the result's
    surface.
    """
    from scipy.spatial import cKDTree

    assert data.curves is not None
    c = data.curves
    SV, SF, _ = drawn_surface(data)
    own = c.V is not None and c.F is not None
    if own:
        fn = np.cross(SV[SF[:, 1]] - SV[SF[:, 0]], SV[SF[:, 2]] - SV[SF[:, 0]])
        fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
    normals = np.nan_to_num(data.normals)
    tree = None
    out: list[list[np.ndarray]] = [[], []]
    for k, lines in enumerate((c.ridges, c.ravines)):
        for x in lines:
            P = np.asarray(x.points, dtype=np.float64)
            f = x.faces
            if own and f is not None and len(f) == len(P) and (f >= 0).all() \
                    and (f < len(SF)).all():
                n = fn[f]
            else:
                tree = cKDTree(data.V) if tree is None else tree
                n = normals[tree.query(P)[1]]
            out[k].append(P + lift * n)
    return out[0], out[1]


def _curve_mesh(pv: Any, points: list[np.ndarray], lines: list[Polyline]) -> Any:
    """Curves as one PolyData of polyline cells, cell data ``strength``."""
    sizes = np.array([len(p) for p in points], dtype=np.int64)
    start = np.r_[0, np.cumsum(sizes)[:-1]]
    cells = np.concatenate([np.r_[k, np.arange(s, s + k)] for s, k in zip(start, sizes,
                                                                          strict=True)])
    mesh = pv.PolyData(np.concatenate(points), lines=cells)
    mesh.cell_data["strength"] = np.array([x.strength for x in lines], dtype=np.float64)
    return mesh


def strength_range(strengths: np.ndarray) -> tuple[tuple[float, float], bool]:
    """The colour range of ``--color-lines strength`` for the ``strengths`` of all lines,
    ridges and ravines together so that a colour means one strength, and whether it is
    on a log scale (positive strengths spanning a decade or more: a line's strength
    grows with its length)."""
    s = np.asarray(strengths, dtype=np.float64)
    s = s[np.isfinite(s)]
    if len(s) == 0:
        return (0.0, 1.0), False
    lo, hi = float(s.min()), float(s.max())
    log = lo > 0 and hi >= 10 * lo
    if hi - lo <= 1e-9 * max(abs(hi), 1.0):  # one value: a range around it
        lo, hi = (lo / 2, hi * 2) if lo > 0 else (lo - 0.5, hi + 0.5)
    return (lo, hi), log


def _strength_style(key: str, clim: tuple[float, float], log: bool, scalar_bar: bool
                    ) -> dict[str, Any]:
    """``add_mesh`` keywords of ``--color-lines strength`` for the ``key`` lines
    (``'ridges'``, ``'ravines'``): their map, the shared range and their scalar bar."""
    ridges = key == "ridges"
    # two bars in the lower left corner, the ravines' above the ridges'
    bar = {"title": "ridge strength" if ridges else "ravine strength", "n_labels": 3,
           "fmt": "%.3g", "position_x": 0.03, "position_y": 0.03 if ridges else 0.17,
           "width": 0.42, "height": 0.1, "color": RIDGE_COLOR}
    # unlit, so that a line's colour is the one of its strength on the bar
    return {"scalars": "strength", "preference": "cell",
            "cmap": RIDGE_CMAP if ridges else RAVINE_CMAP, "clim": clim, "log_scale": log,
            "nan_color": NO_STRENGTH_COLOR, "lighting": False,
            "show_scalar_bar": scalar_bar, "scalar_bar_args": bar}


def _add_curves(pv: Any, data: ViewData, plotter: Any, actors: dict[str, Any],
                lift: float, line_width: float, color_lines: str, scalar_bar: bool
                ) -> None:
    """Draw :attr:`ViewData.curves` (see :func:`build_scene`)."""
    assert data.curves is not None
    lifted = _lifted_curves(data, lift)
    clim, log = strength_range(data.curves.strengths())
    kinds = (("ridges", data.curves.ridges, RIDGE_COLOR),
             ("ravines", data.curves.ravines, RAVINE_COLOR))
    for (key, lines, color), points in zip(kinds, lifted, strict=True):
        if not lines:
            continue
        mesh = _curve_mesh(pv, points, lines)
        if color_lines == "strength":
            actors[key] = plotter.add_mesh(mesh, line_width=line_width, name=key,
                                           **_strength_style(key, clim, log, scalar_bar))
        else:
            actors[key] = plotter.add_mesh(mesh, color=color, line_width=line_width,
                                           name=key)


def build_scene(data: ViewData, plotter: Any, show_inner: bool = False,
                show_outer: bool = False, show_poles: bool = False,
                line_width: float = 3.0, color_lines: str = "kind",
                scalar_bar: bool = True) -> dict[str, Any]:
    """Add the surface, features, skeletons and pole clouds to a pyvista plotter.

    The surface is :func:`drawn_surface`; the lines the curves (:attr:`ViewData.curves`)
    when there are, else the edges of :func:`shown_lines`. ``color_lines``: one of
    :data:`COLOR_LINES`; with ``'strength'`` and ``scalar_bar``, a scalar bar per kind.

    Returns the actors by name, so widgets can toggle them.
    """
    import pyvista as pv

    if color_lines not in COLOR_LINES:
        raise InputError(f"color_lines must be one of {', '.join(COLOR_LINES)}, "
                         f"got {color_lines!r}")
    diag = float(np.linalg.norm(np.ptp(data.V, axis=0)))
    SV, SF, _ = drawn_surface(data)
    surf = pv.PolyData(SV, _faces(SF))
    # the inner skeleton is inside: see it through a translucent surface
    opacity = 0.35 if (show_inner or show_poles) else 1.0
    actors: dict[str, Any] = {"surface": plotter.add_mesh(
        surf, color=SURFACE_COLOR, smooth_shading=True, name="surface", opacity=opacity)}
    actors["bounds"] = surf.bounds
    # lines a hair above the surface, so the surface does not hide them
    lifted = data.V + 1e-3 * diag * np.nan_to_num(data.normals)
    actors["lifted"] = lifted
    if data.curves is not None:
        _add_curves(pv, data, plotter, actors, 1e-3 * diag, line_width, color_lines,
                    scalar_bar)
    else:
        for e, color, key in zip(shown_lines(data), (RIDGE_COLOR, RAVINE_COLOR),
                                 ("ridges", "ravines"), strict=True):
            if len(e):
                actors[key] = plotter.add_mesh(_lines(pv, lifted, e), color=color,
                                               line_width=line_width, name=key)
    for side, color, key, show in ((data.inner, INNER_COLOR, "inner skeleton", show_inner),
                                   (data.outer, OUTER_COLOR, "outer skeleton", show_outer)):
        if len(side.F):
            a = plotter.add_mesh(pv.PolyData(side.V, _faces(side.F)), color=color,
                                 opacity=0.6, name=key)
            a.SetVisibility(show)
            actors[key] = a
        # outer poles of nearly flat parts lie far away: show those near the model
        near = np.linalg.norm(side.V - data.V.mean(axis=0), axis=1) < 1.5 * diag
        if near.any():
            a = plotter.add_mesh(pv.PolyData(side.V[near]), color=color, point_size=3,
                                 render_points_as_spheres=True, name=f"{key} poles")
            a.SetVisibility(show_poles)
            actors[f"{key} poles"] = a
    return actors


def _toggle(actors: dict[str, Any], key: str, on: bool) -> None:
    actors[key].SetVisibility(on)
    inside = any(actors[k].GetVisibility() for k in actors
                 if k.startswith("inner") and hasattr(actors[k], "GetVisibility"))
    actors["surface"].GetProperty().SetOpacity(0.35 if inside else 1.0)


#: The legend's width and height as fractions of the view, its smallest size in pixels
#: (the labels stay readable in small images) and its distance from the view's edges.
LEGEND_SIZE = (0.2, 0.09)
LEGEND_MIN_PIXELS = (120, 48)
LEGEND_MARGIN = 0.02


def legend_box(size: tuple[int, int]) -> tuple[float, float, float, float]:
    """The legend's lower left corner, width and height, as fractions of a view of
    ``size`` (width, height) pixels, in its upper right corner."""
    w = min(0.45, max(LEGEND_SIZE[0], LEGEND_MIN_PIXELS[0] / size[0]))
    h = min(0.3, max(LEGEND_SIZE[1], LEGEND_MIN_PIXELS[1] / size[1]))
    return 1.0 - LEGEND_MARGIN - w, 1.0 - LEGEND_MARGIN - h, w, h


def add_legend(plotter: Any, size: tuple[int, int], background: Any = BACKGROUND_COLOR
               ) -> Any:
    """A small legend of the line colours in the upper right corner of the renderer,
    for a view of ``size`` pixels.

    The labels are drawn in the lines' own colours, on the scene's background.
    """
    x, y, w, h = legend_box(size)
    legend = plotter.add_legend([("ridges", RIDGE_COLOR), ("ravines", RAVINE_COLOR)],
                                bcolor=background, border=True, size=(w, h),
                                face="line", name="legend")
    # placed by hand: pyvista's "upper right" runs the box past the edge of the view
    legend.SetPosition(x, y)
    legend.SetPosition2(w, h)
    return legend


def has_display() -> bool:
    """Whether a window can be opened: on Linux, an X (``DISPLAY``) or Wayland
    (``WAYLAND_DISPLAY``) session must be set; other systems always have their own."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _interactive_cloud(data: CloudViewData, title: str, background: Any,
                       legend: bool, camera: tuple[np.ndarray, np.ndarray] | None,
                       color_lines: str = "kind") -> None:
    """The window of a point cloud: its scene and a check box per pole cloud."""
    import pyvista as pv

    pl = pv.Plotter(title=title)
    pl.set_background(background)
    actors = build_cloud_scene(data, pl, color_lines=color_lines, scalar_bar=legend)
    if legend and color_lines == "kind":
        add_legend(pl, tuple(pl.window_size), background)
    if camera is not None:
        frame_camera(pl, data.V, camera[0], camera[1], tuple(pl.window_size))
    else:
        pl.reset_camera(bounds=actors["bounds"])
    for i, key in enumerate(k for k in ("inner poles", "outer poles") if k in actors):
        pl.add_checkbox_button_widget(lambda on, k=key: actors[k].SetVisibility(on),
                                      value=False, position=(10, 10 + 45 * i), size=35)
        pl.add_text(key, position=(55, 15 + 45 * i), font_size=9)
    pl.show()


def _interactive(data: ViewData | CloudViewData, title: str,
                 background: Any = BACKGROUND_COLOR,
                 legend: bool = True, camera: tuple[np.ndarray, np.ndarray] | None = None,
                 color_lines: str = "kind") -> None:
    import pyvista as pv

    if isinstance(data, CloudViewData):
        _interactive_cloud(data, title, background, legend, camera, color_lines)
        return
    pl = pv.Plotter(title=title)
    pl.set_background(background)
    actors = build_scene(data, pl, color_lines=color_lines, scalar_bar=legend)
    if legend and color_lines == "kind":  # the scalar bars name the strength colours
        add_legend(pl, tuple(pl.window_size), background)
    if camera is not None:
        frame_camera(pl, shown_surface(data)[0], camera[0], camera[1],
                     tuple(pl.window_size))
    else:
        pl.reset_camera(bounds=actors["bounds"])
    toggles = ["inner skeleton", "outer skeleton", "inner skeleton poles",
               "outer skeleton poles"]
    for i, key in enumerate(toggles):
        if key in actors:
            pl.add_checkbox_button_widget(
                lambda on, k=key: _toggle(actors, k, on), value=False,
                position=(10, 10 + 45 * i), size=35)
            pl.add_text(key, position=(55, 15 + 45 * i), font_size=9)
    if data.method != "paper":  # the stored lines do not depend on the percentiles
        pl.show()
        return
    state = {"strong": data.strong_percentile, "weak": data.weak_percentile}

    def update(key: str, value: float) -> None:
        state[key] = value
        lifted = actors["lifted"]
        for e, color, name in zip(shown_lines(data, state["strong"], state["weak"]),
                                  (RIDGE_COLOR, RAVINE_COLOR), ("ridges", "ravines"),
                                  strict=True):
            pl.remove_actor(name)
            if len(e):
                pl.add_mesh(_lines(pv, lifted, e), color=color, line_width=3, name=name)

    pl.add_slider_widget(lambda v: update("strong", v), (0.0, 10.0),
                         value=data.strong_percentile, title="strong %",
                         pointa=(0.55, 0.92), pointb=(0.95, 0.92))
    pl.add_slider_widget(lambda v: update("weak", v), (0.0, 20.0),
                         value=data.weak_percentile, title="weak %",
                         pointa=(0.55, 0.8), pointb=(0.95, 0.8))
    pl.show()


#: Named views: ``front`` looks at the model's front (see :func:`front_direction`),
#: ``side`` from its right, ``top`` from above, ``iso`` from the front, right and above.
CAMERAS = ("front", "side", "top", "iso")
UP_AXES = ("auto", "x", "y", "z")
#: Most sub-views ``--views`` puts in one image.
MAX_VIEWS = 16
#: The mirror test of :func:`front_direction`: the least-variance axis is taken for a
#: left-right axis when reflecting across it leaves the vertices at most this fraction
#: of the distance that reflecting across the other horizontal axis leaves them.
MIRROR_RATIO = 0.4


def up_axis(V: np.ndarray, up: str = "auto") -> int:
    """The vertical axis of a model: given, or ``y`` when the model is at least as tall
    in ``y`` as in ``z`` (scanned models such as the Stanford ones are stored Y-up, CAD
    and many heads Z-up), else ``z``."""
    if up != "auto":
        return "xyz".index(up)
    ext = np.ptp(V, axis=0)
    return 1 if ext[1] >= ext[2] else 2


def _conventional_front(u: int) -> np.ndarray:
    """The stored convention: toward +z for a Y-up model, toward -y for a Z-up one."""
    return np.eye(3)[2] if u == 1 else (-np.eye(3)[1] if u == 2 else np.eye(3)[1])


def _mirror_errors(V: np.ndarray, centre: np.ndarray, axes: list[np.ndarray]
                   ) -> list[float]:
    """Per axis, the median distance from the vertices reflected across the plane
    through ``centre`` normal to it to the nearest vertex (0 for a mirror image)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(V)
    # a fixed subsample: the median needs no more, and large scans stay fast
    W = V[np.linspace(0, len(V) - 1, min(len(V), 20000)).astype(np.int64)]
    return [float(np.median(tree.query(W - 2.0 * np.outer((W - centre) @ a, a))[0]))
            for a in axes]


def front_direction(V: np.ndarray, F: np.ndarray, up_index: int,
                    normals: np.ndarray | None = None) -> np.ndarray:
    """The model's front: a horizontal unit vector from the model toward the viewer.

    The viewing axis is the horizontal principal axis of least variance of the surface
    (its exact area-weighted second moment), which shows the largest projected area:
    a flat or thin shape is seen face on. A mirror-symmetric figure (a head, a body, an
    animal) is an exception: when reflecting across the least-variance axis maps the
    vertices nearly onto themselves (:data:`MIRROR_RATIO`) and reflecting across the
    other does not, that axis runs left to right and the other one is the view axis.

    The sign: on a closed surface the projected areas of the two sides are equal, so
    they cannot choose; the camera goes to the side toward which more surface area
    faces (faces, hands and other detail fold more surface toward the side they are
    on, and an open scan faces its scanner). A tie, as on a symmetric box, keeps the
    stored convention (+z for a Y-up model, -y for a Z-up one).

    Parameters
    ----------
    V, F : arrays
        The surface.
    up_index : int
        The vertical axis (0, 1, 2).
    normals : (n, 3) array, optional
        Outward vertex normals; the faces' winding is flipped if it disagrees with them.
    """
    conv = _conventional_front(up_index)
    F = np.asarray(F, dtype=np.int64)
    if len(F) == 0:
        return conv
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    cross = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cross, axis=1)
    total = float(area.sum())
    if not total > 0:
        return conv
    s = a + b + c
    centre = (area[:, None] * s).sum(axis=0) / (3.0 * total)
    # the exact second moment of each triangle: A/12 (s s^T + a a^T + b b^T + c c^T)
    moment = sum((area[:, None] * p).T @ p for p in (s, a, b, c)) / 12.0
    cov = moment / total - np.outer(centre, centre)
    plane = np.eye(3)[[i for i in range(3) if i != up_index]]  # (2, 3): horizontal basis
    w, U = np.linalg.eigh(plane @ cov @ plane.T)
    least, most = U[:, 0] @ plane, U[:, 1] @ plane
    axis = least
    if w[1] > 0:
        # a shape symmetric across both (a box, an ellipsoid) keeps the least variance
        across_least, across_most = _mirror_errors(V, centre, [least, most])
        tiny = 1e-6 * float(np.linalg.norm(np.ptp(V, axis=0)))
        if across_most > tiny and across_least < MIRROR_RATIO * across_most:
            axis = most
    n = cross
    if normals is not None and np.isfinite(normals).all():
        vn = normals[F].sum(axis=1)
        if float(np.einsum("ij,ij->", n, vn)) < 0:
            n = -n
    facing = n @ axis
    toward, away = float(area[facing > 0].sum()), float(area[facing < 0].sum())
    if abs(toward - away) > 1e-3 * total:
        return axis if toward > away else -axis
    d = float(axis @ conv)
    if abs(d) < 1e-9:  # the axis is across the convention: its positive direction
        d = float(axis[np.argmax(np.abs(axis))])
    return axis if d > 0 else -axis


def camera_direction(V: np.ndarray, camera: str = "iso", up: str = "auto",
                     azimuth: float | None = None, elevation: float | None = None,
                     F: np.ndarray | None = None, normals: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Unit direction from the model toward the camera, and the up vector.

    With ``azimuth`` / ``elevation`` (degrees, about the up axis from the front view),
    they replace the named ``camera``. With the faces ``F`` the front is the model's
    own (:func:`front_direction`); without, the stored convention (+z for a Y-up model,
    -y for a Z-up one).

    Raises
    ------
    InputError
        If ``camera`` or ``up`` is not one of :data:`CAMERAS`, :data:`UP_AXES`.
    """
    if camera not in CAMERAS:
        raise InputError(f"camera must be one of {', '.join(CAMERAS)}, got {camera!r}")
    if up not in UP_AXES:
        raise InputError(f"up must be one of {', '.join(UP_AXES)}, got {up!r}")
    u = up_axis(V, up)
    upv = np.eye(3)[u]
    front = _conventional_front(u) if F is None else front_direction(V, F, u, normals)
    right = np.cross(upv, front)
    az, el = {"front": (0.0, 0.0), "side": (90.0, 0.0), "top": (0.0, 89.0),
              "iso": (45.0, 30.0)}[camera]
    az = az if azimuth is None else azimuth
    el = el if elevation is None else elevation
    a, e = np.radians(az), np.radians(el)
    d = np.cos(e) * (np.cos(a) * front + np.sin(a) * right) + np.sin(e) * upv
    return d / np.linalg.norm(d), upv


def shown_surface(data: ViewData | CloudViewData
                  ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The points, triangles and normals the camera frames and faces: a mesh's
    :func:`drawn_surface`, a cloud's points (no triangles)."""
    if isinstance(data, CloudViewData):
        return data.V, None, data.normals
    return drawn_surface(data)


def frame_camera(plotter: Any, V: np.ndarray, direction: np.ndarray, upv: np.ndarray,
                 size: tuple[int, int]) -> None:
    """Point the active renderer's camera along ``-direction`` with a parallel
    projection framed on the surface's own extent in the image plane (not on far poles,
    nor on a bounding sphere that leaves wide margins)."""
    right = np.cross(direction, upv)
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, direction)
    x, y = V @ right, V @ cam_up
    centre = (right * (x.max() + x.min()) / 2 + cam_up * (y.max() + y.min()) / 2
              + direction * float((V @ direction).mean()))
    radius = float(np.linalg.norm(np.ptp(V, axis=0)))
    plotter.camera.focal_point = centre
    plotter.camera.position = centre + direction * radius * 3
    plotter.camera.up = cam_up
    plotter.camera.parallel_projection = True
    aspect = size[0] / size[1]
    plotter.camera.parallel_scale = 0.53 * max(np.ptp(y), np.ptp(x) / aspect)
    plotter.renderer.ResetCameraClippingRange()


def grid_shape(n: int) -> tuple[int, int]:
    """Rows and columns of the ``--views`` grid: as square as it gets, wider than tall."""
    cols = int(np.ceil(np.sqrt(n)))
    return int(np.ceil(n / cols)), cols


#: What :meth:`PIL.Image.Image.save` writes, by suffix.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def screenshot(data: ViewData | CloudViewData, path: str | Path,
               size: tuple[int, int] = (900, 900),
               show_inner: bool = False, show_outer: bool = False,
               show_poles: bool = False, camera: str = "iso", up: str = "auto",
               azimuth: float | None = None, elevation: float | None = None,
               line_width: float | None = None, views: int = 1,
               background: Any = BACKGROUND_COLOR, legend: bool = True,
               color_lines: str = "kind") -> Path:
    """Render the viewer's scene off screen to an image, the surface filling the frame.

    The file is written whole or not at all (a temporary file renamed into place).

    Parameters
    ----------
    data : ViewData or CloudViewData
        A mesh's scene, or a point cloud's (:func:`build_cloud_scene`: ``show_inner``
        and ``show_outer`` do not apply).
    path : path-like
        The image, its format from the suffix (:data:`IMAGE_SUFFIXES`).
    size : (width, height)
        Of each view.
    show_inner, show_outer, show_poles : bool
    camera, up, azimuth, elevation
        The first view, see :func:`camera_direction`.
    line_width : float, optional
        Feature lines in pixels (default: scaled with the image, at least 3).
    views : int
        Views in a grid (:func:`grid_shape`), turning about the up axis by 360/views
        degrees each from the first.
    background : colour
        Any colour pyvista takes (name, hex string, RGB).
    legend : bool
        Draw the line colours' legend (in the first view): the kinds' colours, or with
        ``color_lines='strength'`` a scalar bar per kind.
    color_lines : {'kind', 'strength'}
        The curves: white ridges and black ravines, or each by its strength
        (:func:`build_scene`, :func:`build_cloud_scene`).
    """
    import pyvista as pv
    from PIL import Image

    from voroskel.mesh.cstreams import silenced_c_output
    from voroskel.mesh.write import atomic_write

    out = Path(path)
    if out.suffix.lower() not in IMAGE_SUFFIXES:
        raise InputError(f"{out}: the image must end in one of {', '.join(IMAGE_SUFFIXES)}")
    if not 1 <= views <= MAX_VIEWS:
        raise InputError(f"views must be between 1 and {MAX_VIEWS}, got {views}")
    if color_lines not in COLOR_LINES:
        raise InputError(f"color_lines must be one of {', '.join(COLOR_LINES)}, "
                         f"got {color_lines!r}")
    SV, SF, SN = shown_surface(data)
    camera_direction(SV, camera, up, azimuth, elevation)  # refuses a bad camera, up
    base_az = {"front": 0.0, "side": 90.0, "top": 0.0, "iso": 45.0}[camera]
    base_az = base_az if azimuth is None else azimuth
    width = line_width if line_width is not None else max(3.0, min(size) / 250)
    rows, cols = grid_shape(views)
    with silenced_c_output():  # VTK's warnings (no X server, ...) are not for the user
        pl = pv.Plotter(off_screen=True, shape=(rows, cols),
                        window_size=[size[0] * cols, size[1] * rows], border=False)
        try:
            pl.set_background(background)
            for k in range(views):
                pl.subplot(k // cols, k % cols)
                az = base_az + 360.0 * k / views
                direction, upv = camera_direction(SV, camera, up, az, elevation, SF, SN)
                by_kind = color_lines == "kind"
                if isinstance(data, CloudViewData):
                    build_cloud_scene(data, pl, show_poles, width, color_lines,
                                      scalar_bar=legend and k == 0)
                else:
                    build_scene(data, pl, show_inner, show_outer, show_poles, width,
                                color_lines, scalar_bar=legend and k == 0)
                if legend and k == 0 and by_kind:
                    add_legend(pl, size, background)
                if views > 1:
                    pl.add_text(f"azimuth {az % 360:g}", position="lower_left",
                                font_size=8, color=RIDGE_COLOR)
                frame_camera(pl, SV, direction, upv, size)
            img = pl.screenshot(return_img=True)
        finally:
            pl.close()
    fmt = Image.registered_extensions()[out.suffix.lower()]
    with atomic_write(out) as fh:
        Image.fromarray(np.asarray(img)).save(fh, format=fmt)
    return out


def _check_screenshot_target(out: Path, target: Path, force: bool) -> None:
    """Refuse an image path that is the input, a folder, in no folder, or (without
    ``force``) an existing file: before the pipeline runs."""
    if out.suffix.lower() not in IMAGE_SUFFIXES:
        raise InputError(f"--screenshot {out}: the image must end in one of "
                         f"{', '.join(IMAGE_SUFFIXES)}")
    if out.is_dir():
        raise OutputError(f"--screenshot {out}: is a folder")
    if not out.parent.is_dir():
        raise OutputError(f"--screenshot {out}: the folder {out.parent} does not exist")
    if out.exists():
        if target.exists() and os.path.samefile(out, target):
            raise OutputError(f"--screenshot {out}: refusing to overwrite the input file")
        if not force:
            raise OutputError(f"--screenshot {out}: already exists; use --force to "
                              "replace it")


def run_view_command(args: argparse.Namespace) -> int:
    """Body of ``voroskel view``."""
    try:
        import pyvista
    except ImportError:
        raise InputError("the viewer needs pyvista: pip install '.[viewer]' in the "
                         "voroskel checkout") from None
    target = Path(args.target)
    # the refusals first: none of them should wait for the pipeline
    if args.screenshot:
        _check_screenshot_target(Path(args.screenshot), target, args.force)
    else:
        if not has_display():
            raise InputError("no display to open a window on (DISPLAY and WAYLAND_DISPLAY "
                             "are unset); render to an image with --screenshot FILE.png")
        if args.views != 1:
            raise InputError("--views needs --screenshot (the window shows one view)")
    if not 1 <= args.views <= MAX_VIEWS:
        raise InputError(f"--views must be between 1 and {MAX_VIEWS}, got {args.views}")
    try:
        background = pyvista.Color(args.background)
    except ValueError:
        raise InputError(f"--background {args.background!r}: not a colour (a name such "
                         "as 'white' or a hex code such as '#5a7898')") from None
    from voroskel.cloud import is_point_cloud_file

    given = [k for k in PARAM_FIELDS if hasattr(args, k)] + \
        (["preset"] if hasattr(args, "preset") else [])
    cloud_dir = target.is_dir() and is_cloud_outdir(target)
    data: ViewData | CloudViewData
    if cloud_dir or (not target.is_dir() and is_point_cloud_file(target)):
        if args.inner or args.outer:
            raise InputError("--inner/--outer: a point cloud has no skeletal meshes "
                             "(--poles shows its pole clouds)")
        if cloud_dir:
            refused = [*given, *(["use_normals"] if args.use_normals else [])]
            if refused:
                opts = ", ".join("--" + k.replace("_", "-") for k in refused)
                raise InputError(f"{opts}: cannot apply to a result folder, whose lines are "
                                 "computed; run voroskel extract (or view the cloud) instead")
            data = from_cloud_outdir(target)
        else:
            from voroskel.cloud import extract_cloud

            data = from_cloud_result(extract_cloud(target, Params.from_namespace(args),
                                                   use_normals=args.use_normals))
    elif target.is_dir():
        data = from_outdir(target)
        other = [k for k in given if k not in ("strong_percentile", "weak_percentile")]
        if other:
            opts = ", ".join("--" + k.replace("_", "-") for k in other)
            raise InputError(f"{opts}: cannot apply to a result folder, whose skeletons "
                             "are computed; run voroskel extract (or view the mesh) instead")
        if data.method != "paper" and any(k in given for k in ("strong_percentile",
                                                                "weak_percentile")):
            raise InputError(f"--strong-percentile/--weak-percentile: {target} was made "
                             f"with the {data.method} method, whose lines do not depend "
                             "on the percentiles; run voroskel extract --preset paper")
        strong = getattr(args, "strong_percentile", data.strong_percentile)
        weak = getattr(args, "weak_percentile", max(data.weak_percentile, strong))
        if weak < strong:
            raise InputError(f"--weak-percentile ({weak}) must be >= --strong-percentile "
                             f"({strong})")
        # the paper's curves are the chains at the run's percentiles: others redraw edges
        moved = (strong, weak) != (data.strong_percentile, data.weak_percentile)
        data = dataclasses.replace(data, strong_percentile=strong, weak_percentile=weak,
                                   curves=None if moved else data.curves)
    else:
        from voroskel.pipeline import extract

        if args.use_normals and not args.quiet:  # as extract says it
            print("voroskel: warning: --use-normals applies to point clouds only; ignored "
                  "for a mesh", file=sys.stderr)
        params = Params.from_namespace(args)
        if args.color_lines == "strength" and params.method == "paper":  # before the run
            raise InputError("--color-lines strength: the paper method's lines have no "
                             "strength; use --color-lines kind")
        data = from_result(extract(target, params))
    if args.color_lines == "strength":
        _check_strengths(data, target)
    if args.screenshot:
        out = screenshot(data, args.screenshot, size=(args.size[0], args.size[1]),
                         show_inner=args.inner, show_outer=args.outer, show_poles=args.poles,
                         camera=args.camera, up=args.up, azimuth=args.azimuth,
                         elevation=args.elevation, line_width=args.line_width,
                         views=args.views, background=background,
                         legend=not args.no_legend, color_lines=args.color_lines)
        print(f"screenshot written to {out}")
        return 0
    SV, SF, SN = shown_surface(data)
    cam = camera_direction(SV, args.camera, args.up, args.azimuth, args.elevation, SF, SN)
    _interactive(data, f"voroskel: {target.name}", background, not args.no_legend, cam,
                 color_lines=args.color_lines)
    return 0


def _check_strengths(data: ViewData | CloudViewData, target: Path) -> None:
    """Refuse ``--color-lines strength`` for lines that have no strength to show.

    Raises
    ------
    InputError
        If the lines drawn are edges (other percentiles, or a folder without
        ``*_lines`` files) or none of the curves has a strength (the paper's method).
    """
    why = None
    if isinstance(data, CloudViewData):
        if data.ridge_strength is None or data.ravine_strength is None:
            why = (f"{target} holds no ridge_lines.ply / ravine_lines.ply (written by an "
                   "earlier voroskel), only polylines without strengths")
    elif (c := data.curves) is None:
        why = "the lines at other percentiles are recomputed edges, without strengths"
    elif c.source == "edges":
        why = (f"{target} holds no ridge_lines.ply / ravine_lines.ply (written by "
               "voroskel 0.4?), only edges without strengths")
    elif len(c.strengths()) and not np.isfinite(c.strengths()).any():
        why = f"the {data.method} method's lines have no strength"
    if why is not None:
        raise InputError(f"--color-lines strength: {why}; use --color-lines kind")


def register(sub: Any) -> None:
    """Add the ``view`` command to the ``voroskel`` command line."""
    p = sub.add_parser(
        "view", help="show a mesh's, a point cloud's or a result folder's ridges, ravines "
        "and skeletons",
        description="Open an interactive window (pyvista) with the surface, its ridges "
        "(white) and ravines (black), toggles for the skeletal meshes and pole clouds and "
        "sliders for the hysteresis percentiles; or render the same view to an image. A "
        "point cloud (or its result folder) shows its points, ridge points white, ravine "
        "points black, the rest grey, with the ridge and ravine polylines and a toggle per "
        "pole cloud.",
    )
    p.add_argument("target", metavar="MESH_OR_OUTDIR",
                   help="a mesh or point-cloud file (the pipeline runs on it) or a folder "
                   "written by extract")
    p.add_argument("--screenshot", metavar="FILE", default=None,
                   help="render off screen to this image (.png, .jpg, ...) instead of "
                   "opening a window; an existing file needs --force")
    p.add_argument("--inner", action="store_true", help="show the inner skeletal mesh")
    p.add_argument("--outer", action="store_true", help="show the outer skeletal mesh")
    p.add_argument("--poles", action="store_true", help="show the pole clouds")
    p.add_argument("--use-normals", action="store_true",
                   help="point clouds: orient the normals by the normals stored in the file "
                   "(as extract --use-normals)")
    p.add_argument("--camera", choices=CAMERAS, default="iso",
                   help="view, from the model's front: the side of its largest projected "
                   "area, or the face of a mirror-symmetric figure (default: iso)")
    p.add_argument("--up", choices=UP_AXES, default="auto",
                   help="the model's vertical axis (default: y when the model is at least "
                   "as tall in y as in z, as scans are stored, else z)")
    p.add_argument("--azimuth", type=float, default=None, metavar="DEG",
                   help="camera angle about the up axis, from the front (180: the back)")
    p.add_argument("--elevation", type=float, default=None, metavar="DEG",
                   help="camera angle above the horizon")
    p.add_argument("--views", type=int, default=1, metavar="N",
                   help=f"screenshot: N views in one image (at most {MAX_VIEWS}), turning "
                   "about the up axis by 360/N degrees from the first")
    p.add_argument("--size", type=int, nargs=2, default=(900, 900), metavar=("W", "H"),
                   help="screenshot size of each view in pixels (default: 900 900)")
    p.add_argument("--line-width", type=float, default=None, metavar="PX",
                   help="feature line width in pixels (default: scaled with --size, >= 3)")
    p.add_argument("--background", default=BACKGROUND_COLOR, metavar="COLOUR",
                   help=f"background colour, a name or hex code (default: {BACKGROUND_COLOR},"
                   " a blue as far from the white ridges as from the black ravines)")
    p.add_argument("--no-legend", action="store_true",
                   help="leave out the legend of the line colours (with --color-lines "
                   "strength, the scalar bars)")
    p.add_argument("--color-lines", choices=COLOR_LINES, default="kind",
                   help="colour the feature curves by kind (ridges white, ravines black) "
                   "or each by its strength, ridges on a warm and ravines on a cool colour "
                   "map with a scalar bar each (default: kind; strength needs curves that "
                   "have one: not the paper's method nor a voroskel 0.4 folder)")
    add_common_options(p)
    p.set_defaults(func=run_view_command)
