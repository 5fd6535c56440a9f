"""``voroskel view``: look at a result interactively, or render it off screen.

``voroskel view MESH`` runs the pipeline on MESH (with the usual parameter options)
and ``voroskel view OUTDIR`` reads a folder written by ``voroskel extract``. The window
(pyvista) shows the surface with its ridges (white) and ravines (black); check boxes
toggle the inner and outer skeletal meshes and the two pole clouds, and two sliders set
the strong and weak percentiles of the hysteresis thresholds, recomputing the features
on the spot from the stored cos phi values (the distance filter keeps its T_dist).
``--screenshot FILE`` renders the same scene off screen to a PNG and exits.

pyvista is an optional dependency (``pip install '.[viewer]' in the voroskel checkout``).
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from voroskel.cli.options import add_common_options
from voroskel.errors import InputError
from voroskel.mesh import properties as prop
from voroskel.mesh.properties import SIDES
from voroskel.params import PARAM_FIELDS, Params

if TYPE_CHECKING:  # the command line registers `view` without loading the pipeline
    from voroskel.result import Result

RIDGE_COLOR = "white"
RAVINE_COLOR = "black"
SURFACE_COLOR = "#b8ab99"
INNER_COLOR = "#6fa8dc"
OUTER_COLOR = "#e69138"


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

    return _view_data(surface_export(result),
                      {side: compact_skeleton(result, side) for side in SIDES},
                      result.summary())


def from_outdir(outdir: str | Path) -> ViewData:
    """Viewer data from a folder written by :func:`voroskel.write_outputs`."""
    from voroskel.output import read_outputs

    res = read_outputs(outdir)
    return _view_data(res["surface"], res, res["summary"])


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


def build_scene(data: ViewData, plotter: Any, show_inner: bool = False,
                show_outer: bool = False, show_poles: bool = False,
                line_width: float = 3.0) -> dict[str, Any]:
    """Add the surface, features, skeletons and pole clouds to a pyvista plotter.

    Returns the actors by name, so widgets can toggle them.
    """
    import pyvista as pv

    diag = float(np.linalg.norm(np.ptp(data.V, axis=0)))
    surf = pv.PolyData(data.V, _faces(data.F))
    # the inner skeleton is inside: see it through a translucent surface
    opacity = 0.35 if (show_inner or show_poles) else 1.0
    actors: dict[str, Any] = {"surface": plotter.add_mesh(
        surf, color=SURFACE_COLOR, smooth_shading=True, name="surface", opacity=opacity)}
    actors["bounds"] = surf.bounds
    # lines a hair above the surface, so the surface does not hide them
    lifted = data.V + 1e-3 * diag * np.nan_to_num(data.normals)
    actors["lifted"] = lifted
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


def _interactive(data: ViewData, title: str) -> None:
    import pyvista as pv

    pl = pv.Plotter(title=title)
    actors = build_scene(data, pl)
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


#: Named views: ``front`` looks at the model along its forward axis, ``side`` from its
#: right, ``top`` from above, ``iso`` from the front, right and above at once.
CAMERAS = ("front", "side", "top", "iso")
UP_AXES = ("auto", "x", "y", "z")


def up_axis(V: np.ndarray, up: str = "auto") -> int:
    """The vertical axis of a model: given, or ``y`` when the model is at least as tall
    in ``y`` as in ``z`` (scanned models such as the Stanford ones are stored Y-up, CAD
    and many heads Z-up), else ``z``."""
    if up != "auto":
        return "xyz".index(up)
    ext = np.ptp(V, axis=0)
    return 1 if ext[1] >= ext[2] else 2


def camera_direction(V: np.ndarray, camera: str = "iso", up: str = "auto",
                     azimuth: float | None = None, elevation: float | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Unit direction from the model toward the camera, and the up vector.

    With ``azimuth`` / ``elevation`` (degrees, about the up axis from the front view),
    they replace the named ``camera``.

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
    # front: toward +z for a Y-up model, toward -y for a Z-up one; right: +x
    front = np.eye(3)[2] if u == 1 else (-np.eye(3)[1] if u == 2 else np.eye(3)[1])
    right = np.cross(upv, front)
    az, el = {"front": (0.0, 0.0), "side": (90.0, 0.0), "top": (0.0, 89.0),
              "iso": (45.0, 30.0)}[camera]
    az = az if azimuth is None else azimuth
    el = el if elevation is None else elevation
    a, e = np.radians(az), np.radians(el)
    d = np.cos(e) * (np.cos(a) * front + np.sin(a) * right) + np.sin(e) * upv
    return d / np.linalg.norm(d), upv


def screenshot(data: ViewData, path: str | Path, size: tuple[int, int] = (900, 900),
               show_inner: bool = False, show_outer: bool = False,
               show_poles: bool = False, camera: str = "iso", up: str = "auto",
               azimuth: float | None = None, elevation: float | None = None,
               line_width: float | None = None) -> Path:
    """Render the viewer's scene off screen to a PNG, the surface filling the frame.

    Parameters
    ----------
    data : ViewData
    path : path-like
    size : (width, height)
    show_inner, show_outer, show_poles : bool
    camera, up, azimuth, elevation
        See :func:`camera_direction`.
    line_width : float, optional
        Feature lines in pixels (default: scaled with the image, at least 3).
    """
    import pyvista as pv

    from voroskel.mesh.cstreams import silenced_c_output

    direction, upv = camera_direction(data.V, camera, up, azimuth, elevation)
    width = line_width if line_width is not None else max(3.0, min(size) / 250)
    with silenced_c_output():  # VTK's warnings (no X server, ...) are not for the user
        pl = pv.Plotter(off_screen=True, window_size=list(size))
        actors = build_scene(data, pl, show_inner, show_outer, show_poles, width)
        # a parallel projection framed on the surface's own extent in the image plane
        # (not on far poles, nor on a bounding sphere that leaves wide margins)
        right = np.cross(direction, upv)
        right /= np.linalg.norm(right)
        cam_up = np.cross(right, direction)
        x, y = data.V @ right, data.V @ cam_up
        centre = (right * (x.max() + x.min()) / 2 + cam_up * (y.max() + y.min()) / 2
                  + direction * float((data.V @ direction).mean()))
        radius = float(np.linalg.norm(np.ptp(data.V, axis=0)))
        pl.camera.focal_point = centre
        pl.camera.position = centre + direction * radius * 3
        pl.camera.up = cam_up
        pl.enable_parallel_projection()
        aspect = size[0] / size[1]
        pl.camera.parallel_scale = 0.53 * max(np.ptp(y), np.ptp(x) / aspect)
        pl.reset_camera_clipping_range()
        del actors
        out = Path(path)
        pl.screenshot(str(out))
        pl.close()
    return out


def run_view_command(args: argparse.Namespace) -> int:
    """Body of ``voroskel view``."""
    try:
        import pyvista  # noqa: F401
    except ImportError:
        raise InputError("the viewer needs pyvista: pip install '.[viewer]' in the "
                         "voroskel checkout") from None
    target = Path(args.target)
    if target.is_dir():
        data = from_outdir(target)
        given = [k for k in PARAM_FIELDS if hasattr(args, k)] + \
            (["preset"] if hasattr(args, "preset") else [])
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
        data = dataclasses.replace(data, strong_percentile=strong, weak_percentile=weak)
    else:
        from voroskel.pipeline import extract

        data = from_result(extract(target, Params.from_namespace(args)))
    if args.screenshot:
        out = screenshot(data, args.screenshot, size=(args.size[0], args.size[1]),
                         show_inner=args.inner, show_outer=args.outer, show_poles=args.poles,
                         camera=args.camera, up=args.up, azimuth=args.azimuth,
                         elevation=args.elevation, line_width=args.line_width)
        print(f"screenshot written to {out}")
        return 0
    _interactive(data, f"voroskel: {target.name}")
    return 0


def register(sub: Any) -> None:
    """Add the ``view`` command to the ``voroskel`` command line."""
    p = sub.add_parser(
        "view", help="show a mesh's or a result folder's ridges, ravines and skeletons",
        description="Open an interactive window (pyvista) with the surface, its ridges "
        "(white) and ravines (black), toggles for the skeletal meshes and pole clouds and "
        "sliders for the hysteresis percentiles; or render the same view to a PNG.",
    )
    p.add_argument("target", metavar="MESH_OR_OUTDIR",
                   help="a mesh file (the pipeline runs on it) or a folder written by extract")
    p.add_argument("--screenshot", metavar="FILE", default=None,
                   help="render off screen to this PNG instead of opening a window")
    p.add_argument("--inner", action="store_true", help="show the inner skeletal mesh")
    p.add_argument("--outer", action="store_true", help="show the outer skeletal mesh")
    p.add_argument("--poles", action="store_true", help="show the pole clouds")
    p.add_argument("--camera", choices=CAMERAS, default="iso",
                   help="screenshot view (default: iso)")
    p.add_argument("--up", choices=UP_AXES, default="auto",
                   help="the model's vertical axis (default: y when the model is at least "
                   "as tall in y as in z, as scans are stored, else z)")
    p.add_argument("--azimuth", type=float, default=None, metavar="DEG",
                   help="screenshot camera angle about the up axis, from the front")
    p.add_argument("--elevation", type=float, default=None, metavar="DEG",
                   help="screenshot camera angle above the horizon")
    p.add_argument("--size", type=int, nargs=2, default=(900, 900), metavar=("W", "H"),
                   help="screenshot size in pixels (default: 900 900)")
    p.add_argument("--line-width", type=float, default=None, metavar="PX",
                   help="feature line width in pixels (default: scaled with --size, >= 3)")
    add_common_options(p)
    p.set_defaults(func=run_view_command)
