"""Sub-edge feature lines: the robust detectors' edge chains as smooth curves on the
surface they were found on.

The detectors (:mod:`voroskel.robust`) mark edges of the input mesh; their chains are
staircases through its vertices. Each detector also fits where its feature really is,
near every vertex it marks: the crest detector the zero crossing of the extremality
``e = dk/ds`` along the principal direction (the Newton step ``-e / k_ss`` of its crest
field), the crease detector the kink of its best wedge (the offset ``δ`` across the
crease). :func:`feature_lines` moves every chain point there and keeps it on the
surface.

Method (parameters: :class:`voroskel.params.LineParams`, lengths in ``h``)
--------------------------------------------------------------------------
1. **Whole curves**: chain ends (feature degree 1) at most ``gap`` apart whose end
   directions (over the last ``end_edges`` edges of their chains) both point at the
   other end within ``gap_cos`` are joined, closest pairs first, each end once
   (:func:`voroskel.robust.curves.facing_pairs`, the crest detector's rule); two ends of
   one chain may join (a loop closing). Then the
   chains (:func:`voroskel.mesh.adjacency.polylines`), straight through junctions
   that turn by less than ``through_deg``; a junction stays a shared point of the
   curves that meet there.
2. **Sub-edge points**: every chain vertex moves by its detector's fitted
   displacement toward the feature (at most ``max_shift``; junctions do not move,
   nor do the vertices of exact creases, which lie on the crease already) and is
   projected onto the triangles around it (:func:`voroskel.lines.project.project_near`):
   a point of a triangle, with its barycentric coordinates.
3. **Light smoothing**: ``smooth_rounds`` times, every interior point (two curve
   neighbours) of a crest goes ``smooth_weight`` of the way to the mean of its
   neighbours and is projected back onto the surface; ends and junctions stay, and so
   do crease points (unless ``smooth_creases``): their wedge fit already averages over
   its ball, and smoothing them measurably lost F1 on noisy CAD parts.
4. **Strength and selection**: each polyline's strength is the per-vertex feature
   strength integrated over its length in edge lengths
   (:func:`voroskel.lines.polyline.line_strength`); polylines below ``min_strength``
   go (the sensitivity divides it, :meth:`voroskel.params.RobustParams.scaled`), and
   so do their edges from the edge masks.

With ``placement="edges"`` steps 2-3 are skipped: the points are the chain vertices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from voroskel.lines.polyline import KINDS, Polyline, line_strength, vertex_corners
from voroskel.lines.project import project_near, vertex_faces
from voroskel.mesh.adjacency import Topology, polylines
from voroskel.mesh.orientation import row_norms
from voroskel.params import LineParams
from voroskel.robust.curves import facing_pairs


@dataclass(frozen=True)
class FeatureLines:
    """The polylines of one mesh and the edges they keep.

    Attributes
    ----------
    ridges, ravines : list of Polyline
        On the mesh the detectors ran on (``faces`` and ``bary`` index its triangles,
        ``index`` its vertices).
    ridge, ravine : (m,) bool arrays
        The given edge masks without the edges of the polylines that went.
    info : dict
        Counts for the summary: bridges, polylines, points, dropped lines, the mean
        move of a point off its vertex (in ``h``).
    """

    ridges: list[Polyline]
    ravines: list[Polyline]
    ridge: np.ndarray
    ravine: np.ndarray
    info: dict[str, float]


def join_ends(V: np.ndarray, e: np.ndarray, n: int, gap: float, gap_cos: float,
              through_deg: float, end_edges: int) -> np.ndarray:
    """Pairs of chain ends to join (step 1 of the module doc).

    Parameters
    ----------
    V : (n, 3) float array
    e : (k, 2) int array
        Feature edges of one kind.
    n : int
    gap : float
        Largest gap, mesh units.
    gap_cos : float
    through_deg : float
        As for :func:`voroskel.mesh.adjacency.polylines`.
    end_edges : int
        Edges back from an end over which its direction is taken.

    Returns
    -------
    (b, 2) int array
        Vertex pairs, each vertex at most once
        (:func:`voroskel.robust.curves.facing_pairs`).
    """
    none = np.zeros((0, 2), dtype=np.int64)
    if len(e) == 0 or gap <= 0:
        return none
    deg = np.bincount(e.ravel(), minlength=n)
    chains = polylines(e, np.ones(len(e), dtype=bool), n, V, through_deg)
    size = np.array([len(c) for c in chains])
    flat = np.concatenate(chains)
    start = np.cumsum(size) - size
    step = np.minimum(end_edges, size - 1)
    # both ends of every chain, and the vertex end_edges back along it
    end_v = np.concatenate([flat[start], flat[start + size - 1]])
    inner = np.concatenate([flat[start + step], flat[start + size - 1 - step]])
    open_chain = np.tile(flat[start] != flat[start + size - 1], 2)
    keep = open_chain & (deg[end_v] == 1)  # true ends, not junctions or closed curves
    end_v, inner = end_v[keep], inner[keep]
    d = V[end_v] - V[inner]
    d /= np.maximum(row_norms(d), 1e-300)[:, None]
    a, b = facing_pairs(V[end_v], d, gap, gap_cos)
    return np.stack([end_v[a], end_v[b]], axis=1) if len(a) else none


def _smooth_graph(E: np.ndarray, verts: np.ndarray, n: int) -> sp.csr_matrix:
    """Adjacency of the curve graph ``E`` over the local indices of ``verts``."""
    local = np.full(n, -1, dtype=np.int64)
    local[verts] = np.arange(len(verts))
    a, b = local[E[:, 0]], local[E[:, 1]]
    k = len(verts)
    g = sp.coo_matrix((np.ones(2 * len(a)), (np.r_[a, b], np.r_[b, a])), shape=(k, k))
    g = g.tocsr()
    g.data[:] = 1.0  # a doubled edge (an edge and a bridge) counts once
    return g


def place_points(mesh: Topology, E: np.ndarray, shift: np.ndarray, pinned: np.ndarray,
                 h: float, params: LineParams, incidence: sp.csr_matrix | None = None,
                 smooth: np.ndarray | None = None, corners: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sub-edge positions of the vertices of the curve graph ``E`` (steps 2-3);
    ``smooth`` (n,) bool: the vertices the smoothing may move (default: all);
    ``incidence`` and ``corners``: :func:`~voroskel.lines.project.vertex_faces` and
    :func:`~voroskel.lines.polyline.vertex_corners` of the mesh, if at hand.

    Returns
    -------
    verts : (k,) int array
        The vertices of ``E``, ascending.
    faces, bary, points : arrays
        Where each lies on the surface.
    """
    V, F, n = mesh.V, mesh.F, len(mesh.V)
    verts = np.unique(E)
    g = _smooth_graph(E, verts, n)
    deg = np.diff(g.indptr)
    s = shift[verts]
    length = row_norms(s)
    cap = params.max_shift * h
    s = s * np.where(length > cap, cap / np.maximum(length, 1e-300), 1.0)[:, None]
    stay = pinned[verts] | (deg > 2)
    s[stay] = 0.0
    vf = incidence if incidence is not None else vertex_faces(F, n)
    # a point that does not move is its vertex: no projection needed
    corner = (vertex_corners(F, n) if corners is None else corners)[verts]
    faces, bary, P = corner[:, 0].copy(), np.zeros((len(verts), 3)), V[verts].copy()
    bary[np.arange(len(verts)), corner[:, 1]] = 1.0
    moved = (s != 0).any(axis=1) & (corner[:, 0] >= 0)
    if moved.any():
        f1, b1, p1 = project_near(V[verts[moved]] + s[moved], verts[moved], V, F, mesh.ring,
                                  vf)
        faces[moved], bary[moved], P[moved] = f1, b1, p1
    movable = (deg == 2) & ~pinned[verts]
    if smooth is not None:
        movable &= smooth[verts]
    lam = params.smooth_weight
    for _ in range(params.smooth_rounds):
        if not movable.any() or lam == 0:
            break
        mean = (g @ P) / np.maximum(deg, 1)[:, None]
        Q = P.copy()
        Q[movable] = (1 - lam) * P[movable] + lam * mean[movable]
        f2, b2, p2 = project_near(Q[movable], verts[movable], V, F, mesh.ring, vf)
        faces[movable], bary[movable], P[movable] = f2, b2, p2
    return verts, faces, bary, P


