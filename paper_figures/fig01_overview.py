"""Fig. 1: the mannequin head, its inner skeleton and its ridges and ravines, side by side."""

from __future__ import annotations

from typing import Any

import numpy as np

from paper_figures import common as c

ID, NUMBER = "fig01", 1
IMAGE = "fig01_overview.png"


def make(ctx: c.Context) -> dict[str, Any]:
    """Render surface | smoothed inner skeleton | features, one view; return the record."""
    params = ctx.params()
    r = ctx.run("mannequin", params)
    view = ctx.view("mannequin", "three_quarter")
    V, F, _ = c.surface_arrays(r)
    frame = V  # one frame for the three panels, so they can be compared
    sc = c.Scene()
    sc.surface(V, F, c.SURFACE)
    sc.look(frame, view)
    panels = [sc.image(), c.render_skeleton(r, view, fit=frame),
              c.render_features(r, view, fit=frame)]
    c.save_png(c.compose([panels], [[ctx.sources["mannequin"].name, "inner skeleton",
                                      "ridges (white) and ravines (black)"]]),
               ctx.path(IMAGE))
    X, SF = c.skeleton_mesh(r)
    numbers = {
        "input vertices": r.stats["repaired_vertices"],
        "vertices after Loop subdivision": len(r.vertices),
        "subdivision rounds": r.stats["subdivision_rounds"],
        "inner skeletal vertices / triangles": f"{len(X):,} / {len(SF):,}",
        "ridge edges": r.inner.counts["kept_edges"],
        "ravine edges": r.outer.counts["kept_edges"],
        "ridge polylines": len(r.ridges),
        "ravine polylines": len(r.ravines),
        "surface edges that are ridge or ravine": float(
            (r.inner.counts["kept_edges"] + r.outer.counts["kept_edges"])
            / len(r.edges)),
        "mean ridge polyline length (edges)":
            float(np.mean([len(p) - 1 for p in r.ridges])) if r.ridges else 0.0,
    }
    caption = (f"The {ctx.sources['mannequin'].label}, Loop-subdivided twice to "
               f"{len(r.vertices):,} vertices; its inner skeleton (smoothed, "
               "Fig. 15); and the ridges (white) and ravines (black) of its skeletal "
               "edges, with the paper's full method (smoothing, hysteresis T1%/T3%, "
               "distance filter 40 %/50 %, Fig. 18 right).")
    return c.record(ID, NUMBER, "Mannequin, inner skeleton, ridges and ravines", caption,
                    IMAGE, c.params_record(params, r), numbers)
