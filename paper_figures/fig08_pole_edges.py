"""Fig. 8: two poles are joined by an edge iff their mesh vertices are joined by a mesh edge.

A close-up on the real mesh: a small patch of the mannequin's surface, the inner
poles of its vertices, and the skeletal triangles that the patch's own connectivity
makes of them. One surface edge and the skeletal edge it gives are highlighted. The
patch is picked where the picture is clearest: where the poles are close to the
surface (a thin part) and the skeletal triangles are about as large as the surface
ones and not folded.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from paper_figures import common as c
from voroskel.mesh import properties as prop

ID, NUMBER = "fig08", 8
IMAGE = "fig08_pole_edges.png"


def ring(F: np.ndarray, seed: int, k: int, n: int) -> np.ndarray:
    """Vertices within ``k`` edges of ``seed`` (sparse adjacency, no Python loop per vertex)."""
    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    A = sp.csr_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    A = ((A + A.T) > 0).astype(np.int8)
    reach = np.zeros(n, dtype=bool)
    reach[seed] = True
    for _ in range(k):  # k sparse products, k is 2 or 3
        reach |= (A @ reach.astype(np.int8)) > 0
    return np.flatnonzero(reach)


def pick_vertex(r: Any) -> int:
    """The vertex whose 1-ring maps to the clearest skeletal patch (see the module doc)."""
    V, F, ev = c.surface_arrays(r)
    X = c.skeleton_points(r)
    n = len(V)
    Xf = np.where(np.isfinite(X), X, 0.0)
    ns = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    nk = np.cross(Xf[F[:, 1]] - Xf[F[:, 0]], Xf[F[:, 2]] - Xf[F[:, 0]])
    a_s, a_k = np.linalg.norm(ns, axis=1), np.linalg.norm(nk, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        agree = np.einsum("ij,ij->i", ns, nk) / (a_s * a_k)
        size = np.minimum(a_k / a_s, a_s / a_k)
    face_score = np.where(np.isfinite(agree) & (agree > 0.9) & r.inner.array(prop.F_VALID),
                          np.nan_to_num(size), 0.0)
    score = np.full(n, np.inf)
    np.minimum.at(score, F.ravel(), np.repeat(face_score, 3))
    el = np.linalg.norm(V[ev[:, 0]] - V[ev[:, 1]], axis=1)
    mean_edge = np.bincount(ev.ravel(), np.repeat(el, 2), n) / np.maximum(
        np.bincount(ev.ravel(), minlength=n), 1)
    rad = r.array(prop.V_RADIUS_INNER) / mean_edge
    score[~(np.nan_to_num(rad, nan=np.inf) < 4.0)] = 0.0  # poles near: short connectors
    # facing away from the centre, so the overview can show where the patch is
    out = V - V.mean(axis=0)
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    score[np.einsum("ij,ij->i", r.array(prop.V_NORMAL), out) < 0.5] = 0.0
    score[~np.isfinite(score)] = 0.0
    return int(np.argmax(score))


def make(ctx: c.Context) -> dict[str, Any]:
    """Render the patch, its poles and the skeletal patch; return the record."""
    params = ctx.params(smooth_iterations=0, distance_filter=False)
    r = ctx.run("mannequin", params)
    V, F, ev = c.surface_arrays(r)
    X = c.skeleton_points(r)
    valid = r.inner.array(prop.V_VALID)
    seed = pick_vertex(r)
    verts = ring(F, seed, 2, len(V))
    inpatch = np.zeros(len(V), dtype=bool)
    inpatch[verts] = True
    tri = F[inpatch[F].all(axis=1) & valid[F].all(axis=1)]
    pe = ev[inpatch[ev].all(axis=1)]
    # the highlighted pair: the seed's edge whose skeletal edge is longest (best seen)
    mine = pe[(pe == seed).any(axis=1)]
    hl = mine[np.argmax(np.linalg.norm(X[mine[:, 0]] - X[mine[:, 1]], axis=1))]
    conn = np.column_stack([verts, len(V) + verts])
    both = np.vstack([V, X])
    # side-on to the patch, a little from above: surface on top, poles below
    nrm = r.array(prop.V_NORMAL)[seed]
    tang = np.cross(nrm, [0.0, 0.0, 1.0] if abs(nrm[2]) < 0.9 else [1.0, 0.0, 0.0])
    view = (tuple(tang / np.linalg.norm(tang) + 0.7 * nrm), tuple(nrm))
    sc = c.Scene((700, 560))
    sc.surface(V, tri, c.SURFACE, back=c.SURFACE, smooth=False, opacity=0.85, ambient=0.2)
    sc.surface(X, tri, c.SKELETON, back=c.SKELETON_BACK, smooth=False, ambient=0.2)
    sc.look(np.vstack([V[verts], X[verts]]), view, margin=1.1)
    sc.lines(V, pe, "#6b4f35", 1.5)
    sc.lines(X, pe, "#1f3f66", 1.5)
    sc.lines(both, conn, "#9a9a9a", 1.0)
    sc.lines(both, np.array([[hl[0], len(V) + hl[0]], [hl[1], len(V) + hl[1]]]), "#555555",
             2.5)
    sc.lines(V, hl[None], c.STRONG, 5.0)
    sc.lines(X, hl[None], c.STRONG, 5.0)
    sc.points(V[hl], "black", 12.0)
    sc.points(X[hl], c.INNER, 12.0)
    el = float(np.linalg.norm(V[hl[0]] - V[hl[1]]))

    def beyond(P: np.ndarray) -> np.ndarray:
        """Label spots past each end of an edge, so a label never sits between them."""
        away = P - P.mean(axis=0)
        return P + away / np.linalg.norm(away, axis=1, keepdims=True) * 0.3 * el

    sc.label(np.vstack([beyond(V[hl]), beyond(X[hl])]), ["v1", "v2", "p1", "p2"], size=22)
    close = sc.image()
    # where the patch is: the whole surface, seen from the patch's normal
    sc = c.Scene((440, 560))
    sc.surface(V, F, c.SURFACE)
    lift = r.array(prop.V_NORMAL) * (0.002 * r.stats["bbox_diagonal"])
    sc.lines(V, pe, c.STRONG, 1.5, lift=lift)
    out = V[seed] - V.mean(axis=0)
    sc.look(V, (tuple(out / np.linalg.norm(out) + 0.3 * np.asarray(
        ctx.view("mannequin", "front")[0])), ctx.view("mannequin", "front")[1]))
    where = sc.image()
    c.save_png(c.compose([[where, close]],
                         [["where the patch is (red)",
                           "surface patch (top), its inner poles and their triangles"]]),
               ctx.path(IMAGE))
    numbers = {
        "patch centre (surface vertex)": seed,
        "patch centre position": ", ".join(f"{x:.1f}" for x in V[seed]),
        "patch vertices (2-ring)": len(verts),
        "patch triangles": len(tri),
        "patch edges": len(pe),
        "skeletal edges drawn": len(pe),
        "highlighted surface edge length": float(np.linalg.norm(V[hl[0]] - V[hl[1]])),
        "highlighted skeletal edge length": float(np.linalg.norm(X[hl[0]] - X[hl[1]])),
        "inner radius at v1, v2": f"{np.linalg.norm(X[hl[0]] - V[hl[0]]):.2f}, "
                                  f"{np.linalg.norm(X[hl[1]] - V[hl[1]]):.2f}",
    }
    caption = ("How the skeletal surface is built: the surface vertices v1, v2 joined by a "
               "mesh edge (red, on the clay-coloured patch) have inner Voronoi poles p1, p2 "
               "(blue dots, joined to their vertices by grey segments), and so p1 and p2 "
               "are joined by a skeletal edge (red, on the blue skeletal patch). Every "
               f"triangle of this {len(verts)}-vertex patch of the mannequin (after two "
               "Loop rounds, no smoothing) gives the skeletal triangle of its three poles. "
               "The patch was picked automatically where the poles are near the surface "
               "and the skeletal triangles are about the surface's size and not folded, "
               "so the correspondence is easy to see; the left panel shows where it is.")
    return c.record(ID, NUMBER, "Poles joined along mesh edges", caption, IMAGE,
                    c.params_record(params, r), numbers)