def feature_lines(mesh: Topology, masks: dict[str, np.ndarray],
                  shifts: dict[str, np.ndarray], pinned: np.ndarray, strength: np.ndarray,
                  h: float, params: LineParams, through_deg: float,
                  creases: np.ndarray | None = None) -> FeatureLines:
    """Sub-edge polylines of the robust detectors' edges (see the module doc).

    Parameters
    ----------
    mesh : Topology
        The mesh the detectors ran on (the masks index ``mesh.ev``).
    masks : dict
        ``"ridge"`` and ``"ravine"``: (m,) bool edge masks.
    shifts : dict
        ``"ridge"`` and ``"ravine"``: (n, 3) displacement of each vertex toward its
        feature (0 where none was fitted).
    pinned : (n,) bool array
        Vertices already on their feature (exact creases): they neither move nor smooth.
    strength : (n,) float array
        Per-vertex feature strength in seed units
        (:func:`voroskel.robust.detect.feature_strength`).
    h : float
        The edge length of the parameters (the noise-corrected ``h_c``).
    params : LineParams
        After :meth:`voroskel.params.RobustParams.scaled`.
    through_deg : float
        Largest turn of a chain through a junction (degrees).
    creases : (n,) bool array, optional
        The vertices of crease edges: unless ``params.smooth_creases``, the smoothing
        leaves them where their wedge fit put them.

    Returns
    -------
    FeatureLines
    """
    V, F, n = mesh.V, mesh.F, len(mesh.V)
    corner = vertex_corners(F, n)
    vf = vertex_faces(F, n) if params.placement == "subedge" else None
    out: dict[str, list[Polyline]] = {}
    kept: dict[str, np.ndarray] = {}
    info: dict[str, float] = {"bridges": 0, "dropped_polylines": 0}
    moved, moved_n = 0.0, 0
    for kind in KINDS:
        mask = np.asarray(masks[kind], dtype=bool)
        e = mesh.ev[mask].astype(np.int64)
        bridges = join_ends(V, e, n, params.gap * h, params.gap_cos, through_deg,
                            params.end_edges)
        info["bridges"] += len(bridges)
        E = np.concatenate([e, bridges]) if len(bridges) else e
        lines: list[Polyline] = []
        keep_mask = np.zeros(len(mesh.ev), dtype=bool)
        if len(E) == 0:
            out[kind], kept[kind] = lines, keep_mask
            continue
        chains = polylines(E, np.ones(len(E), dtype=bool), n, V, through_deg)
        if params.placement == "subedge":
            smooth = None if creases is None or params.smooth_creases else ~creases
            verts, faces, bary, P = place_points(mesh, E, shifts[kind], pinned, h, params, vf,
                                                 smooth, corner)
            moved += float(row_norms(P - V[verts]).sum())
            moved_n += len(verts)
        else:
            verts = np.unique(E)
            faces, bary, P = corner[verts, 0], np.zeros((len(verts), 3)), V[verts]
            bary[np.arange(len(verts)), corner[verts, 1]] = 1.0
        local = np.full(n, -1, dtype=np.int64)
        local[verts] = np.arange(len(verts))
        pa, pb = [], []
        for c in chains:
            li = local[c]
            pts = P[li]
            s = line_strength(pts, strength[c], h)
            if s < params.min_strength:
                info["dropped_polylines"] += 1
                continue
            lines.append(Polyline(points=pts, kind=kind, strength=s,
                                  closed=bool(len(c) > 2 and c[0] == c[-1]),
                                  faces=faces[li], bary=bary[li], index=c))
            pa.append(c[:-1])
            pb.append(c[1:])
        if pa:
            rows = mesh.edge_between(np.concatenate(pa), np.concatenate(pb))  # -1: bridge
            keep_mask[rows[rows >= 0]] = True
        out[kind], kept[kind] = lines, keep_mask & mask
    info["polylines"] = len(out["ridge"]) + len(out["ravine"])
    info["points"] = int(sum(len(x) for x in (*out["ridge"], *out["ravine"])))
    info["mean_move_h"] = moved / moved_n / h if moved_n and h > 0 else 0.0
    return FeatureLines(ridges=out["ridge"], ravines=out["ravine"], ridge=kept["ridge"],
                        ravine=kept["ravine"], info=info)
