"""Fig. 18: ridges (white) and ravines (black) on the mannequin at three filtering stages.

Left: hysteresis T3%/T5% on the raw skeletons. Middle: the skeletons smoothed,
hysteresis T1%/T3%. Right: smoothing and the distance filter (T_dist at 40 % for the
inner skeleton, 50 % for the outer one).
"""

from __future__ import annotations

from typing import Any

from paper_figures import common as c

ID, NUMBER = "fig18", 18
IMAGE = "fig18_ridges_mannequin.png"


def make(ctx: c.Context) -> dict[str, Any]:
    """Render the three stages from the front and three-quarter views; return the record."""
    stages = (
        ("no smoothing", ctx.params(smooth_iterations=0, distance_filter=False)),
        ("Laplacian smoothing", ctx.params(distance_filter=False)),
        ("smoothing + distance filter", ctx.params()),
    )
    runs = [(title, p, ctx.run("mannequin", p)) for title, p in stages]
    size = (440, 520)
    rows = [[c.render_features(r, ctx.view("mannequin", v), size=size) for _, _, r in runs]
            for v in ("front", "three_quarter")]
    titles = [[t for t, _, _ in runs], ["", "", ""]]
    c.save_png(c.compose(rows, titles), ctx.path(IMAGE))
    numbers: dict[str, Any] = {}
    for key, (_, _, r) in zip(("left", "middle", "right"), runs, strict=True):
        ti, to = r.inner.thresholds, r.outer.thresholds
        numbers[f"{key}: ridge edges"] = r.inner.counts["kept_edges"]
        numbers[f"{key}: ravine edges"] = r.outer.counts["kept_edges"]
        numbers[f"{key}: inner T_strong / T_weak"] = \
            f"T{ti['strong_percentile']:g}% = {ti['T_strong']:.3f} / " \
            f"T{ti['weak_percentile']:g}% = {ti['T_weak']:.3f}"
        numbers[f"{key}: outer T_strong / T_weak"] = \
            f"T{to['strong_percentile']:g}% = {to['T_strong']:.3f} / " \
            f"T{to['weak_percentile']:g}% = {to['T_weak']:.3f}"
    r = runs[2][2]
    ti, to = r.inner.thresholds, r.outer.thresholds
    numbers["right: inner T_dist (40 %)"] = ti["T_dist"]
    numbers["right: outer T_dist (50 %)"] = to["T_dist"]
    numbers["right: inner hysteresis edges before the distance filter"] = \
        r.inner.counts["hysteresis_edges"]
    numbers["right: outer hysteresis edges before the distance filter"] = \
        r.outer.counts["hysteresis_edges"]
    numbers["bbox diagonal (T_dist units)"] = r.stats["bbox_diagonal"]
    caption = (f"Ridges (white, from the inner skeleton) and ravines (black, from the outer "
               f"one) on the mannequin ({len(r.vertices):,} vertices after two Loop "
               "rounds), front and three-quarter views. Left: no smoothing, hysteresis "
               f"T3%/T5% ({numbers['left: ridge edges']:,} ridge and "
               f"{numbers['left: ravine edges']:,} ravine edges). Middle: Laplacian "
               f"smoothing, T1%/T3% ({numbers['middle: ridge edges']:,} / "
               f"{numbers['middle: ravine edges']:,}). Right: smoothing and the distance "
               f"filter, T_dist = {ti['T_dist']:.1f} (40 %, inner) and {to['T_dist']:.1f} "
               f"(50 %, outer) in model units ({numbers['right: ridge edges']:,} / "
               f"{numbers['right: ravine edges']:,}): the salient features remain.")
    params = {title: c.params_record(p, rr) for title, p, rr in runs}
    return c.record(ID, NUMBER, "Ridges and ravines on the mannequin", caption, IMAGE,
                    params, numbers)
