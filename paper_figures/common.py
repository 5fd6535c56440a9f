"""Shared machinery of the figure scripts: meshes, cached pipeline runs, rendering, output.

Every figure script exposes ``make(ctx) -> dict``. The :class:`Context` it receives
knows where the meshes are (real files from ``--data``, or generated shapes for the
test), runs :func:`voroskel.extract` at most once per mesh and parameter set, and
writes the images. The dict a script returns (caption, parameters, measured numbers)
is written next to its PNG as JSON and is what the gallery page is made from.

Rendering is off screen with pyvista at a fixed window size, with the camera set
explicitly from the geometry, so the images are remade identically run after run.
Panels are rendered at twice their size and downsampled (supersampling gives smooth
edges without depending on the OpenGL driver's multisampling), composed with Pillow
and quantized to a 256-colour palette to keep the PNGs small.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
from PIL import Image, ImageDraw, ImageFont
from scipy.sparse.csgraph import connected_components

import voroskel
from voroskel.datasets import shapes
from voroskel.mesh import properties as prop
from voroskel.output import compact_skeleton

#: A view: direction from the model toward the camera, and the camera's up vector.
View = tuple[tuple[float, float, float], tuple[float, float, float]]

# Colours used throughout, so that one thing always looks the same.
SURFACE = "#c9ad8f"        # the input surface (a warm clay)
SURFACE_DARK = "#98a9bd"   # surface under white/black feature lines (needs mid tone)
SKELETON = "#8fb5de"       # inner skeletal surface, front faces
SKELETON_BACK = "#cfcfc4"  # its back faces: shows the two-sidedness
STRONG = "#d62728"         # strong sharp edges
WEAK = "#f5a300"           # weak edges added by hysteresis
INNER = "#1f5fbf"          # inner poles
OUTER = "#d1495b"          # outer poles
POINTS = "#303030"         # sample points
RIDGE = "#ffffff"
RAVINE = "#000000"

PANEL = 560                # panel side in pixels (final, after downsampling)
SUPERSAMPLE = 2
VIEW_ANGLE = 30.0


#: The Delaunay backend of every figure (see :meth:`Context.params`).
BACKEND = "qhull"


@dataclass(frozen=True)
class MeshSource:
    """A mesh a figure needs, its description and the views that show it well.

    Attributes
    ----------
    mesh : path or (V, F) tuple
        What :func:`voroskel.extract` is given.
    label : str
        How captions name it.
    file : str
        File name for the gallery ("generated" for built-in shapes).
    views : dict
        Named views (see :data:`View`): ``front``, ``side`` and ``three_quarter``.
    name : str
        Short name for panel titles.
    closeup : (lo, hi) fractions
        A part of the surface's bounding box (0..1 per axis) worth a close-up.
    """

    mesh: Any
    label: str
    file: str
    views: dict[str, View]
    name: str = "model"
    closeup: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def _data_sources(data: Path) -> dict[str, MeshSource]:
    """The paper's models in the data folder (see its SOURCES.md)."""
    def need(name: str) -> Path:
        p = data / name
        if not p.is_file():
            raise FileNotFoundError(f"{p}: missing (the --data folder must hold {name})")
        return p

    return {
        "ellipsoid": _ellipsoid_source(3),
        # Hoppe's mannequin looks toward -y with +z up.
        "mannequin": MeshSource(
            need("mannequin_hoppe_open.off"), "mannequin head (Hoppe, 689 vertices)",
            "mannequin_hoppe_open.off",
            {"front": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
             "side": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
             "three_quarter": ((-0.75, -1.0, 0.2), (0.0, 0.0, 1.0))},
            name="mannequin head", closeup=((0.15, 0.0, 0.35), (0.85, 0.45, 0.8))),
        # The file named venus is the Cyberware Igea head; it looks toward +x, +z up.
        "head": MeshSource(
            need("venus-original.off"),
            "Cyberware Igea head (file venus-original.off, standing in for the paper's Venus)",
            "venus-original.off",
            {"front": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
             "side": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
             "three_quarter": ((1.0, -0.6, 0.15), (0.0, 0.0, 1.0))},
            name="Igea head"),
        # The Stanford bunny is y-up and faces -x; +z shows its left flank.
        "bunny": MeshSource(
            need("bunny_hoppe_closed.off"), "Stanford bunny (holes filled by Hoppe)",
            "bunny_hoppe_closed.off",
            {"front": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
             "side": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
             "three_quarter": ((-0.45, 0.25, 1.0), (0.0, 1.0, 0.0))},
            name="Stanford bunny"),
    }


