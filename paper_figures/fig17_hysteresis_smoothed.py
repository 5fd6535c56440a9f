"""Fig. 17: hysteresis with T1% and T3% on the smoothed inner skeleton of the mannequin."""

from __future__ import annotations

from typing import Any

from paper_figures import common as c
from paper_figures.fig14_hysteresis import hysteresis_panels

ID, NUMBER = "fig17", 17
IMAGE = "fig17_hysteresis_smoothed.png"


def make(ctx: c.Context) -> dict[str, Any]:
    """Render T1% edges | hysteresis T1%/T3% on the smoothed skeleton; return the record."""
    params = ctx.params(distance_filter=False)
    panels, r, numbers = hysteresis_panels(ctx, params, "three_quarter")
    panels[0] = c.annotate(panels[0], ["red: cos φ < T1%"])
    panels[1] = c.annotate(panels[1], ["red: strong (cos φ < T1%)",
                                       "amber: weak (T1% ≤ cos φ < T3%), kept"])
    c.save_png(c.compose([panels[:2], panels[2:]],
                         [["T1% only", "hysteresis T1% / T3%"],
                          ["close-up, front view", "close-up, front view"]]),
               ctx.path(IMAGE))
    caption = (f"Sharp edges of the inner skeleton smoothed by {params.smooth_iterations} "
               "steps of the Laplacian flow (Fig. 15), with the stricter thresholds the "
               f"paper uses after smoothing. Left: cos φ < T1% = "
               f"{numbers['T1% (T_strong)']:.3f} ({numbers['strong edges']:,} edges, "
               f"{numbers['chains: strong only']:,} chains). Right: hysteresis with T1% "
               f"and T3% = {numbers['T3% (T_weak)']:.3f}: {numbers['kept by hysteresis']:,} "
               f"edges in {numbers['chains: after hysteresis']:,} chains. These are the "
               "edges whose surface edges become the ridges of Fig. 18 (middle). Bottom "
               "row: the face part, from the front.")
    return c.record(ID, NUMBER, "Hysteresis with T1% and T3% after smoothing", caption, IMAGE,
                    c.params_record(params, r), numbers)
