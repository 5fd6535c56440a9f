"""Feature lines of 0.4 and 0.5 side by side: edge chains and sub-edge curves (issue 24).

    python -m analysis.lines_gallery --data ../shared/data/meshes --out analysis/results

Writes ``lines_gallery.png`` and ``lines_gallery.json``. One row per mesh: fandisk as it
is, fandisk with Gaussian vertex noise of 0.25 % of its bounding-box diagonal (seed 7,
as :mod:`analysis.paper_vs_robust`), and the Stanford bunny; every mesh run once with
the default (robust) parameters.

* **Left, "0.4: edge chains"**: ``r.ridges`` and ``r.ravines`` (chains of mesh edges)
  drawn on ``r.vertices``/``r.faces``, the Loop-subdivided surface they live on; ridges
  red, ravines blue, in one colour each (a chain has no strength).
* **Right, "0.5: sub-edge curves"**: ``r.ridge_lines`` and ``r.ravine_lines`` drawn on
  ``r.line_vertices``/``r.line_faces``, each polyline coloured by its strength
  (:func:`voroskel.lines.polyline.line_strength`) on a logarithmic scale shared by the
  whole figure: ridges on a yellow-to-red map, ravines on a light-to-dark blue one; the
  colour bars are under the grid.
* **Zoom** (the CAD rows): both kinds of line again, close up on a small ball around
  one crease where the chains are longest against the curve (a staircase), the same
  ball and camera in every CAD row (ringed in black in the whole-part panels), with the
  triangle edges drawn, so a chain's staircase along the mesh edges and a curve's path
  across the triangles can be told apart.

The JSON records per panel the number of polylines, their median length in mean edge
lengths of the surface they are drawn on (``median_length_h``) and of the input surface
(``median_length_input_h``, the same for the curves), and the wall times (the run that made both
panels of a row, and the rendering of each panel).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

import voroskel
from paper_figures import common as c
from voroskel.lines.polyline import Polyline, line_quality
from voroskel.mesh import properties as prop
from voroskel.mesh import read_mesh_arrays
from voroskel.mesh.orientation import bbox_diagonal
from voroskel.mesh.write import atomic_write

IMAGE = "lines_gallery.png"
RECORD = "lines_gallery.json"
#: Final panel side in pixels.
PANEL = 480
GAP = 8
TITLE_SIZE = 18
#: Height of the colour-bar strip under the grid.
LEGEND_H = 96
#: Noise of the noisy CAD row, in per cent of the bounding-box diagonal, and its seed.
NOISE_PCT = 0.25
SEED = 7
#: Radius of the zoomed ball in mean edge lengths of the input surface.
ZOOM_RADIUS_H = 4.0
SURFACE = "#d6d6d6"        # neutral, so neither colour map blends into it
WIRE = "#6e6e6e"           # triangle edges in the zoom
RING = "#000000"           # where the zoom is, on the whole part
CHAIN_RIDGE = "#c4161c"    # the dark ends of the two colour maps
CHAIN_RAVINE = "#1452a0"
#: Colour maps of the curves' strength, and the part of each that is used (the pale
#: ends would vanish on the surface).
RIDGE_MAP, RAVINE_MAP = "YlOrRd", "Blues"
MAP_RANGE = (0.35, 1.0)


@dataclass(frozen=True)
class Case:
    """One row of the gallery.

    Attributes
    ----------
    title : str
        Names the mesh in the panel titles and the JSON.
    mesh : path or (V, F) tuple
        What :func:`voroskel.extract` is given.
    view : View
        Direction toward the camera and up vector (:data:`paper_figures.common.View`).
    zoom : bool
        Add the two close-up panels (for CAD parts).
    """

    title: str
    mesh: Any
    view: c.View
    zoom: bool = False


def noisy(V: np.ndarray, F: np.ndarray, pct: float = NOISE_PCT, seed: int = SEED
          ) -> tuple[np.ndarray, np.ndarray]:
    """``V`` with Gaussian noise of ``pct`` % of its bounding-box diagonal (fixed seed)."""
    rng = np.random.default_rng(seed)
    return V + rng.normal(size=V.shape) * (pct / 100 * bbox_diagonal(V)), F


def cases(data: Path) -> list[Case]:
    """The three rows of the committed figure, from the data folder."""
    for name in ("fandisk.obj", "bunny_hoppe_closed.off"):
        if not (data / name).is_file():
            raise FileNotFoundError(f"{data / name}: missing (--data must hold {name})")
    V, F = read_mesh_arrays(data / "fandisk.obj")
    fan: c.View = ((-0.7, -0.6, 0.8), (0.0, 1.0, 0.0))
    return [Case("fandisk", (V, F), fan, zoom=True),
            Case(f"fandisk, noise {NOISE_PCT:g} %", noisy(V, F), fan, zoom=True),
            Case("Stanford bunny", data / "bunny_hoppe_closed.off",
                 ((-0.45, 0.25, 1.0), (0.0, 1.0, 0.0)))]


# --- numbers ---------------------------------------------------------------------------

def mean_edge_length(V: np.ndarray, F: np.ndarray) -> float:
    """Mean length of the triangles' sides (each inner edge counted twice)."""
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F)
    return float(np.linalg.norm(V[F[:, [1, 2, 0]]] - V[F], axis=2).mean())