def _shape_sources(level: int) -> dict[str, MeshSource]:
    """Every role played by the built-in three-lobed blob (for the test)."""
    V, F = shapes.demo_shape(level)
    views: dict[str, View] = {"front": ((0.3, -1.0, 0.6), (0.0, 0.0, 1.0)),
                              "side": ((1.0, 0.2, 0.4), (0.0, 0.0, 1.0)),
                              "three_quarter": ((0.6, -1.0, 0.5), (0.0, 0.0, 1.0))}
    src = MeshSource((V, F), f"three-lobed blob (icosphere level {level})", "generated", views,
                     name="three-lobed blob")
    return {"ellipsoid": _ellipsoid_source(2), "mannequin": src, "head": src, "bunny": src}


#: Semi-axes of the Fig. 5 ellipsoid.
ELLIPSOID_AXES = (3.0, 2.0, 1.0)


def _ellipsoid_source(level: int) -> MeshSource:
    """The Fig. 5 ellipsoid, randomly turned (fixed seed) so no sample symmetry is left."""
    a, b, c = ELLIPSOID_AXES
    V, F = shapes.ellipsoid(a, b, c, level=level, seed=1)
    return MeshSource((V, F), f"ellipsoid {a:g} x {b:g} x {c:g} ({len(V):,} points)",
                      "generated", {"front": ((0.3, -1.0, 0.9), (0.0, 0.0, 1.0)),
                                    "side": ((0.0, -1.0, 0.04), (0.0, 0.0, 1.0))},
                      name="ellipsoid")


@dataclass
class Context:
    """What every figure script gets: meshes, cached runs, output folder, progress.

    Parameters
    ----------
    out : Path
        Folder for the PNGs and per-figure JSON files.
    sources : dict
        Role (``ellipsoid``, ``mannequin``, ``head``, ``bunny``) to :class:`MeshSource`.
    min_vertices : int
        ``Params.min_vertices`` for every run (the paper's density: 10,000).
    curve_points : int
        Sample count of the Fig. 4 curve.
    progress : callable
        Gets one line of text per event.
    """

    out: Path
    sources: dict[str, MeshSource]
    min_vertices: int = 10_000
    curve_points: int = 120
    progress: Callable[[str], None] = print
    _runs: dict[tuple[str, voroskel.Params], voroskel.Result] = field(
        default_factory=dict, repr=False)

    @classmethod
    def from_data(cls, data: str | os.PathLike[str], out: str | os.PathLike[str],
                  **kw: Any) -> Context:
        """Context on the paper's models, read from the data folder."""
        return cls(out=Path(out), sources=_data_sources(Path(data)), **kw)

    @classmethod
    def from_shapes(cls, out: str | os.PathLike[str], level: int = 3, **kw: Any) -> Context:
        """Context on a small generated shape in every role (no data needed)."""
        kw.setdefault("min_vertices", 0)
        kw.setdefault("curve_points", 60)
        return cls(out=Path(out), sources=_shape_sources(level), **kw)

    def params(self, **changes: Any) -> voroskel.Params:
        """The paper's recipe (``--preset paper``) with ``changes``, at this density.

        The Delaunay backend is :data:`BACKEND` (Qhull, always installed), so the
        figures do not depend on which extras are installed: on degenerate input (the
        icosphere-based ellipsoid of Fig. 5) backends may pick different, equally valid
        tetrahedra.
        """
        return voroskel.Params.preset("paper", min_vertices=self.min_vertices,
                                      **{"backend": BACKEND, **changes})

    def run(self, role: str, params: voroskel.Params) -> voroskel.Result:
        """:func:`voroskel.extract` on a role's mesh, computed once per parameter set."""
        key = (role, params)
        if key not in self._runs:
            t0 = time.perf_counter()
            self._runs[key] = voroskel.extract(self.sources[role].mesh, params)
            r = self._runs[key]
            self.progress(f"    pipeline {role} ({params_label(params)}): "
                          f"{len(r.vertices):,} vertices, "
                          f"{time.perf_counter() - t0:.1f} s")
        return self._runs[key]

    def view(self, role: str, name: str) -> View:
        """A named view of a role's mesh."""
        return self.sources[role].views[name]

    def path(self, name: str) -> Path:
        """Path of an output file (the folder is created)."""
        self.out.mkdir(parents=True, exist_ok=True)
        return self.out / name


