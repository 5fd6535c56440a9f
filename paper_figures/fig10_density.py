"""Fig. 10: skeleton quality depends on sampling density.

Left: the mannequin's 689 original points and the inner skeleton of their poles.
Right: after two Loop rounds, 10,883 points, and their inner skeleton.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from paper_figures import common as c
from voroskel.mesh import properties as prop

ID, NUMBER = "fig10", 10
IMAGE = "fig10_density.png"


def points_panel(r: Any, view: c.View, size: tuple[int, int], point_size: float,
                 fit: np.ndarray) -> Any:
    """The surface, light, with its vertices as dark dots lifted just off it."""
    V, F, _ = c.surface_arrays(r)
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    sc = c.Scene(size)
    sc.surface(V, F, "#e9e1d6", specular=0.05)
    sc.points(V + r.array(prop.V_NORMAL) * (0.002 * diag), c.POINTS, point_size)
    sc.look(fit, view)
    return sc.image()


def make(ctx: c.Context) -> dict[str, Any]:
    """Render points and skeleton before and after subdivision; return the record."""
    coarse_p = ctx.params(subdivide=0, smooth_iterations=0, distance_filter=False)
    dense_p = ctx.params(smooth_iterations=0, distance_filter=False)
    coarse, dense = ctx.run("mannequin", coarse_p), ctx.run("mannequin", dense_p)
    view = ctx.view("mannequin", "three_quarter")
    size = (480, 520)
    V = np.array(dense.vertices)
    top = [points_panel(coarse, view, size, 5.0, V), points_panel(dense, view, size, 2.2, V)]
    # one frame for both skeletons, so that their sizes compare
    frame = np.vstack([c.skeleton_frame(coarse), c.skeleton_frame(dense)])
    bottom = [c.render_skeleton(r, view, fit=frame, size=size) for r in (coarse, dense)]
    nc, nd = len(coarse.vertices), len(dense.vertices)
    c.save_png(c.compose([top, bottom],
                         [[f"{nc:,} points (original)",
                           f"{nd:,} points ({dense.stats['subdivision_rounds']} Loop rounds)"],
                          ["inner skeleton", "inner skeleton"]]), ctx.path(IMAGE))
    numbers: dict[str, Any] = {}
    for key, r in (("original", coarse), ("subdivided", dense)):
        cos = r.inner.array(prop.E_COS_PHI)
        f = cos[np.isfinite(cos)]
        numbers[f"{key}: points"] = len(r.vertices)
        numbers[f"{key}: surface triangles"] = len(r.faces)
        numbers[f"{key}: inner poles"] = r.inner.counts["valid_vertices"]
        numbers[f"{key}: skeletal triangles"] = r.inner.counts["valid_faces"]
        numbers[f"{key}: fraction of edges folded (cos phi < 0)"] = float(np.mean(f < 0))
        numbers[f"{key}: fraction of edges flat (cos phi > 0.9)"] = float(np.mean(f > 0.9))
        numbers[f"{key}: skeletal triangles outside the surface's box (not drawn)"] = \
            c.clipped_triangles(r, "inner")
    caption = (f"Left: the original {nc:,} points of the mannequin head and the inner "
               "skeleton reconstructed from their Voronoi poles. Right: the same after "
               f"{dense.stats['subdivision_rounds']} rounds of Loop subdivision, {nd:,} "
               "points, and its inner skeleton. With the sparse sampling the poles are "
               "far from the medial sheets and the skeletal surface is a tangle "
               f"({numbers['original: fraction of edges folded (cos phi < 0)']:.0%} of its "
               "edges folded back, cos φ < 0); the dense sampling gives flat sheets "
               f"({numbers['subdivided: fraction of edges folded (cos phi < 0)']:.0%} "
               "folded). Both skeletons are unsmoothed and drawn at one scale; "
               "triangles reaching outside the surface's box are not drawn.")
    params = {"original": c.params_record(coarse_p, coarse),
              "subdivided": c.params_record(dense_p, dense)}
    return c.record(ID, NUMBER, "Sampling density and skeleton quality", caption, IMAGE,
                    params, numbers)