def chain_numbers(r: voroskel.Result) -> dict[str, Any]:
    """Polylines and median length of the chains: in mean edge lengths ``h`` of
    ``r.vertices`` (the surface they are drawn on), and in those of the input surface
    (``r.line_vertices``, comparable with the curves')."""
    V = np.asarray(r.vertices)
    chains = [*r.ridges, *r.ravines]
    h = mean_edge_length(V, r.faces)
    lengths = [float(np.linalg.norm(np.diff(V[ch], axis=0), axis=1).sum()) for ch in chains]
    med = float(np.median(lengths)) if lengths else float("nan")
    return {"polylines": len(chains), "ridges": len(r.ridges), "ravines": len(r.ravines),
            "median_length_h": med / h,
            "median_length_input_h": med / mean_edge_length(r.line_vertices, r.line_faces),
            "h": h}


def curve_numbers(r: voroskel.Result) -> dict[str, Any]:
    """Polylines and median length (in mean edge lengths of ``r.line_vertices``) of the
    curves, with their strengths' range."""
    lines = [*r.ridge_lines, *r.ravine_lines]
    h = mean_edge_length(r.line_vertices, r.line_faces)
    q = line_quality(lines, h)
    s = np.array([p.strength for p in lines], dtype=np.float64)
    return {"polylines": q["polylines"], "ridges": len(r.ridge_lines),
            "ravines": len(r.ravine_lines), "median_length_h": q["median_length_h"],
            "median_length_input_h": q["median_length_h"], "h": h,
            "strength_min": float(np.nanmin(s)) if len(s) else float("nan"),
            "strength_max": float(np.nanmax(s)) if len(s) else float("nan")}


# --- drawing -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Zoom:
    """The close-up: a ball, the points that frame it and the camera's view."""

    center: np.ndarray
    radius: float
    frame: np.ndarray
    view: c.View


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unit normals of the triangles."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _midpoints(curves: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment midpoints, lengths and curve numbers of some polylines."""
    mids, lens, ids = [np.zeros((0, 3))], [np.zeros(0)], [np.zeros(0, dtype=int)]
    for i, P in enumerate(curves):
        P = np.asarray(P, dtype=np.float64)
        mids.append(0.5 * (P[1:] + P[:-1]))
        lens.append(np.linalg.norm(np.diff(P, axis=0), axis=1))
        ids.append(np.full(len(P) - 1, i))
    return np.vstack(mids), np.concatenate(lens), np.concatenate(ids)


def staircase_spots(r: voroskel.Result, radius: float
                    ) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """Balls where one nearly straight curve and one chain pass, with the chain's length
    in them over the curve's (the staircase's excess), the centre and the curve's
    direction.

    Candidate centres are every third point of the curves; a segment is in a ball when
    its midpoint is.
    """
    from scipy.spatial import cKDTree

    curves = [p.points for p in (*r.ridge_lines, *r.ravine_lines)]
    V = np.asarray(r.vertices, dtype=np.float64)
    cm, cl, cid = _midpoints(curves)
    hm, hl, hid = _midpoints([V[ch] for ch in (*r.ridges, *r.ravines)])
    if len(cm) == 0 or len(hm) == 0:
        return []
    ct, ht = cKDTree(cm), cKDTree(hm)
    out = []
    for P in curves:
        for x in P[::3]:
            near = np.asarray(ct.query_ball_point(x, radius), dtype=int)
            if len(near) < 2 or len(np.unique(cid[near])) != 1:
                continue  # a corner or two curves: not one crease
            length = cl[near].sum()
            ends = cm[near[[0, -1]]]
            if length < 1.5 * radius or np.linalg.norm(ends[1] - ends[0]) < 0.85 * length:
                continue  # the curve is short here or bends
            hnear = np.asarray(ht.query_ball_point(x, radius), dtype=int)
            if len(np.unique(hid[hnear])) != 1:
                continue  # no chain or two: the excess would not be one staircase
            chain = hl[hnear].sum()
            out.append((float(chain / length), np.asarray(x), ends[1] - ends[0]))
    return out