# --- parameters and numbers -----------------------------------------------------------

def params_label(p: voroskel.Params) -> str:
    """A short human description of the parameters that matter for the figures."""
    parts = [f"subdivide={'auto' if p.subdivide is None else p.subdivide}"]
    if p.smoothing:
        parts.append(f"smoothing {p.smooth_iterations}x step {p.smooth_step}")
    else:
        parts.append("no smoothing")
    s, w = p.resolved_percentiles()
    parts.append(f"T{s:g}%/T{w:g}%")
    if p.distance_filter:
        parts.append(f"distance filter {p.inner_distance_percentile:g}%/"
                     f"{p.outer_distance_percentile:g}%")
    else:
        parts.append("no distance filter")
    return ", ".join(parts)


def params_record(p: voroskel.Params, result: voroskel.Result | None = None
                  ) -> dict[str, Any]:
    """Every parameter of a run as a flat JSON-able dict (percentiles as resolved).

    The robust method's section (``Params.robust``) is left out of a run of the
    paper's method, which never reads it, and so is the point clouds' (``Params.cloud``):
    every figure is of a mesh.
    """
    rec = p.to_dict()
    if p.method == "paper":
        del rec["robust"]  # 84 numbers that change nothing in these figures
    rec.pop("cloud", None)  # the mesh pipeline reads none of it
    rec["strong_percentile"] = rec.pop("strong_percentile_used")
    rec["weak_percentile"] = rec.pop("weak_percentile_used")
    if p.subdivide is None:
        rec["subdivide"] = "auto"
    if result is not None:
        rec["subdivision_rounds"] = result.stats["subdivision_rounds"]
    return rec


def side_numbers(result: voroskel.Result, side: str, prefix: str = ""
                 ) -> dict[str, Any]:
    """Thresholds and edge counts of one skeleton, as flat gallery numbers.

    T_dist and the kept edges are listed only when the distance filter ran.
    """
    sk = result.skeleton(side)
    t, c = sk.thresholds, sk.counts
    s, w = t["strong_percentile"], t["weak_percentile"]
    out = {
        f"{prefix}T{s:g}% (T_strong)": t["T_strong"],
        f"{prefix}T{w:g}% (T_weak)": t["T_weak"],
        f"{prefix}edges with cos phi": c["edges_with_cos_phi"],
        f"{prefix}strong edges": c["strong_edges"],
        f"{prefix}weak edges": c["weak_edges"],
        f"{prefix}hysteresis edges": c["hysteresis_edges"],
    }
    if result.params.distance_filter:
        out[f"{prefix}T_dist ({t['distance_percentile']:g}%)"] = t["T_dist"]
        out[f"{prefix}kept edges"] = c["kept_edges"]
    return out


def edge_chains(edges: np.ndarray, mask: np.ndarray, n_vertices: int) -> tuple[int, int]:
    """Connected chains of the selected edges, and the edges of the largest one.

    Two edges are in one chain when they share a vertex (as in the hysteresis).
    """
    e = edges[mask]
    if len(e) == 0:
        return 0, 0
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_vertices, n_vertices))
    _, label = connected_components(g, directed=False)
    per_edge = label[e[:, 0]]
    sizes = np.bincount(per_edge)
    return int((sizes > 0).sum()), int(sizes.max())


