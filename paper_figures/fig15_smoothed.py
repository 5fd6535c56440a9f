"""Fig. 15: the mannequin's inner skeleton after the Laplacian smoothing flow."""

from __future__ import annotations

from typing import Any

from paper_figures import common as c
from paper_figures.fig09_skeleton import skeleton_figure

ID, NUMBER = "fig15", 15
IMAGE = "fig15_smoothed.png"


def make(ctx: c.Context) -> dict[str, Any]:
    """Render the smoothed inner skeleton from the views of Fig. 9; return the record."""
    params = ctx.params(distance_filter=False)
    r, numbers = skeleton_figure(ctx, params, IMAGE)
    caption = (f"The inner skeleton of Fig. 9 after {params.smooth_iterations} steps of the "
               f"Laplacian smoothing flow (step {params.smooth_step}, the paper's uniform "
               "neighbour average; the paper gives no count or step, these are "
               "voroskel's defaults), seen from the same three views. The noisy spikes "
               "and ragged rims are gone; the sheets keep their shape.")
    return c.record(ID, NUMBER, "Inner skeleton after Laplacian smoothing", caption, IMAGE,
                    c.params_record(params, r), numbers)