def _hidden(V: np.ndarray, F: np.ndarray, x: np.ndarray, d: np.ndarray) -> bool:
    """Whether the ray from ``x`` along ``d`` hits a triangle (Moller-Trumbore)."""
    a, e1, e2 = V[F[:, 0]], V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    t0 = x - a
    u = np.einsum("ij,ij->i", t0, p) * inv
    q = np.cross(t0, e1)
    v = (q @ d) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    return bool(np.any(ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)))


def pick_zoom(results: Sequence[voroskel.Result], view: c.View,
              radius_h: float = ZOOM_RADIUS_H) -> Zoom:
    """The close-up: a ball on one crease where the chains of some result are longest
    against its curve (:func:`staircase_spots`), among those the whole-part ``view``
    sees (surface facing it, nothing in between); the middle of the first result's
    longest curve if there is none. Seen along the surface's mean normal there, the
    crease running across the panel; its size is from the first result."""
    r0 = results[0]
    V, F = np.asarray(r0.line_vertices, dtype=np.float64), np.asarray(r0.line_faces)
    radius = radius_h * mean_edge_length(V, F)
    toward = np.asarray(view[0], dtype=np.float64)
    toward /= np.linalg.norm(toward)
    normals, centres = face_normals(V, F), V[F].mean(axis=1)

    def mean_normal(x: np.ndarray) -> np.ndarray:
        n = normals[np.linalg.norm(centres - x, axis=1) < radius].sum(axis=0)
        return n / max(float(np.linalg.norm(n)), 1e-300)

    spots = sorted((s for r in results for s in staircase_spots(r, radius)),
                   key=lambda s: -s[0])
    seen = next((s for s in spots if mean_normal(s[1]) @ toward > 0.3
                 and not _hidden(V, F, s[1] + 0.5 * radius * mean_normal(s[1]), toward)),
                None)
    if seen is not None:
        _, center, tangent = seen
    else:
        lines = [*r0.ridge_lines, *r0.ravine_lines]
        if not lines:
            raise ValueError("no feature curve to zoom on")
        p = max(lines, key=lambda x: x.length)
        i = len(p.points) // 2
        center = p.points[i]
        tangent = p.points[min(i + 2, len(p.points) - 1)] - p.points[max(i - 2, 0)]
    d = mean_normal(center)
    up = np.cross(d, tangent)
    frame = V[np.linalg.norm(V - center, axis=1) < radius]
    zview: c.View = (tuple(float(x) for x in d),  # type: ignore[assignment]
                     tuple(float(x) for x in up / np.linalg.norm(up)))
    if len(frame) < 3:
        frame = V[F[np.linalg.norm(centres - center, axis=1) < 2 * radius]].reshape(-1, 3)
    return Zoom(center, radius, frame, zview)


