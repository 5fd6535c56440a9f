"""Fig. 11: the orientation normals n1, n2 of two skeletal triangles sharing an edge e.

An edge is sharp when cos phi = n1 . n2 is close to -1. The figure picks, on the
unsmoothed inner skeleton of the mannequin, an edge with a clearly visible fold
(cos phi near -0.4) between two well-shaped triangles, and shows it close up.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from paper_figures import common as c
from voroskel.mesh import properties as prop

ID, NUMBER = "fig11", 11
IMAGE = "fig11_normals.png"


def min_angles(P: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Smallest interior angle (radians) of each triangle ``P[T]``."""
    a, b, d = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    out = np.full(len(T), np.pi)
    for p, q, s in ((a, b, d), (b, d, a), (d, a, b)):
        u, v = q - p, s - p
        cosang = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1)
                                                * np.linalg.norm(v, axis=1))
        out = np.minimum(out, np.arccos(np.clip(cosang, -1, 1)))
    return out


def pick_edge(r: Any, target: float = -0.4, window: float = 0.2) -> int:
    """The interior skeletal edge with cos phi near ``target`` and the best-shaped triangles."""
    cos = r.inner.array(prop.E_COS_PHI)
    X = c.skeleton_points(r)
    ef = r.edge_faces
    ev = r.edges
    F = r.faces
    length = np.linalg.norm(X[ev[:, 0]] - X[ev[:, 1]], axis=1)
    inside = c.inside_box(X, c.surface_box(r))
    with np.errstate(invalid="ignore"):
        cand = (np.abs(cos - target) < window) & (length >= np.nanmedian(length)) \
            & inside[ev].all(axis=1)
    idx = np.flatnonzero(cand)
    if len(idx) == 0:  # a tiny shape may have no such edge: take the sharpest one
        return int(np.nanargmin(cos))
    Xf = np.where(np.isfinite(X), X, 0.0)
    q = np.minimum(min_angles(Xf, F[ef[idx, 0]]), min_angles(Xf, F[ef[idx, 1]]))
    return int(idx[np.argmax(q)])


def make(ctx: c.Context) -> dict[str, Any]:
    """Render the chosen edge with its two triangles and their normals; return the record."""
    # (a view mostly along e shows the dihedral angle; the tilt shows both faces)
    params = ctx.params(smooth_iterations=0, distance_filter=False)
    r = ctx.run("mannequin", params)
    e = pick_edge(r)
    X = c.skeleton_points(r)
    ev = r.edges
    F = r.faces
    ef = r.edge_faces[e]
    N = r.inner.array(prop.F_NORMAL)
    cos = float(r.inner.array(prop.E_COS_PHI)[e])
    t1, t2 = F[ef[0]], F[ef[1]]
    n1, n2 = N[ef[0]], N[ef[1]]
    a, b = X[ev[e, 0]], X[ev[e, 1]]
    L = float(np.linalg.norm(b - a))
    c1, c2 = X[t1].mean(axis=0), X[t2].mean(axis=0)
    # neighbourhood: valid skeletal triangles near the edge, as faint context
    mid = (a + b) / 2
    # view: mostly along the edge, so the fold shows as a V, tilted to show both faces
    u = np.asarray(n1 + n2)
    u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-6 else n1
    d_e = (b - a) / L
    w = np.cross(d_e, u)
    view = (tuple(d_e + 0.1 * u - 0.5 * w), tuple(u))
    sc = c.Scene((620, 560))
    sc.surface(X[t1][None].reshape(3, 3), np.array([[0, 1, 2]]), "#6fa8dc",
               back="#6fa8dc", smooth=False, ambient=0.45)
    sc.surface(X[t2][None].reshape(3, 3), np.array([[0, 1, 2]]), "#f6b26b",
               back="#f6b26b", smooth=False, ambient=0.45)
    arrow = 0.9 * L
    sc.arrow(c1, n1 * arrow, "#1155cc", radius=0.03)
    sc.arrow(c2, n2 * arrow, "#b45f06", radius=0.03)
    fit = np.vstack([X[t1], X[t2], c1 + n1 * arrow, c2 + n2 * arrow])
    sc.look(fit, view, margin=1.25)
    sc.lines(np.vstack([a, b]), np.array([[0, 1]]), "black", 5.0, lift=0.002 * L)
    # triangle labels toward each triangle's far corner, clear of the arrows' feet
    far1 = X[t1[~np.isin(t1, ev[e])][0]]
    far2 = X[t2[~np.isin(t2, ev[e])][0]]
    sc.label(np.vstack([c1 + n1 * arrow * 1.12, c2 + n2 * arrow * 1.12, mid,
                        c1 + 0.45 * (far1 - c1), c2 + 0.45 * (far2 - c2)]),
             ["n1", "n2", "e", "t1", "t2"], size=24)
    close = sc.image()
    # context: where the edge is on the whole skeleton
    vctx = ctx.view("mannequin", "three_quarter")
    SV, SF = c.skeleton_mesh(r)
    sc = c.Scene((420, 560))
    # see-through, so the marked edge shows wherever it is
    sc.surface(SV, SF, c.SKELETON, smooth=False, opacity=0.3, specular=0.0)
    sc.points(mid[None], c.STRONG, 22.0)
    sc.look(c.skeleton_frame(r), vctx)
    where = sc.image()
    c.save_png(c.compose([[where, close]], [["position on the inner skeleton",
                                             f"close-up: cos φ = n1·n2 = {cos:.3f}"]]),
               ctx.path(IMAGE))
    finite = r.inner.array(prop.E_COS_PHI)
    finite = finite[np.isfinite(finite)]
    numbers = {
        "edge index": e,
        "cos phi of the edge": cos,
        "angle phi between n1 and n2 (degrees)": float(np.degrees(np.arccos(cos))),
        "percentile of the edge among all cos phi": float(np.mean(finite < cos) * 100),
        "edge length / bbox diagonal": L / r.stats["bbox_diagonal"],
        "T3% (strong threshold) for comparison": r.inner.thresholds["T_strong"],
    }
    caption = ("Two triangles t1 (blue) and t2 (orange) of the inner skeletal surface of "
               "the mannequin (no smoothing) sharing the edge e (black), with their unit "
               "normals n1 and n2 oriented toward the original surface. Here cos φ = "
               f"n1·n2 = {cos:.3f} (φ = {np.degrees(np.arccos(cos)):.0f}°, the "
               f"{numbers['percentile of the edge among all cos phi']:.1f}th percentile); "
               "an edge is sharp when cos φ is close to -1, below T3% = "
               f"{r.inner.thresholds['T_strong']:.3f} in Fig. 13. The edge was picked "
               "automatically: cos φ near -0.4 and the best-shaped pair of triangles. "
               "Seen nearly along e, the fold shows as a V. Left: where the edge is on "
               "the (see-through) skeleton.")
    return c.record(ID, NUMBER, "Normals of two adjacent skeletal triangles", caption, IMAGE,
                    c.params_record(params, r), numbers)
