"""Fig. 6: a head model and the clouds of its inner and outer Voronoi poles.

The paper uses the Cyberware Venus head; the data folder's ``venus-original.off`` is
in fact the Cyberware Igea head (see its SOURCES.md), which stands in for it. As in
the paper each cloud has its own scale: the outer poles spread far beyond the head.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from paper_figures import common as c
from voroskel.mesh import properties as prop

ID, NUMBER = "fig06", 6
IMAGE = "fig06_head_poles.png"


def make(ctx: c.Context) -> dict[str, Any]:
    """Render head | inner poles | outer poles from one direction; return the record."""
    params = ctx.params()
    r = ctx.run("head", params)
    V, F, _ = c.surface_arrays(r)
    inner = r.array(prop.V_POLE_INNER)
    outer = r.array(prop.V_POLE_OUTER)
    inner = inner[np.isfinite(inner).all(axis=1)]
    outer = outer[np.isfinite(outer).all(axis=1)]
    view = ctx.view("head", "three_quarter")
    size = (520, 560)
    sc = c.Scene(size)
    sc.surface(V, F, c.SURFACE)
    sc.look(V, view)
    panels = [sc.image()]
    # each cloud framed by its bulk (inner: 1st to 99th percentile per axis, outer:
    # 5th to 95th): outer poles of nearly flat regions lie hundreds of head sizes away
    shown = {}
    q = {"inner": 1.0, "outer": 5.0}
    for name, P, col in (("inner", inner, c.INNER), ("outer", outer, c.OUTER)):
        box = c.robust_box(P, q[name])
        lo, hi = box.min(axis=0), box.max(axis=0)
        shown[name] = int(c.inside_box(P, (lo, hi)).sum())
        # leave out the far-flung ones (they are off the frame anyway): with them the
        # depth range is so deep that the near clipping plane cuts the whole cloud
        mid, half = (lo + hi) / 2, (hi - lo) / 2
        sc = c.Scene(size)
        sc.points(P[c.inside_box(P, (mid - 3 * half, mid + 3 * half))], col, 2.0)
        sc.look(box, view)
        panels.append(sc.image())
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    ext_in = float(np.linalg.norm(np.ptp(c.robust_box(inner, q["inner"]), axis=0)))
    ext_out = float(np.linalg.norm(np.ptp(c.robust_box(outer, q["outer"]), axis=0)))
    c.save_png(c.compose([panels], [[ctx.sources["head"].name,
                                     f"inner poles (frame {ext_in / diag:.2f} x head)",
                                     f"outer poles (frame {ext_out / diag:.1f} x head)"]]),
               ctx.path(IMAGE), colors=128)  # point clouds compress badly: fewer colours
    n_hull = int(r.array(prop.V_ON_HULL).sum())
    numbers = {
        "surface vertices": len(V),
        "inner poles": len(inner),
        "outer poles": len(outer),
        "vertices on the convex hull (outer pole at infinity)": n_hull,
        "inner poles in the frame box (1st-99th percentile)": shown["inner"],
        "outer poles in the frame box (5th-95th percentile)": shown["outer"],
        "frame diagonal / head diagonal: inner": ext_in / diag,
        "frame diagonal / head diagonal: outer": ext_out / diag,
        "median inner radius / head diagonal":
            float(np.nanmedian(r.array(prop.V_RADIUS_INNER)) / diag),
        "median outer radius / head diagonal":
            float(np.nanmedian(r.array(prop.V_RADIUS_OUTER)) / diag),
    }
    caption = (f"The {ctx.sources['head'].label}, {len(V):,} vertices, and the clouds of its "
               f"{len(inner):,} inner and {len(outer):,} outer Voronoi poles, seen from the "
               "same direction but, as in the paper, at different scales: each cloud is "
               "framed by the box between low and high percentiles of its coordinates "
               "(1st-99th inner, 5th-95th outer; the outer frame is "
               f"{ext_out / diag:.1f} times the head's size). The paper shows the Cyberware "
               "Venus head; that model is not available and the file venus-original.off is "
               f"the Igea head (see SOURCES.md). The {n_hull:,} "
               "vertices on the convex hull have no outer pole (it is at infinity).")
    return c.record(ID, NUMBER, "Inner and outer poles of a head", caption, IMAGE,
                    c.params_record(params, r), numbers)
