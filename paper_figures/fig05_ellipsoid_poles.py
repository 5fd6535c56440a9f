"""Fig. 5: points on an ellipsoid with all their Voronoi vertices (left) and the poles (right).

The inner skeleton of the ellipsoid x²/a² + y²/b² + z²/c² = 1 is the flat region
z = 0, x²/A² + y²/B² <= 1 with A = (a² - c²)/a, B = (b² - c²)/b. Most Voronoi
vertices are far from it; the inner poles lie on it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from paper_figures import common as c
from voroskel.datasets import shapes
from voroskel.mesh import properties as prop
from voroskel.skeleton import voronoi

ID, NUMBER = "fig05", 5
IMAGE = "fig05_ellipsoid_poles.png"


def medial_ellipse(n: int = 200) -> np.ndarray:
    """The rim of the ellipsoid's medial region, as a closed polyline (n + 1, 3)."""
    a, b, cc = c.ELLIPSOID_AXES
    A, B = (a * a - cc * cc) / a, (b * b - cc * cc) / b
    t = np.linspace(0, 2 * np.pi, n + 1)
    return np.column_stack([A * np.cos(t), B * np.sin(t), np.zeros_like(t)])


def make(ctx: c.Context) -> dict[str, Any]:
    """Render samples + Voronoi vertices | samples + poles; return the record."""
    params = ctx.params(subdivide=0, smooth_iterations=0, distance_filter=False)
    V, F = ctx.sources["ellipsoid"].mesh
    a, b, cc = c.ELLIPSOID_AXES
    tet = voronoi.delaunay(V, c.BACKEND)
    centers, _, ok = voronoi.circumcenters(V, tet.tets)
    r = ctx.run("ellipsoid", params)
    inner = r.array(prop.V_POLE_INNER)
    outer = r.array(prop.V_POLE_OUTER)
    box = (np.array([-a, -b, -cc]) * 1.25, np.array([a, b, cc]) * 1.25)
    C = centers[ok]
    shown = c.inside_box(C, box)
    in_ell = ((C / np.array([a, b, cc])) ** 2).sum(axis=1) < 1
    rim = medial_ellipse()
    rim_edges = np.column_stack([np.arange(len(rim) - 1), np.arange(1, len(rim))])
    frame = np.vstack([V, box[0], box[1]])
    outer_shown = outer[c.inside_box(outer, box)]
    rows = []
    for view, size in ((ctx.view("ellipsoid", "front"), (620, 460)),
                       (ctx.view("ellipsoid", "side"), (620, 300))):
        row = []
        for clouds in ([(C[shown], c.OUTER, 4.5)],
                       [(inner, c.INNER, 5.0), (outer_shown, c.OUTER, 5.0)]):
            sc = c.Scene(size)
            sc.surface(V, F, "#d8d8d8", opacity=0.2, specular=0.0)
            sc.points(V, c.POINTS, 3.5)
            for P, col, sz in clouds:
                sc.points(P, col, sz)
            sc.look(frame, view, margin=1.0)
            sc.lines(rim, rim_edges, "#2ca02c", 2.5)
            row.append(sc.image())
        rows.append(row)
    rows[0][0] = c.annotate(rows[0][0], ["black: samples", "red: Voronoi vertices",
                                         "green: rim of the exact skeleton"], size=15)
    rows[0][1] = c.annotate(rows[0][1], ["black: samples", "blue: inner poles",
                                         f"red: outer poles in the box ({len(outer_shown)})"],
                            size=15)
    c.save_png(c.compose(rows, [["samples and all Voronoi vertices",
                                 "samples and Voronoi poles"],
                                ["edge-on (the skeleton is the plane z = 0)", "edge-on"]]),
               ctx.path(IMAGE))
    d_all = shapes.ellipsoid_medial_distance(C[in_ell], a, b, cc)
    # every Voronoi vertex, inside or not (the distance formula holds everywhere)
    near = shapes.ellipsoid_medial_distance(C, a, b, cc) < 0.05 * cc
    near_all, far = float(near.mean()), int((~near).sum())
    d_in = shapes.ellipsoid_medial_distance(inner[np.isfinite(inner).all(axis=1)], a, b, cc)
    numbers = {
        "samples": len(V),
        "Voronoi vertices (Delaunay tetrahedra)": len(tet.tets),
        "degenerate tetrahedra (no centre)": int((~ok).sum()),
        "Voronoi vertices drawn (within 1.25x the ellipsoid's box)": int(shown.sum()),
        "Voronoi vertices inside the ellipsoid": int(in_ell.sum()),
        "inner poles": int(np.isfinite(inner).all(axis=1).sum()),
        "outer poles defined (not on the hull)": int(np.isfinite(outer).all(axis=1).sum()),
        "outer poles within the drawn box": len(outer_shown),
        "median distance to skeleton / c: Voronoi vertices inside": float(np.median(d_all) / cc),
        "median distance to skeleton / c: inner poles": float(np.median(d_in) / cc),
        "fraction within 0.05 c of the skeleton: Voronoi vertices inside":
            float(np.mean(d_all < 0.05 * cc)),
        "fraction within 0.05 c of the skeleton: inner poles": float(np.mean(d_in < 0.05 * cc)),
        "fraction within 0.05 c of the skeleton: all Voronoi vertices": near_all,
    }
    caption = (f"{len(V):,} points spread uniformly over an ellipsoid with semi-axes "
               f"{a:g}, {b:g}, {cc:g} (an icosphere, turned at random with a fixed seed, "
               "then scaled). Its skeleton is the flat region inside the green ellipse. "
               "Left: the Voronoi vertices (circumcentres of the Delaunay tetrahedra) "
               f"within 1.25 times the ellipsoid's box, {int(shown.sum()):,} of "
               f"{len(tet.tets):,}. With this even sampling most of them are near the "
               f"skeleton too, but {far:,} ({1 - near_all:.0%}) are farther than 0.05 c: "
               "those near the surface and outside it. Right: the Voronoi poles, the two "
               "farthest vertices of each Voronoi cell, one on either side; every inner "
               f"pole (blue) is within 0.05 c of the skeleton (median "
               f"{np.median(d_in) / cc:.4f} c). The ellipsoid is convex, so it has no "
               "outer skeleton: all its points are on the convex hull and their outer "
               "poles are at infinity. Bottom: the same, edge-on.")
    return c.record(ID, NUMBER, "Voronoi vertices and poles of an ellipsoid", caption, IMAGE,
                    c.params_record(params, r), numbers)
