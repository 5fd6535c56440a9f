"""Fig. 12: histogram of cos phi over the inner skeleton of the mannequin (no smoothing).

The paper's point: "the skeletal surface mostly consists of flat parts connected by
sharp edges": a tall peak at cos phi = 1 and a thin tail toward -1, where T3% and T5%
fall.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from paper_figures import common as c
from voroskel.mesh import properties as prop

ID, NUMBER = "fig12", 12
IMAGE = "fig12_histogram.png"


def make(ctx: c.Context) -> dict[str, Any]:
    """Draw the histogram with T3% and T5% marked; return the record."""
    import matplotlib.pyplot as plt

    params = ctx.params(smooth_iterations=0, distance_filter=False)
    r = ctx.run("mannequin", params)
    cos = r.inner.array(prop.E_COS_PHI)
    t = r.inner.thresholds
    s, w = t["strong_percentile"], t["weak_percentile"]
    marks = [(t["T_strong"], f"T{s:g}% = {t['T_strong']:.3f}", c.STRONG),
             (t["T_weak"], f"T{w:g}% = {t['T_weak']:.3f}", c.WEAK)]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    c.cos_histogram(axes[0], cos, marks)
    axes[0].set_title("inner skeleton, no smoothing")
    c.cos_histogram(axes[1], cos, marks, log=True)
    axes[1].set_title("same, logarithmic counts (the left tail)")
    c.save_matplotlib(fig, ctx.path(IMAGE))
    finite = cos[np.isfinite(cos)]
    numbers = {
        "surface vertices": len(r.vertices),
        "interior edges with cos phi": int(finite.size),
        "median cos phi": float(np.median(finite)),
        "fraction of edges with cos phi > 0.9 (flat)": float(np.mean(finite > 0.9)),
        "fraction of edges with cos phi < 0 (folded)": float(np.mean(finite < 0)),
        **c.side_numbers(r, "inner"),
    }
    caption = (f"Histogram of cos φ = n1·n2 over the {finite.size:,} interior edges of the "
               f"inner skeleton of the {ctx.sources['mannequin'].label} after two Loop "
               f"rounds ({len(r.vertices):,} vertices), without smoothing. Dashed: "
               f"T{s:g}% and T{w:g}%, the thresholds of Figs. 13 and 14. Right: the same "
               "counts on a log scale, where the tail below the thresholds is visible.")
    return c.record(ID, NUMBER, "Histogram of cos φ, inner skeleton", caption, IMAGE,
                    c.params_record(params, r), numbers)
