"""Fig. 16: histogram of cos phi after Laplacian smoothing of the inner skeleton.

Smoothing flattens the sharp edges: the tail at cos phi = -1 thins out, so the paper
tightens the hysteresis to T1% and T3% (Fig. 17). The unsmoothed histogram of
Fig. 12 is drawn as an outline for comparison.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from paper_figures import common as c
from voroskel.mesh import properties as prop

ID, NUMBER = "fig16", 16
IMAGE = "fig16_histogram_smoothed.png"


def make(ctx: c.Context) -> dict[str, Any]:
    """Draw the smoothed histogram with T1% and T3% marked; return the record."""
    import matplotlib.pyplot as plt

    params = ctx.params(distance_filter=False)
    r = ctx.run("mannequin", params)
    r0 = ctx.run("mannequin", ctx.params(smooth_iterations=0, distance_filter=False))
    cos = r.inner.array(prop.E_COS_PHI)
    cos0 = r0.inner.array(prop.E_COS_PHI)
    t = r.inner.thresholds
    s, w = t["strong_percentile"], t["weak_percentile"]
    marks = [(t["T_strong"], f"T{s:g}% = {t['T_strong']:.3f}", c.STRONG),
             (t["T_weak"], f"T{w:g}% = {t['T_weak']:.3f}", c.WEAK)]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    c.cos_histogram(axes[0], cos, marks, color="#55a868")
    axes[0].set_title(f"inner skeleton after {params.smooth_iterations} smoothing steps")
    c.cos_histogram(axes[1], cos, marks, log=True, color="#55a868", outline=cos0,
                    outline_label="before smoothing (Fig. 12)")
    axes[1].set_title("same, logarithmic counts, with Fig. 12 outlined")
    c.save_matplotlib(fig, ctx.path(IMAGE))
    f, f0 = cos[np.isfinite(cos)], cos0[np.isfinite(cos0)]
    numbers = {
        "interior edges with cos phi": int(f.size),
        "median cos phi": float(np.median(f)),
        "fraction of edges with cos phi < -0.9 (before -> after)":
            f"{np.mean(f0 < -0.9):.4f} -> {np.mean(f < -0.9):.4f}",
        "fraction of edges with cos phi < 0 (before -> after)":
            f"{np.mean(f0 < 0):.4f} -> {np.mean(f < 0):.4f}",
        "T3% before smoothing (Fig. 12)": float(np.percentile(f0, 3)),
        "T3% after smoothing": float(np.percentile(f, 3)),
        **c.side_numbers(r, "inner"),
    }
    caption = (f"Histogram of cos φ for the inner skeleton of the mannequin after "
               f"{params.smooth_iterations} steps of the Laplacian smoothing flow (step "
               f"{params.smooth_step}, uniform weights). Smoothing destroys sharp edges: "
               f"the peak at cos φ = -1 shrinks (right, compared with the outline of "
               f"Fig. 12) and T3% moves from {np.percentile(f0, 3):.3f} to "
               f"{np.percentile(f, 3):.3f}; the paper therefore uses T{s:g}% and "
               f"T{w:g}% (dashed) on the smoothed skeleton.")
    return c.record(ID, NUMBER, "Histogram of cos φ after smoothing", caption, IMAGE,
                    c.params_record(params, r), numbers)
