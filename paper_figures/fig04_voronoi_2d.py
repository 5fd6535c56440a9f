"""Fig. 4: points sampled uniformly along a closed 2D curve and their Voronoi diagram.

In 2D the Voronoi vertices of a dense uniform sampling approximate the skeleton
(inside the curve) and the outer skeleton (outside) well; in 3D only the poles do
(Fig. 5).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.path import Path as MplPath
from scipy.spatial import Voronoi

from paper_figures import common as c

ID, NUMBER = "fig04", 4
IMAGE = "fig04_voronoi_2d.png"


def curve(t: np.ndarray) -> np.ndarray:
    """A smooth closed non-convex curve (a bean with a dent), parameter t in [0, 2pi)."""
    r = 1.0 + 0.28 * np.cos(3 * t) + 0.12 * np.sin(2 * t)
    return np.column_stack([1.3 * r * np.cos(t), r * np.sin(t)])


def uniform_samples(n: int) -> np.ndarray:
    """``n`` points equally spaced in arc length along :func:`curve`."""
    t = np.linspace(0.0, 2 * np.pi, 20_001)
    P = curve(t)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
    target = np.arange(n) * (s[-1] / n)
    return curve(np.interp(target, s, t))


def make(ctx: c.Context) -> dict[str, Any]:
    """Draw the samples, the curve and the Voronoi edges; return the record."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    n = ctx.curve_points
    P = uniform_samples(n)
    vor = Voronoi(P)
    ridges = np.array(vor.ridge_vertices)
    finite = (ridges >= 0).all(axis=1)
    segs = vor.vertices[ridges[finite]]
    fine = curve(np.linspace(0, 2 * np.pi, 2000))
    inside_v = MplPath(fine).contains_points(vor.vertices)
    mid_inside = MplPath(fine).contains_points(segs.mean(axis=1))
    # unbounded ridges: rays from their finite vertex, along the normal of the two
    # samples' segment that points away from the samples' centre
    pts = vor.ridge_points[~finite]
    rv = ridges[~finite]
    start = vor.vertices[rv.max(axis=1)]  # the finite one (the other is -1)
    tang = P[pts[:, 1]] - P[pts[:, 0]]
    normal = np.column_stack([-tang[:, 1], tang[:, 0]])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    side = np.einsum("ij,ij->i", P[pts].mean(axis=1) - P.mean(axis=0), normal)
    normal *= np.where(side < 0, -1.0, 1.0)[:, None]
    far = 4.0 * np.ptp(P, axis=0).max()
    rays = np.stack([start, start + normal * far], axis=1)

    fig, ax = plt.subplots(figsize=(7.2, 5.6), constrained_layout=True)
    ax.plot(fine[:, 0], fine[:, 1], color="0.75", lw=1.0, label="curve")
    ax.add_collection(LineCollection(segs[mid_inside], colors=c.INNER, lw=0.8, alpha=0.7,
                                     label="Voronoi edges inside"))
    ax.add_collection(LineCollection(np.concatenate([segs[~mid_inside], rays]),
                                     colors=c.OUTER, lw=0.8, alpha=0.6,
                                     label="Voronoi edges outside"))
    Vv = vor.vertices
    ax.plot(Vv[inside_v, 0], Vv[inside_v, 1], ".", ms=4, color=c.INNER,
            label="Voronoi vertices inside")
    ax.plot(Vv[~inside_v, 0], Vv[~inside_v, 1], ".", ms=4, color=c.OUTER,
            label="Voronoi vertices outside")
    ax.plot(P[:, 0], P[:, 1], "o", ms=3.2, color="black", label=f"{n} samples")
    lo, hi = fine.min(axis=0), fine.max(axis=0)
    pad = 0.45 * (hi - lo)
    ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
    ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title("Voronoi diagram of points uniformly distributed along a curve")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    c.save_matplotlib(fig, ctx.path(IMAGE))
    step = np.linalg.norm(np.diff(np.vstack([P, P[:1]]), axis=0), axis=1)
    numbers = {
        "samples": n,
        "sample spacing (arc length)": float(step.mean()),
        "spacing max/min": float(step.max() / step.min()),
        "Voronoi vertices": len(vor.vertices),
        "Voronoi vertices inside the curve": int(inside_v.sum()),
        "Voronoi edges (finite / unbounded)": f"{int(finite.sum())} / {int((~finite).sum())}",
    }
    caption = (f"{n} points spaced uniformly in arc length along a smooth closed curve "
               "(black) and their Voronoi diagram, computed with scipy.spatial.Voronoi: "
               "edges and vertices inside the curve in blue, outside in red (unbounded "
               "edges drawn as rays). The Voronoi vertices lie along the curve's skeleton: "
               "inside, three branches reaching into the bulges; outside, the outer "
               "skeleton in the dents. The edges between neighbouring samples cross the "
               "curve at right angles.")
    return c.record(ID, NUMBER, "Voronoi diagram of a uniformly sampled 2D curve", caption,
                    IMAGE, {"samples": n, "curve": "r(t) = 1 + 0.28 cos 3t + 0.12 sin 2t, "
                            "x scaled by 1.3"}, numbers)
