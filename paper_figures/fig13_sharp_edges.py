"""Fig. 13: the 3 % sharpest edges of the (unsmoothed) inner skeleton of the mannequin."""

from __future__ import annotations

from typing import Any

from paper_figures import common as c
from voroskel.mesh import properties as prop

ID, NUMBER = "fig13", 13
IMAGE = "fig13_sharp_edges.png"


def make(ctx: c.Context) -> dict[str, Any]:
    """Render the strong sharp edges (cos phi < T3%) on the skeleton; return the record."""
    params = ctx.params(smooth_iterations=0, distance_filter=False)
    r = ctx.run("mannequin", params)
    strong = r.inner.array(prop.E_STRONG)
    _, _, ev = c.surface_arrays(r)
    views = ("three_quarter", "side")
    panels = [c.render_skeleton(r, ctx.view("mannequin", v), edge_sets=[(strong, c.STRONG)])
              for v in views]
    c.save_png(c.compose([panels], [["three-quarter view", "side view"]]), ctx.path(IMAGE))
    chains, biggest = c.edge_chains(ev, strong, len(r.vertices))
    t = r.inner.thresholds
    numbers = {
        "T3% (T_strong)": t["T_strong"],
        "edges with cos phi": r.inner.counts["edges_with_cos_phi"],
        "strong edges (cos phi < T3%)": r.inner.counts["strong_edges"],
        "chains of strong edges": chains,
        "edges in the largest chain": biggest,
    }
    caption = (f"The {r.inner.counts['strong_edges']:,} edges of the inner skeleton "
               f"(no smoothing) with cos φ < T3% = {t['T_strong']:.3f}, the 3 % left end "
               "of the histogram of Fig. 12, in red on the skeletal surface (blue front "
               "faces, grey back faces). They trace the rims of the skeletal sheets but "
               f"break into {chains:,} separate pieces.")
    return c.record(ID, NUMBER, "3 % sharpest skeletal edges", caption, IMAGE,
                    c.params_record(params, r), numbers)