def clean(x: Any) -> Any:
    """Numbers as plain JSON values: numpy scalars to Python, floats rounded to 6 digits."""
    if isinstance(x, dict):
        return {str(k): clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        if not math.isfinite(x):
            return None
        return float(f"{x:.6g}")
    return x


def write_record(ctx: Context, record: dict[str, Any]) -> Path:
    """Write a figure's record as ``<id>.json``.

    Keys keep the order the script gave them (the gallery shows them in that order);
    that order is fixed by the code, so reruns give the same bytes.
    """
    path = ctx.path(f"{record['id']}.json")
    text = json.dumps(clean(record), indent=1, ensure_ascii=False) + "\n"
    path.write_text(text, encoding="utf-8")
    return path


# --- rendering ----------------------------------------------------------------------------

def _pv():
    """pyvista, imported on first use (importing VTK costs a second)."""
    import pyvista as pv

    pv.OFF_SCREEN = True
    return pv


def _unit(v: Sequence[float]) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def fit_camera(points: np.ndarray, view: View, margin: float = 1.08,
               aspect: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Camera (position, focal point, up) framing ``points`` tightly from ``view``.

    The points' extent across the view decides the distance for a perspective camera
    of :data:`VIEW_ANGLE`, so any model fills the panel the same way.
    """
    P = np.asarray(points, dtype=np.float64)
    P = P[np.isfinite(P).all(axis=1)]
    d = _unit(view[0])
    up = np.asarray(view[1], dtype=np.float64)
    up = _unit(up - d * (up @ d))
    right = np.cross(d, up)
    x, y, z = P @ right, P @ up, P @ d
    cx, cy = (x.max() + x.min()) / 2, (y.max() + y.min()) / 2
    half = max((x.max() - x.min()) / 2 / aspect, (y.max() - y.min()) / 2) * margin
    focal = right * cx + up * cy + d * (z.max() + z.min()) / 2
    dist = half / math.tan(math.radians(VIEW_ANGLE / 2)) + (z.max() - z.min()) / 2
    return focal + d * dist, focal, up


def robust_box(points: np.ndarray, q: float = 0.5) -> np.ndarray:
    """The 8 corners of the box between the ``q`` and ``100 - q`` percentiles per axis.

    Framing a skeleton by this box keeps the few poles that shoot far away (at an
    open boundary, in thin parts) from shrinking the rest to a dot.
    """
    P = np.asarray(points, dtype=np.float64)
    P = P[np.isfinite(P).all(axis=1)]
    lo, hi = np.percentile(P, [q, 100 - q], axis=0)
    return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                     for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def skeleton_frame(result: voroskel.Result, side: str = "inner") -> np.ndarray:
    """Points to frame a skeleton by: the vertices of its drawn (clipped) triangles."""
    X, F = skeleton_mesh(result, side)
    return X[np.unique(F)]


class Scene:
    """One off-screen panel: add meshes, lines and points, set the camera, take the image.

    Parameters
    ----------
    size : (int, int)
        Final panel size in pixels (rendered at :data:`SUPERSAMPLE` times that).
    """

    def __init__(self, size: tuple[int, int] = (PANEL, PANEL)) -> None:
        pv = _pv()
        self.size = size
        self.pl = pv.Plotter(off_screen=True, window_size=[s * SUPERSAMPLE for s in size])
        self.pl.set_background("white")
        self.camera: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    # geometry -----------------------------------------------------------------
    def surface(self, V: np.ndarray, F: np.ndarray, color: str = SURFACE,
                back: str | None = None, smooth: bool = True, opacity: float = 1.0,
                specular: float = 0.15, ambient: float = 0.0) -> None:
        """A triangle mesh, lit; ``back`` colours back faces (two-sided surfaces)."""
        pv = _pv()
        mesh = pv.PolyData.from_regular_faces(np.asarray(V, dtype=np.float64),
                                              np.asarray(F, dtype=np.int64))
        kw: dict[str, Any] = {}
        if back is not None:
            kw["backface_params"] = {"color": back, "specular": specular,
                                     "ambient": ambient}
        self.pl.add_mesh(mesh, color=color, smooth_shading=smooth, opacity=opacity,
                         specular=specular, specular_power=20, ambient=ambient, **kw)

    def lines(self, P: np.ndarray, edges: np.ndarray, color: str, width: float = 3.0,
              lift: np.ndarray | float | None = None) -> None:
        """Segments ``P[edges]`` drawn as shaded tubes ``width`` pixels wide.

        ``lift`` moves the points before drawing: an (n, 3) array is added as is
        (surface normals times a small length, so lines sit just above the surface);
        a float moves them that far toward the camera (call after :meth:`look`),
        which keeps lines on a two-sided surface visible from either side.
        """
        pv = _pv()
        if len(edges) == 0:
            return
        P = np.asarray(P, dtype=np.float64)
        used, inv = np.unique(np.asarray(edges).ravel(), return_inverse=True)
        Q = P[used].copy()
        if isinstance(lift, np.ndarray):
            Q += lift[used]
        elif lift:
            assert self.camera is not None, "call look() before lifting toward the camera"
            toward = self.camera[0] - Q
            Q += toward / np.linalg.norm(toward, axis=1, keepdims=True) * lift
        cells = np.column_stack([np.full(len(edges), 2), inv.reshape(-1, 2)]).ravel()
        poly = pv.PolyData(Q, lines=cells)
        # some ambient light keeps white lines white on the shadowed side
        self.pl.add_mesh(poly, color=color, line_width=width * SUPERSAMPLE,
                         render_lines_as_tubes=True, lighting=True, ambient=0.45,
                         diffuse=0.6, specular=0.2)

    def polylines(self, curves: Sequence[np.ndarray], colors: Sequence[Any],
                  width: float = 3.0,
                  lift: Sequence[np.ndarray] | float | None = None) -> None:
        """Polylines, each its own colour, drawn as shaded tubes ``width`` pixels wide.

        Parameters
        ----------
        curves : sequence of (k, 3) float arrays
            The points of each polyline in order (a closed one repeats its first point);
            curves with fewer than two points are skipped.
        colors : sequence
            One matplotlib colour (name, hex or RGB tuple in 0..1) per curve.
        width : float
        lift : sequence of (k, 3) arrays or float, optional
            As in :meth:`lines`: per curve, offsets added to its points (normals times a
            small length), or one length toward the camera (call after :meth:`look`).
        """
        from matplotlib.colors import to_rgb

        pv = _pv()
        if len(curves) != len(colors):
            raise ValueError(f"{len(curves)} curves but {len(colors)} colours")
        pts, cells, rgb = [], [], []
        n = 0
        for i, (P, col) in enumerate(zip(curves, colors, strict=True)):
            Q = np.asarray(P, dtype=np.float64).reshape(-1, 3)
            if len(Q) < 2:
                continue
            if isinstance(lift, (int, float)):
                if lift:
                    assert self.camera is not None, "call look() before lifting toward it"
                    toward = self.camera[0] - Q
                    Q = Q + toward / np.linalg.norm(toward, axis=1, keepdims=True) * lift
            elif lift is not None:
                Q = Q + np.asarray(lift[i], dtype=np.float64)
            pts.append(Q)
            # one polyline cell per curve, so its colour is a cell colour
            cells.append(np.concatenate([[len(Q)], np.arange(n, n + len(Q))]))
            rgb.append(np.round(np.asarray(to_rgb(col)) * 255))
            n += len(Q)
        if not pts:
            return
        poly = pv.PolyData(np.vstack(pts), lines=np.concatenate(cells))
        poly.cell_data["rgb"] = np.asarray(rgb, dtype=np.uint8)
        self.pl.add_mesh(poly, scalars="rgb", rgb=True, line_width=width * SUPERSAMPLE,
                         render_lines_as_tubes=True, lighting=True, ambient=0.45,
                         diffuse=0.6, specular=0.2)

    def points(self, P: np.ndarray, color: str, size: float = 4.0,
               spheres: bool = True) -> None:
        """A point cloud, as shaded spheres ``size`` pixels across."""
        pv = _pv()
        P = np.asarray(P, dtype=np.float64)
        P = P[np.isfinite(P).all(axis=1)]
        if len(P) == 0:
            return
        self.pl.add_mesh(pv.PolyData(P), color=color, point_size=size * SUPERSAMPLE,
                         render_points_as_spheres=spheres)

    def arrow(self, start: np.ndarray, vec: np.ndarray, color: str, radius: float = 0.03
              ) -> None:
        """An arrow from ``start`` along ``vec`` (its length is ``|vec|``)."""
        pv = _pv()
        length = float(np.linalg.norm(vec))
        a = pv.Arrow(start=start, direction=vec, scale=length, tip_length=0.25,
                     tip_radius=radius * 2.2, shaft_radius=radius, tip_resolution=40,
                     shaft_resolution=40)
        self.pl.add_mesh(a, color=color, smooth_shading=True, specular=0.3)

    def label(self, points: np.ndarray, texts: Sequence[str], size: int = 22,
              color: str = "black", shift: float = 0.0) -> None:
        """Text labels at 3D points (drawn on top, no box).

        ``shift`` moves them right and up on screen by that length in model units
        (call after :meth:`look`), so a label does not sit on its point.
        """
        P = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if shift:
            assert self.camera is not None, "call look() before shifting labels"
            pos, focal, up = self.camera
            right = np.cross(_unit(focal - pos), up)
            P = P + (right + up) * shift
        self.pl.add_point_labels(P, list(texts),
                                 font_size=size * SUPERSAMPLE, text_color=color,
                                 shape=None, show_points=False, always_visible=True,
                                 font_family="arial", bold=True)

    # camera and image -----------------------------------------------------------
    def look(self, points: np.ndarray, view: View, margin: float = 1.08) -> None:
        """Frame ``points`` from ``view`` (see :func:`fit_camera`)."""
        self.camera = fit_camera(points, view, margin, self.size[0] / self.size[1])
        pos, focal, up = self.camera
        self.pl.camera_position = [tuple(pos), tuple(focal), tuple(up)]
        self.pl.camera.view_angle = VIEW_ANGLE
        self.pl.reset_camera_clipping_range()

    def image(self) -> Image.Image:
        """Render, close the window and return the downsampled RGB image.

        Translucent surfaces are blended without depth peeling: with this VTK and
        off-screen OpenGL, depth peeling drops translucent geometry altogether.
        """
        if self.camera is None:
            raise RuntimeError("set the camera with look() before rendering")
        self.pl.reset_camera_clipping_range()
        arr = self.pl.screenshot(return_img=True)
        self.pl.close()
        img = Image.fromarray(np.asarray(arr)[..., :3])
        return img.resize(self.size, Image.Resampling.LANCZOS)


def surface_box(result: voroskel.Result, pad: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """The surface's bounding box, grown by ``pad`` times its diagonal."""
    V = np.array(result.vertices)
    lo, hi = V.min(axis=0), V.max(axis=0)
    g = pad * float(np.linalg.norm(hi - lo))
    return lo - g, hi + g


def inside_box(X: np.ndarray, box: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Rows of ``X`` inside the box (False for NaN rows)."""
    with np.errstate(invalid="ignore"):
        return ((X >= box[0]) & (X <= box[1])).all(axis=1)


def skeleton_mesh(result: voroskel.Result, side: str = "inner", clip: bool = True
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Valid vertices and triangles of a skeletal mesh (no NaN poles).

    With ``clip``, triangles with a vertex outside the surface's box
    (:func:`surface_box`) are left out: an inner pole there is an artefact of an
    open boundary (the mannequin's neck), and a few such spikes would shrink the
    drawing of everything else.
    """
    a = compact_skeleton(result, side)
    V, F = a["V"], a["F"]
    if clip:
        F = F[inside_box(V, surface_box(result))[F].all(axis=1)]
    return V, F


def closeup_frame(ctx: Context, role: str, result: voroskel.Result,
                  side: str = "inner") -> np.ndarray:
    """Skeletal vertices in the role's close-up box (see :class:`MeshSource`)."""
    lo, hi = surface_box(result, pad=0.0)
    f_lo, f_hi = (np.asarray(f) for f in ctx.sources[role].closeup)
    X = skeleton_frame(result, side)
    pick = inside_box(X, (lo + f_lo * (hi - lo), lo + f_hi * (hi - lo)))
    return X[pick] if pick.sum() >= 3 else X


def clipped_triangles(result: voroskel.Result, side: str = "inner") -> int:
    """Valid skeletal triangles that :func:`skeleton_mesh` leaves out."""
    return len(compact_skeleton(result, side)["F"]) - len(skeleton_mesh(result, side)[1])


def skeleton_points(result: voroskel.Result, side: str = "inner") -> np.ndarray:
    """The skeletal vertex positions in surface indexing (NaN where undefined)."""
    sk = result.skeleton(side)
    return np.array(sk.points)


def surface_arrays(result: voroskel.Result) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray]:
    """Surface vertices, triangles and edges (vertex pairs) of a run."""
    s = result.surface
    return (np.array(s.points(), dtype=np.float64), s.fv_indices().astype(np.int64),
            s.ev_indices().astype(np.int64))


def render_features(result: voroskel.Result, view: View, width: float = 3.0,
                    size: tuple[int, int] = (PANEL, PANEL), fit: np.ndarray | None = None
                    ) -> Image.Image:
    """The surface with its ridges (white) and ravines (black) drawn on it."""
    V, F, ev = surface_arrays(result)
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    lift = result.array(prop.V_NORMAL) * (0.0015 * diag)
    sc = Scene(size)
    sc.surface(V, F, SURFACE_DARK, specular=0.2)
    sc.lines(V, ev[result.array(prop.E_RAVINE)], RAVINE, width, lift)
    sc.lines(V, ev[result.array(prop.E_RIDGE)], RIDGE, width, lift)
    sc.look(V if fit is None else fit, view)
    return sc.image()


def render_curves(result: voroskel.Result, view: View, width: float = 3.0,
                  size: tuple[int, int] = (PANEL, PANEL), fit: np.ndarray | None = None
                  ) -> Image.Image:
    """The surface the curves lie on (:attr:`voroskel.Result.line_vertices`, for the
    robust method the input) with the ridge (white) and ravine (black) curves of
    ``result.ridge_lines`` / ``ravine_lines`` drawn on it."""
    from voroskel.mesh.orientation import vertex_normals

    V, F = np.asarray(result.line_vertices), np.asarray(result.line_faces)
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    N = vertex_normals(V, F)
    lines = [*result.ravine_lines, *result.ridge_lines]
    # each point lifted along its triangle's corner normals, as the edges are
    lifts = [np.einsum("kj,kjd->kd", x.bary, N[F[x.faces]]) * (0.0015 * diag)
             for x in lines]
    sc = Scene(size)
    sc.surface(V, F, SURFACE_DARK, specular=0.2)
    sc.polylines([x.points for x in lines],
                 [RIDGE if x.kind == "ridge" else RAVINE for x in lines], width, lifts)
    sc.look(V if fit is None else fit, view)
    return sc.image()


def render_skeleton(result: voroskel.Result, view: View, side: str = "inner",
                    edge_sets: Sequence[tuple[np.ndarray, str]] = (),
                    width: float = 3.0, fit: np.ndarray | None = None,
                    size: tuple[int, int] = (PANEL, PANEL)) -> Image.Image:
    """A skeletal mesh, two-sided, with optional edge sets (mask, colour) drawn on it.

    The camera frames the drawn skeleton (:func:`skeleton_frame`) unless ``fit``
    gives other points. Edges with an end outside the surface's box are not drawn.
    """
    X = skeleton_points(result, side)
    SV, SF = skeleton_mesh(result, side)
    _, _, ev = surface_arrays(result)
    V = np.array(result.vertices)
    sc = Scene(size)
    sc.surface(SV, SF, SKELETON, back=SKELETON_BACK, smooth=False, specular=0.1,
               ambient=0.2)
    sc.look(skeleton_frame(result, side) if fit is None else fit, view)
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    inside = inside_box(X, surface_box(result))
    for mask, color in edge_sets:
        e = ev[mask]
        sc.lines(X, e[inside[e].all(axis=1)], color, width, lift=0.004 * diag)
    return sc.image()


# --- composing and saving -------------------------------------------------------------------

def _font(size: int, bold: bool = False) -> ImageFont.FreeTypeFont:
    """DejaVu Sans from matplotlib's own data: the same font on every machine."""
    import matplotlib
    from matplotlib import font_manager

    name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / name
    if not path.is_file():  # pragma: no cover - matplotlib always ships it
        path = Path(font_manager.findfont("DejaVu Sans"))
    return ImageFont.truetype(str(path), size)


def compose(rows: Sequence[Sequence[Image.Image]], titles: Sequence[Sequence[str]] | None = None,
            gap: int = 8, title_size: int = 20) -> Image.Image:
    """Panels in a grid with a title above each (rows may differ in length)."""
    font = _font(title_size)
    title_h = int(title_size * 1.6) if titles else 0
    row_w = [sum(im.width for im in r) + gap * (len(r) - 1) for r in rows]
    row_h = [max(im.height for im in r) + title_h for r in rows]
    W = max(row_w)
    canvas = Image.new("RGB", (W, sum(row_h) + gap * (len(rows) - 1)), "white")
    draw = ImageDraw.Draw(canvas)
    y = 0
    for i, r in enumerate(rows):
        x = (W - row_w[i]) // 2
        for j, im in enumerate(r):
            canvas.paste(im, (x, y + title_h))
            if titles and titles[i][j]:
                t = titles[i][j]
                f = font
                # a title wider than its panel gets a smaller font, never clipped
                while draw.textlength(t, font=f) > im.width - 8 and f.size > 9:
                    f = _font(f.size - 1)
                tw = draw.textlength(t, font=f)
                draw.text((x + (im.width - tw) / 2, y + 4), t, fill="black", font=f)
            x += im.width + gap
        y += row_h[i] + gap
    return canvas


def annotate(img: Image.Image, lines: Sequence[str], size: int = 16,
             corner: str = "top-left") -> Image.Image:
    """Write a few lines of text in a corner of a panel (a key to the colours, a number)."""
    img = img.copy()
    draw = ImageDraw.Draw(img)
    font = _font(size)
    h = int(size * 1.3)
    y0 = img.height - h * len(lines) - 8 if corner.startswith("bottom") else 8
    for k, t in enumerate(lines):
        x = 10 if corner.endswith("left") else img.width - 10 - draw.textlength(t, font=font)
        draw.text((x, y0 + k * h), t, fill="black", font=font)
    return img


def save_png(img: Image.Image, path: Path, colors: int = 256) -> int:
    """Save as a palette PNG (no dithering: flat shading compresses well); returns bytes."""
    q = img.convert("RGB").quantize(colors=colors, method=Image.Quantize.MEDIANCUT,
                                    dither=Image.Dither.NONE)
    q.save(path, format="PNG", optimize=True)
    return path.stat().st_size


def save_matplotlib(fig: Any, path: Path, dpi: int = 110) -> int:
    """Save a matplotlib figure without the version stamp (stable bytes); returns bytes."""
    import matplotlib.pyplot as plt

    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=dpi, metadata={"Software": None})
    plt.close(fig)
    img = Image.open(tmp)
    img.load()
    tmp.unlink()
    return save_png(img, path)


def record(fig_id: str, number: int, title: str, caption: str, image: str,
           params: dict[str, Any], numbers: dict[str, Any], **extra: Any) -> dict[str, Any]:
    """The dict a figure script returns (and the gallery is made of)."""
    return {"id": fig_id, "number": number, "title": title, "caption": caption,
            "image": image, "params": params, "numbers": numbers, **extra}


def cos_histogram(ax: Any, cos: np.ndarray, marks: Sequence[tuple[float, str, str]],
                  log: bool = False, bins: int = 100, color: str = "#4c72b0",
                  outline: np.ndarray | None = None, outline_label: str = "") -> None:
    """Histogram of the finite ``cos phi`` values on [-1, 1] with thresholds marked.

    Parameters
    ----------
    ax : matplotlib Axes
    cos : array
        NaN entries (boundary edges, invalid faces) are left out, as in the method.
    marks : sequence of (value, label, colour)
        Vertical lines, e.g. ``(T_strong, "T3% = -0.965", "red")``.
    log : bool
        Logarithmic counts (shows the sparse left tail the thresholds live in).
    outline : array, optional
        A second distribution drawn as an outline, for comparison.
    """
    c = cos[np.isfinite(cos)]
    edges = np.linspace(-1.0, 1.0, bins + 1)
    if outline is not None:
        o = outline[np.isfinite(outline)]
        ax.hist(o, bins=edges, histtype="step", color="0.35", lw=1.2, label=outline_label)
    ax.hist(c, bins=edges, color=color, alpha=0.85, label=f"{len(c):,} interior edges")
    for value, text, col in marks:
        ax.axvline(value, color=col, lw=1.6, ls="--", label=text)
    if log:
        ax.set_yscale("log")
    ax.set_xlim(-1.0, 1.0)
    ax.set_xlabel(r"$\cos\varphi = \mathbf{n}_1\cdot\mathbf{n}_2$")
    ax.set_ylabel("number of edges" + (" (log scale)" if log else ""))
    ax.legend(loc="upper left", fontsize=8, frameon=True)
    ax.grid(alpha=0.25)