class StrengthColors:
    """Colours of the curves by strength: one log scale, a map per kind."""

    def __init__(self, strengths: Sequence[float]) -> None:
        s = np.asarray([x for x in strengths if np.isfinite(x) and x > 0])
        lo, hi = (float(s.min()), float(s.max())) if len(s) else (1.0, 10.0)
        self.vmin = 10.0 ** np.floor(np.log10(lo))
        self.vmax = 10.0 ** np.ceil(np.log10(hi))
        if self.vmax <= self.vmin:
            self.vmax = self.vmin * 10

    def cmap(self, kind: str) -> Any:
        """The (truncated) matplotlib colour map of a kind."""
        import matplotlib
        from matplotlib.colors import ListedColormap

        base = matplotlib.colormaps[RIDGE_MAP if kind == "ridge" else RAVINE_MAP]
        return ListedColormap(base(np.linspace(*MAP_RANGE, 256)))

    def __call__(self, p: Polyline) -> tuple[float, float, float]:
        if not (np.isfinite(p.strength) and p.strength > 0):
            return (0.5, 0.5, 0.5)
        t = (np.log10(p.strength) - np.log10(self.vmin)) / np.log10(self.vmax / self.vmin)
        rgba = self.cmap(p.kind)(float(np.clip(t, 0.0, 1.0)))
        return (float(rgba[0]), float(rgba[1]), float(rgba[2]))


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    out = np.zeros_like(V)
    for k in range(3):
        np.add.at(out, F[:, k], n)
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-300)


def _edges(F: np.ndarray) -> np.ndarray:
    e = np.sort(np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0)


def _crop(curves: list[np.ndarray], lifts: list[np.ndarray], colors: list[Any],
          keep: Any) -> tuple[list[np.ndarray], list[np.ndarray], list[Any]]:
    """The runs of each curve whose points ``keep`` accepts (a curve may split)."""
    out: tuple[list[np.ndarray], list[np.ndarray], list[Any]] = ([], [], [])
    for P, L, col in zip(curves, lifts, colors, strict=True):
        ok = keep(P)
        cut = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]])))
        for a, b in zip(cut[::2], cut[1::2], strict=True):
            if b - a >= 2:
                out[0].append(P[a:b])
                out[1].append(L[a:b])
                out[2].append(col)
    return out


def zoom_ring(zoom: Zoom, points: int = 64) -> np.ndarray:
    """A closed circle around the close-up, across its camera's view (about what the
    close-up panel shows)."""
    d, up = (np.asarray(x, dtype=np.float64) for x in zoom.view)
    right = np.cross(up, d)
    t = np.linspace(0.0, 2 * np.pi, points + 1)
    return zoom.center + 1.3 * zoom.radius * (np.outer(np.cos(t), right)
                                              + np.outer(np.sin(t), up))


def draw_panel(V: np.ndarray, F: np.ndarray, curves: list[np.ndarray],
               lifts: list[np.ndarray], colors: list[Any], view: c.View, size: int,
               width: float, zoom: Zoom | None = None, ring: Zoom | None = None
               ) -> Image.Image:
    """The surface with the curves on it, whole or (``zoom``) close up with its edges;
    ``ring`` marks where a close-up is on the whole surface."""
    from voroskel.mesh.cstreams import silenced_c_output

    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    diag = bbox_diagonal(V)
    with silenced_c_output():  # VTK's warnings (no X server, ...) are not for the user
        sc = c.Scene((size, size))
        if zoom is None:
            sc.surface(V, F, SURFACE, specular=0.2)
            sc.polylines(curves, colors, width, lifts)
            sc.look(V, view)
            if ring is not None:
                sc.polylines([zoom_ring(ring)], [RING], 1.5, lift=0.03 * diag)
        else:
            # only what is near the ball: farther surface could hide it, farther lines
            # would float over the cut
            reach = 2.5 * zoom.radius
            near_v = np.linalg.norm(V - zoom.center, axis=1) < reach
            Fz = F[near_v[F].all(axis=1)]
            sc.surface(V, Fz, SURFACE, specular=0.2)
            sc.lines(V, _edges(Fz), WIRE, 0.8, vertex_normals(V, F) * (0.0006 * diag))
            cc, cl, cs = _crop(curves, lifts, colors,
                               lambda P: np.linalg.norm(P - zoom.center, axis=1) < reach)
            sc.polylines(cc, cs, width * 1.6, cl)
            sc.look(zoom.frame, zoom.view, margin=1.0)
        return sc.image()


def chain_panel(r: voroskel.Result, view: c.View, size: int,
                zoom: Zoom | None = None, ring: Zoom | None = None) -> Image.Image:
    """0.4: the edge chains on the subdivided surface."""
    V, F = np.asarray(r.vertices, dtype=np.float64), np.asarray(r.faces)
    lift = r.array(prop.V_NORMAL) * (0.0015 * bbox_diagonal(V))
    chains = [*r.ridges, *r.ravines]
    colors = [CHAIN_RIDGE] * len(r.ridges) + [CHAIN_RAVINE] * len(r.ravines)
    return draw_panel(V, F, [V[ch] for ch in chains], [lift[ch] for ch in chains], colors,
                      view, size, 3.0, zoom, ring)


