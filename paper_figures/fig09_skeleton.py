"""Fig. 9: the mannequin's inner skeleton, reconstructed from its poles as a two-sided surface."""

from __future__ import annotations

from typing import Any

import numpy as np

import voroskel
from paper_figures import common as c
from voroskel.output import compact_skeleton

ID, NUMBER = "fig09", 9
IMAGE = "fig09_skeleton.png"


def skeleton_figure(ctx: c.Context, params: voroskel.Params, image: str
                    ) -> tuple[voroskel.Result, dict[str, Any]]:
    """Render the inner skeleton from three views; return the run and its numbers."""
    r = ctx.run("mannequin", params)
    views = (("front", "front view"), ("three_quarter", "three-quarter view"),
             ("side", "side view"))
    panels = [c.render_skeleton(r, ctx.view("mannequin", v), size=(440, 540))
              for v, _ in views]
    c.save_png(c.compose([panels], [[t for _, t in views]]), ctx.path(image))
    a = compact_skeleton(r, "inner")
    X, F, sv = a["V"], a["F"], a["surface_vertex"]
    V = np.array(r.vertices)
    numbers = {
        "surface vertices": len(r.vertices),
        "surface triangles": len(r.faces),
        "inner poles (skeletal vertices)": len(X),
        "skeletal triangles": len(F),
        "median inner radius / bbox diagonal":
            float(np.median(np.linalg.norm(X - V[sv], axis=1))
                  / np.linalg.norm(np.ptp(V, axis=0))),
        "skeletal triangles not drawn (outside the surface's box)":
            c.clipped_triangles(r, "inner"),
    }
    return r, numbers


def make(ctx: c.Context) -> dict[str, Any]:
    """Render the unsmoothed inner skeleton; return the record."""
    params = ctx.params(smooth_iterations=0, distance_filter=False)
    r, numbers = skeleton_figure(ctx, params, IMAGE)
    clipped = numbers["skeletal triangles not drawn (outside the surface's box)"]
    caption = (f"Inner skeleton of the {ctx.sources['mannequin'].label} after two Loop "
               f"rounds ({numbers['surface vertices']:,} vertices): each surface triangle "
               "gives the triangle of its three inner Voronoi poles, a two-sided surface "
               f"of {numbers['skeletal triangles']:,} triangles (blue: front faces, grey: "
               f"back faces; no smoothing). The {clipped:,} triangles that reach outside "
               "the surface's bounding box, spikes from the open boundary at the neck, "
               "are not drawn.")
    return c.record(ID, NUMBER, "Inner skeleton as a two-sided surface", caption, IMAGE,
                    c.params_record(params, r), numbers)
