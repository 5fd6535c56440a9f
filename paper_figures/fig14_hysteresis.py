"""Fig. 14: hysteresis thresholding with T3% and T5%, beside the T3% edges of Fig. 13.

Weak edges (cos phi < T5%) are kept when their chain holds a strong one
(cos phi < T3%); the kept chains are longer and fewer than the strong edges alone.
"""

from __future__ import annotations

from typing import Any

from PIL import Image

import voroskel
from paper_figures import common as c
from voroskel.mesh import properties as prop

ID, NUMBER = "fig14", 14
IMAGE = "fig14_hysteresis.png"


def hysteresis_panels(ctx: c.Context, params: voroskel.Params, view: str
                      ) -> tuple[list[Image.Image], voroskel.Result, dict[str, Any]]:
    """Strong edges alone | hysteresis result, on one skeleton, with chain counts."""
    r = ctx.run("mannequin", params)
    strong = r.inner.array(prop.E_STRONG)
    hyst = r.inner.array(prop.E_HYSTERESIS)
    _, _, ev = c.surface_arrays(r)
    n = len(r.vertices)
    v = ctx.view("mannequin", view)
    sets = ([(strong, c.STRONG)], [(hyst & ~strong, c.WEAK), (hyst & strong, c.STRONG)])
    close = c.closeup_frame(ctx, "mannequin", r)
    panels = [c.render_skeleton(r, v, edge_sets=e) for e in sets]
    panels += [c.render_skeleton(r, ctx.view("mannequin", "front"), edge_sets=e, fit=close)
               for e in sets]
    s_chains, s_big = c.edge_chains(ev, strong, n)
    h_chains, h_big = c.edge_chains(ev, hyst, n)
    t, k = r.inner.thresholds, r.inner.counts
    ps, pw = t["strong_percentile"], t["weak_percentile"]
    numbers = {
        f"T{ps:g}% (T_strong)": t["T_strong"],
        f"T{pw:g}% (T_weak)": t["T_weak"],
        "strong edges": k["strong_edges"],
        "weak edges (incl. strong)": k["weak_edges"],
        "kept by hysteresis": k["hysteresis_edges"],
        "weak edges added by hysteresis": k["hysteresis_edges"] - k["strong_edges"],
        "weak edges dropped (no strong edge in chain)": k["weak_edges"] - k["hysteresis_edges"],
        "chains: strong only": s_chains,
        "chains: after hysteresis": h_chains,
        "mean edges per chain: strong only": k["strong_edges"] / max(s_chains, 1),
        "mean edges per chain: after hysteresis": k["hysteresis_edges"] / max(h_chains, 1),
        "largest chain: strong only": s_big,
        "largest chain: after hysteresis": h_big,
    }
    return panels, r, numbers


def make(ctx: c.Context) -> dict[str, Any]:
    """Render T3% edges | hysteresis T3%/T5%; return the record."""
    params = ctx.params(smooth_iterations=0, distance_filter=False)
    panels, r, numbers = hysteresis_panels(ctx, params, "three_quarter")
    panels[0] = c.annotate(panels[0], ["red: cos φ < T3%"])
    panels[1] = c.annotate(panels[1], ["red: strong (cos φ < T3%)",
                                       "amber: weak (T3% ≤ cos φ < T5%), kept"])
    c.save_png(c.compose([panels[:2], panels[2:]],
                         [["T3% only (Fig. 13)", "hysteresis T3% / T5%"],
                          ["close-up, front view", "close-up, front view"]]),
               ctx.path(IMAGE))
    caption = (f"Left: the strong edges of Fig. 13 ({numbers['strong edges']:,} edges in "
               f"{numbers['chains: strong only']:,} chains). Right: hysteresis "
               f"thresholding keeps the weak edges (cos φ < T5% = "
               f"{numbers['T5% (T_weak)']:.3f}, amber) whose chain of weak edges holds a "
               f"strong one: {numbers['kept by hysteresis']:,} edges in "
               f"{numbers['chains: after hysteresis']:,} chains, "
               f"{numbers['mean edges per chain: after hysteresis']:.1f} edges per chain "
               f"instead of {numbers['mean edges per chain: strong only']:.1f}, which is "
               "the better connectivity the paper shows. Inner skeleton of the "
               "mannequin, no smoothing; bottom row: the face part, from the front.")
    return c.record(ID, NUMBER, "Hysteresis with T3% and T5%", caption, IMAGE,
                    c.params_record(params, r), numbers)