def curve_panel(r: voroskel.Result, view: c.View, size: int, colors: StrengthColors,
                zoom: Zoom | None = None, ring: Zoom | None = None) -> Image.Image:
    """0.5: the sub-edge curves on the surface they lie on, coloured by strength."""
    V, F = np.asarray(r.line_vertices, dtype=np.float64), np.asarray(r.line_faces)
    n = face_normals(V, F) * (0.0015 * bbox_diagonal(V))
    # strongest last, so it is drawn over a weaker neighbour
    lines = sorted([*r.ridge_lines, *r.ravine_lines],
                   key=lambda p: p.strength if np.isfinite(p.strength) else -1.0)
    lifts = [n[p.faces] if p.faces is not None else np.zeros_like(p.points) for p in lines]
    return draw_panel(V, F, [p.points for p in lines], lifts, [colors(p) for p in lines],
                      view, size, 3.0, zoom, ring)


def legend(width: int, colors: StrengthColors) -> Image.Image:
    """The strip under the grid: the chains' two colours and the curves' two colour bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Patch

    dpi = 100
    fs = float(np.clip(width / 190, 6.0, 10.0))  # a narrow strip gets smaller text
    fig = plt.figure(figsize=(width / dpi, LEGEND_H / dpi), dpi=dpi)
    key = fig.add_axes((0.0, 0.0, 0.28, 1.0))
    key.axis("off")
    key.legend(handles=[Patch(color=CHAIN_RIDGE, label="ridge chain"),
                        Patch(color=CHAIN_RAVINE, label="ravine chain")],
               loc="center", title="0.4: edge chains", fontsize=fs, title_fontsize=fs,
               frameon=False, ncol=1)
    norm = LogNorm(colors.vmin, colors.vmax)
    for kind, x0 in (("ridge", 0.31), ("ravine", 0.66)):
        ax = fig.add_axes((x0, 0.42, 0.3, 0.2))
        cb = fig.colorbar(ScalarMappable(norm, colors.cmap(kind)), cax=ax,
                          orientation="horizontal")
        cb.ax.tick_params(labelsize=fs - 1)
        cb.set_label(f"0.5: {kind} curve strength (log scale)", fontsize=fs)
        cb.ax.xaxis.set_label_position("top")
    tmp = fig.canvas
    tmp.draw()
    img = Image.fromarray(np.asarray(tmp.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return img.resize((width, LEGEND_H), Image.Resampling.LANCZOS) \
        if img.size != (width, LEGEND_H) else img


# --- the figure --------------------------------------------------------------------------

def make(rows: Sequence[Case], out: Path, log: Any = print, panel: int = PANEL
         ) -> dict[str, Any]:
    """Run every case, draw its panels, write ``out/lines_gallery.png`` and ``.json``.

    Returns
    -------
    dict
        The JSON record as written (:func:`paper_figures.common.clean`: floats to six
        significant digits): caption, per-panel numbers (``rows``, in order, each with its
        ``panels``), the colour scale and the image's size.
    """
    results = []
    for case in rows:
        t0 = time.perf_counter()
        r = voroskel.extract(case.mesh)
        results.append((r, time.perf_counter() - t0))
        log(f"{case.title}: {len(r.vertices):,} vertices, {results[-1][1]:.1f} s")
    colors = StrengthColors([p.strength for r, _ in results
                             for p in (*r.ridge_lines, *r.ravine_lines)])
    zoomed = [(r, case.view) for (r, _), case in zip(results, rows, strict=True)
              if case.zoom]
    zoom = pick_zoom([r for r, _ in zoomed], zoomed[0][1]) if zoomed else None
    images, titles, record_rows = [], [], []
    for case, (r, wall) in zip(rows, results, strict=True):
        ring = zoom if case.zoom else None
        chains, curves = chain_numbers(r), curve_numbers(r)
        jobs: list[tuple[str, Any, tuple[Any, ...], dict[str, Any]]] = [
            ("0.4: edge chains", chain_panel, (None, ring), chains),
            ("0.5: sub-edge curves", curve_panel, (colors, None, ring), curves)]
        tit = [f"{case.title} · 0.4: edge chains ({chains['polylines']})",
               f"{case.title} · 0.5: sub-edge curves ({curves['polylines']})"]
        if case.zoom and zoom is not None:
            where = {"zoom_center": zoom.center.tolist(), "zoom_radius_h": ZOOM_RADIUS_H}
            jobs += [("zoom, 0.4: edge chains", chain_panel, (zoom,), where),
                     ("zoom, 0.5: sub-edge curves", curve_panel, (colors, zoom), where)]
            tit += ["zoom · 0.4: edge chains on the subdivided mesh",
                    "zoom · 0.5: sub-edge curves on the input mesh"]
        imgs, panels = [], []
        for name, draw, args, numbers in jobs:
            t = time.perf_counter()
            imgs.append(draw(r, case.view, panel, *args))
            panels.append({"panel": name, **numbers, "extract_seconds": round(wall, 2),
                           "render_seconds": round(time.perf_counter() - t, 2)})
        log(f"  {case.title}: chains {chains['polylines']} (median "
            f"{chains['median_length_h']:.1f} h), curves {curves['polylines']} (median "
            f"{curves['median_length_h']:.1f} h)")
        images.append(imgs)
        titles.append(tit)
        record_rows.append({"mesh": case.title, "vertices": len(r.vertices),
                            "line_vertices": len(r.line_vertices), "lines_on": r.lines_on,
                            "subdivision_rounds": r.stats["subdivision_rounds"],
                            "panels": panels})
    grid = c.compose(images, titles, gap=GAP, title_size=TITLE_SIZE)
    canvas = Image.new("RGB", (grid.width, grid.height + LEGEND_H), "white")
    canvas.paste(grid, (0, 0))
    canvas.paste(legend(grid.width, colors), (0, grid.height))
    out.mkdir(parents=True, exist_ok=True)
    # RGB, not paper_figures' 256-colour palette: a shared palette bands the colour
    # maps, and the colours are the point
    with atomic_write(out / IMAGE) as fh:
        canvas.save(fh, format="PNG", optimize=True)
    size = (out / IMAGE).stat().st_size
    rec = {
        "image": IMAGE,
        "caption": ("Feature lines of the default (robust) method, one run per mesh. Left: "
                    "the 0.4 output, chains of edges of the Loop-subdivided surface (ridges "
                    "red, ravines blue). Right: the 0.5 sub-edge curves on the input "
                    "surface, each polyline coloured by its strength (log scale, shared by "
                    "all panels; ridges yellow to red, ravines light to dark blue). CAD "
                    f"rows: the same close-up (a ball of {ZOOM_RADIUS_H:g} mean input edge "
                    "lengths on one crease, where the chains are longest against the curve, "
                    "ringed in black on the whole part) of both, with the triangle edges. "
                    "Titles give the number of polylines."),
        "noise": {"percent_of_bbox_diagonal": NOISE_PCT, "seed": SEED},
        "params": "voroskel.Params() (the default, robust method)",
        "strength_scale": {"vmin": colors.vmin, "vmax": colors.vmax, "log": True},
        "size": list(canvas.size), "png_bytes": size,
        "rows": record_rows,
    }
    rec = c.clean(rec)  # what is returned is what is written
    (out / RECORD).write_text(json.dumps(rec, indent=1) + "\n", encoding="utf-8")
    return rec


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m analysis.lines_gallery --data DIR --out DIR``."""
    p = argparse.ArgumentParser(prog="python -m analysis.lines_gallery",
                                description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", default=os.environ.get("VOROSKEL_DATA"),
                   help="folder of the real meshes (default: $VOROSKEL_DATA)")
    p.add_argument("--out", default="analysis/results", help="output folder")
    a = p.parse_args(argv)
    if not a.data or not Path(a.data).is_dir():
        print("analysis.lines_gallery: error: give --data DIR (the meshes)", file=sys.stderr)
        return 2
    try:
        rows = cases(Path(a.data))
    except FileNotFoundError as exc:
        print(f"analysis.lines_gallery: error: {exc}", file=sys.stderr)
        return 2
    rec = make(rows, Path(a.out))
    print(f"wrote {Path(a.out) / IMAGE} ({rec['size'][0]} x {rec['size'][1]} pixels) "
          f"and {Path(a.out) / RECORD}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
