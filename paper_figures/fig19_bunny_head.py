"""Fig. 19: salient ridges and ravines on complex models: the bunny and the head."""

from __future__ import annotations

from typing import Any

from paper_figures import common as c

ID, NUMBER = "fig19", 19
IMAGE = "fig19_bunny_head.png"


def make(ctx: c.Context) -> dict[str, Any]:
    """Render the features of the bunny and the head with the paper's defaults."""
    params = ctx.params()
    bunny = ctx.run("bunny", params)
    head = ctx.run("head", params)
    size = (560, 560)
    panels = [c.render_features(bunny, ctx.view("bunny", "three_quarter"), size=size,
                                width=2.0),
              c.render_features(head, ctx.view("head", "front"), size=size, width=2.0),
              c.render_features(head, ctx.view("head", "three_quarter"), size=size, width=2.0)]
    b, h = ctx.sources["bunny"].name, ctx.sources["head"].name
    c.save_png(c.compose([panels], [[b, f"{h} (front)", f"{h} (three-quarter)"]]),
               ctx.path(IMAGE))
    numbers: dict[str, Any] = {}
    for name, r in (("bunny", bunny), ("head", head)):
        numbers[f"{name}: vertices"] = len(r.vertices)
        numbers[f"{name}: subdivision rounds"] = r.stats["subdivision_rounds"]
        numbers.update(c.side_numbers(r, "inner", f"{name} inner: "))
        numbers.update(c.side_numbers(r, "outer", f"{name} outer: "))
        numbers[f"{name}: ridge edges"] = r.inner.counts["kept_edges"]
        numbers[f"{name}: ravine edges"] = r.outer.counts["kept_edges"]
    caption = (f"Salient ridges (white) and ravines (black) with the paper's full method "
               "(Laplacian smoothing, hysteresis T1%/T3%, distance filter 40 %/50 %) on "
               f"the {ctx.sources['bunny'].label}, {len(bunny.vertices):,} vertices "
               f"({numbers['bunny: ridge edges']:,} ridge / "
               f"{numbers['bunny: ravine edges']:,} ravine edges), and on the "
               f"{ctx.sources['head'].label}, {len(head.vertices):,} vertices "
               f"({numbers['head: ridge edges']:,} / {numbers['head: ravine edges']:,}). "
               "The paper shows the Cyberware Venus head here; that model is not "
               "available, and the file named venus-original.off is the Igea head "
               "(see the data folder's SOURCES.md).")
    return c.record(ID, NUMBER, "Ridges and ravines on the bunny and the head", caption,
                    IMAGE, c.params_record(params, bunny), numbers)
