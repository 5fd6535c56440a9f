"""Geometric precision, recall, F1, distances and ridge/ravine confusion of feature curves.

Conventions
-----------
* Everything is measured **by length along curves**, not by counting edges, so that
  methods working on different meshes (voroskel subdivides small meshes first) are
  measured alike. The truth is a set of labelled 3D segments (:class:`Truth`); a
  detection is a set of labelled mesh edges with vertex positions.
* Both are sampled densely (:func:`sample_segments`): each segment is cut into pieces
  no longer than ``spacing`` and represented by the pieces' midpoints, each weighted
  by its length. Distances between curves are distances between these samples: the
  truth is sampled at ``h/10`` for distances (error below ``h/20``) and at ``h/4`` for
  recall; detected edges at ``h/4`` for matching (error below ``h/8``) and at ``h/10``
  with their end points for distances.
* ``tol`` and every distance are in units of ``h``, the average edge length of the
  reference (input) mesh, which :class:`Truth` carries.
* **Precision**: the fraction of detected length within ``tol`` of the truth;
  **recall**: the fraction of true length within ``tol`` of a detection; **F1** their
  harmonic mean (0 when both are 0). The *typed* measures (``precision``, ``recall``,
  ``f1``) match ridges only with true ridges and ravines only with true ravines; the
  *untyped* ones (``*_any``) ignore the labels. Per class: ``*_ridge``, ``*_ravine``.
* **Distances**: detected-to-truth (every detected sample to the nearest true sample,
  any label) and truth-to-detected; length-weighted mean and 95th percentile, in ``h``;
  NaN when one side is empty.
* **Confusion**: detected length split by detected label (rows: ridge, ravine) and by
  the label of the nearest true curve within ``tol`` (columns: ridge, ravine, none),
  as fractions of the total detected length. An edge labelled both counts in both rows.
* **One-to-one matched** precision, recall, F1 (:meth:`Evaluator.matched_scores`),
  because the measures above reward bands: labelling every edge of fandisk or
  mechpart a ridge scores F1 0.60–0.64 there (untyped 0.68–0.75), 0.05–0.07 here
  (untyped 0.06–0.08), while a perfect detection keeps 1.
  Detected edges are sampled at ``h/4`` as above; the truth also at ``h/4``, but
  along its curves (:func:`sample_curves`: a truth made of mesh edges is cut exactly
  like the same edges detected, a densely sampled analytic curve gets pieces of about
  ``h/4``, not one per tiny segment). Every sample carries the length it stands for.
  Lengths are matched **one to one, closest pairs first**, between a true and a
  detected sample at most ``tol`` apart (the greedy matching of boundary-detection
  benchmarks such as BSDS, :func:`greedy_match`): the closest pair whose two samples
  both have length left matches the smaller remaining length, until no such pair is
  left. Each unit of true length is thus matched to at most one unit of detected
  length and vice versa, so a second, parallel copy of a correct line stays unmatched.
  For equal weights this is the one-to-one matching of samples; matching lengths
  rather than sample counts keeps detections on finer meshes (voroskel's subdivided
  surface), whose short edges get more, shorter samples, from losing precision.
  Ties in distance are broken by true, then detected sample index. With ``M`` the
  matched length (the same on both sides): **precision** ``M`` over the detected
  length, **recall** ``M`` over the true length, **F1** their harmonic mean. Typed
  (``precision_matched``, ``recall_matched``, ``f1_matched``: ridges only with true
  ridges, ravines with true ravines, an edge labelled both counts in both), untyped
  (``*_matched_any``: an edge labelled both counts once) and per class
  (``*_matched_ridge``, ``*_matched_ravine``; their F1 is NaN without a true curve of
  the class).
* **Curve quality** of a labelling (:func:`curve_quality`; in :meth:`Evaluator.evaluate`
  for the ridges ``ridge_*``, the ravines ``ravine_*`` and their union, unprefixed):
  number of polylines (:func:`voroskel.mesh.adjacency.polylines`: chains split at junctions
  and ends), their median length in edges, the share of single-edge polylines and the
  share of feature vertices with more than two feature edges (bands, ladders, crossings).
  Medians and shares are NaN without a feature edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from voroskel.mesh.adjacency import polylines

RIDGE, RAVINE = 0, 1
LABELS = ("ridge", "ravine")


@dataclass
class Truth:
    """Labelled true feature curves of one shape.

    Attributes
    ----------
    name : str
    segments : (k, 2, 3) float array
        Start and end points of every true segment.
    labels : (k,) int array
        :data:`RIDGE` or :data:`RAVINE` per segment.
    h : float
        Average edge length of the reference mesh: the unit of tolerances and distances.
    description : str
        Where the truth comes from.
    """

    name: str
    segments: np.ndarray
    labels: np.ndarray
    h: float
    description: str = ""

    def length(self, label: int | None = None) -> float:
        """Total length of the true curves (of one label)."""
        seg = self.segments if label is None else self.segments[self.labels == label]
        return float(np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1).sum())

    @classmethod
    def from_polylines(cls, name: str, ridges: list[np.ndarray], ravines: list[np.ndarray],
                       h: float, description: str = "") -> Truth:
        """Truth from point polylines (each (p, 3)) of ridges and ravines."""
        segs, labs = [], []
        for label, lines in ((RIDGE, ridges), (RAVINE, ravines)):
            for p in lines:
                p = np.asarray(p, dtype=np.float64)
                segs.append(np.stack([p[:-1], p[1:]], axis=1))
                labs.append(np.full(len(p) - 1, label))
        seg = np.concatenate(segs) if segs else np.zeros((0, 2, 3))
        lab = np.concatenate(labs) if labs else np.zeros(0, dtype=np.int64)
        return cls(name=name, segments=seg, labels=lab.astype(np.int64), h=float(h),
                   description=description)

    @classmethod
    def from_edges(cls, name: str, V: np.ndarray, edges: np.ndarray, labels: np.ndarray,
                   h: float, description: str = "") -> Truth:
        """Truth from mesh edges ``(k, 2)`` of vertices ``V`` with a label each."""
        seg = np.stack([V[edges[:, 0]], V[edges[:, 1]]], axis=1).astype(np.float64)
        return cls(name=name, segments=seg, labels=np.asarray(labels, dtype=np.int64),
                   h=float(h), description=description)


def sample_segments(P0: np.ndarray, P1: np.ndarray, spacing: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Midpoints of equal pieces no longer than ``spacing`` of every segment.

    Returns
    -------
    points : (N, 3) float array
    weights : (N,) float array
        Length each sample stands for; they sum to the total length.
    owner : (N,) int array
        Segment of every sample.
    """
    P0 = np.asarray(P0, dtype=np.float64).reshape(-1, 3)
    P1 = np.asarray(P1, dtype=np.float64).reshape(-1, 3)
    length = np.linalg.norm(P1 - P0, axis=1)
    n = np.maximum(np.ceil(length / spacing).astype(np.int64), 1)
    owner = np.repeat(np.arange(len(P0)), n)
    start = np.cumsum(n) - n
    k = np.arange(len(owner)) - start[owner]
    t = (k + 0.5) / n[owner]
    points = P0[owner] + t[:, None] * (P1 - P0)[owner]
    return points, (length / n)[owner], owner


def sample_curves(segments: np.ndarray, labels: np.ndarray, spacing: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples about every ``spacing`` along the curves the segments form, per label.

    Every segment at least ``spacing`` long is cut on its own into equal pieces no
    longer than ``spacing`` (as :func:`sample_segments` does, and as detected edges are
    cut). Shorter segments (a densely sampled analytic curve) would each get a sample
    of their own and make the truth much denser than the detection, so the segments are
    chained first (:func:`voroskel.mesh.adjacency.polylines`, per label, split at junctions
    and ends) and every run of consecutive short segments of a chain is grouped into
    stretches of about ``spacing`` of arc length (between ``spacing`` and twice it,
    shorter only at the end of a run), one piece each.

    Parameters
    ----------
    segments : (k, 2, 3) float array
    labels : (k,) int array
    spacing : float

    Returns
    -------
    points : (N, 3) float array
        Midpoints (in arc length) of the pieces.
    weights : (N,) float array
        Length of every piece; per label they sum to the length of its segments.
    labels : (N,) int array
    """
    empty = np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=np.int64)
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3)
    labels = np.asarray(labels, dtype=np.int64)
    if len(seg) == 0:
        return empty
    # segments meet where their end points are equal
    pts, ids = np.unique(seg.reshape(-1, 3), axis=0, return_inverse=True)
    ids = ids.reshape(-1, 2)
    chains, chain_lab = [], []
    proper = ids[:, 0] != ids[:, 1]  # a zero-length segment adds nothing
    for lab in np.unique(labels):
        c = polylines(ids, proper & (labels == lab), len(pts))
        chains += c
        chain_lab += [lab] * len(c)
    if not chains:
        return empty
    size = np.fromiter(map(len, chains), dtype=np.int64, count=len(chains))
    verts = np.concatenate(chains)
    # the chains' steps, concatenated (dropping the jumps from one chain to the next)
    inner = np.ones(len(verts) - 1, dtype=bool)
    inner[np.cumsum(size)[:-1] - 1] = False
    P0, P1 = pts[verts[:-1][inner]], pts[verts[1:][inner]]
    step_chain = np.repeat(np.arange(len(chains)), size - 1)
    length = np.linalg.norm(P1 - P0, axis=1)
    cum = np.cumsum(length)
    before = cum - length  # arc length (over all chains) where every step starts
    # group the steps: a long step alone; short ones in runs, by spacing-wide bins of
    # arc length from the start of their run
    long = length >= spacing
    first = np.r_[True, step_chain[1:] != step_chain[:-1]]
    run_start = first | long | np.r_[False, long[:-1]]
    start_at = np.maximum.accumulate(np.where(run_start, np.arange(len(length)), 0))
    bin_ = np.floor((before - before[start_at] + 0.5 * length) / spacing)
    new = run_start | np.r_[True, bin_[1:] != bin_[:-1]]
    group = np.cumsum(new) - 1
    n_groups = int(group[-1]) + 1
    g_len = np.bincount(group, length, n_groups)
    g_start = before[new]
    # a group of short steps, shorter than twice the spacing, is one piece
    n = np.where(long[new], np.ceil(g_len / spacing), 1).astype(np.int64)
    owner = np.repeat(np.arange(n_groups), n)
    k = np.arange(len(owner)) - (np.cumsum(n) - n)[owner]
    piece = g_len / n
    arc = g_start[owner] + (k + 0.5) * piece[owner]
    # the step containing every arc position, and where in it
    i = np.minimum(np.searchsorted(cum, arc, side="right"), len(length) - 1)
    t = np.clip((arc - before[i]) / np.where(length[i] > 0, length[i], 1.0), 0, 1)
    g_lab = np.asarray(chain_lab, dtype=np.int64)[step_chain[new]]
    return P0[i] + t[:, None] * (P1 - P0)[i], piece[owner], g_lab[owner]


def weighted_quantile(x: np.ndarray, w: np.ndarray, q: float) -> float:
    """The ``q``-quantile (``0..1``) of ``x`` with weights ``w`` (NaN if empty)."""
    if len(x) == 0 or w.sum() <= 0:
        return float("nan")
    o = np.argsort(x)
    c = np.cumsum(w[o])
    return float(x[o][min(np.searchsorted(c, q * c[-1]), len(x) - 1)])


def _f1(p: float, r: float) -> float:
    return 0.0 if p + r <= 0 else 2 * p * r / (p + r)


def _ratio(a: float, b: float) -> float:
    return float(a / b) if b > 0 else float("nan")


def greedy_match(ti: np.ndarray, dj: np.ndarray, len_t: np.ndarray, len_d: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, int]:
    """Match lengths one to one along candidate pairs, closest pairs first.

    Going through the pairs in the given order, each pair whose two samples both have
    length left matches the smaller remaining length of the two. Computed in rounds
    instead of one pair at a time: every sample picks its first pair among those whose
    ends both have length left, and the pairs picked by both their ends are matched at
    once. This gives exactly the sequential result: such a pair comes before every
    other usable pair of either end, so nothing the sequential pass does before it
    touches its samples, and the pairs of one round share no sample. A round matches at
    least the first usable pair and uses up one of its samples, so this ends.

    Parameters
    ----------
    ti, dj : (p,) int arrays
        The true and detected sample of every candidate pair, sorted by increasing
        distance with ties broken (any strict order works).
    len_t, len_d : (nt,), (nd,) float arrays
        Length of every true and detected sample.

    Returns
    -------
    matched_t, matched_d : (nt,), (nd,) float arrays
        Matched length of every sample; both sum to the same total.
    rounds : int
        How many rounds it took (each costs a few passes over the pairs left).
    """
    left_t = np.array(len_t, dtype=np.float64)
    left_d = np.array(len_d, dtype=np.float64)
    ti, dj = np.asarray(ti), np.asarray(dj)
    rank = np.arange(len(ti), dtype=np.int32 if len(ti) < 2**31 - 1 else np.int64)
    none = len(ti)
    first_t = np.full(len(left_t), none, dtype=rank.dtype)
    first_d = np.full(len(left_d), none, dtype=rank.dtype)
    rounds = 0
    # (a pair with a zero-length sample matches nothing and is dropped after its round)
    while len(ti):
        if rounds:
            first_t[ti] = none
            first_d[dj] = none
        rounds += 1
        np.minimum.at(first_t, ti, rank)
        np.minimum.at(first_d, dj, rank)
        acc = (first_t[ti] == rank) & (first_d[dj] == rank)
        at, ad = ti[acc], dj[acc]
        flow = np.minimum(left_t[at], left_d[ad])
        # x - x == 0 exactly, so the smaller side of every matched pair is used up
        left_t[at] -= flow
        left_d[ad] -= flow
        keep = (left_t[ti] > 0) & (left_d[dj] > 0)
        ti, dj, rank = ti[keep], dj[keep], rank[keep]
    return np.asarray(len_t, dtype=np.float64) - left_t, \
        np.asarray(len_d, dtype=np.float64) - left_d, rounds


def curve_quality(edges: np.ndarray, mask: np.ndarray, n_vertices: int) -> dict[str, float]:
    """How curve-like an edge labelling is.

    Parameters
    ----------
    edges : (m, 2) int array
    mask : (m,) bool array
        The labelled edges.
    n_vertices : int

    Returns
    -------
    dict
        ``polylines``: number of polylines (:func:`voroskel.mesh.adjacency.polylines`, chains
        split at junctions and ends); ``median_polyline_edges``: their median length in
        edges; ``single_edge_share``: the share of them that are a single edge;
        ``branching_share``: the share of labelled vertices (those on a labelled edge)
        with more than two labelled edges. All but ``polylines`` are NaN without a
        labelled edge.
    """
    edges = np.asarray(edges)
    mask = np.asarray(mask, dtype=bool)
    nan = float("nan")
    if not mask.any():
        return {"polylines": 0, "median_polyline_edges": nan, "single_edge_share": nan,
                "branching_share": nan}
    lines = polylines(edges, mask, n_vertices)
    n_edges = np.fromiter(map(len, lines), dtype=np.int64, count=len(lines)) - 1
    deg = np.bincount(edges[mask].ravel(), minlength=n_vertices)
    return {"polylines": len(lines), "median_polyline_edges": float(np.median(n_edges)),
            "single_edge_share": float(np.mean(n_edges == 1)),
            "branching_share": float((deg > 2).sum() / (deg > 0).sum())}


class Evaluator:
    """Precomputed matching of one truth against the edges of one detection mesh.

    Thresholding a detector only changes which edges are labelled, so the geometry is
    matched once here and :meth:`scores` costs a few sparse products (the threshold
    sweeps of the comparison rely on it). Only edges that can come within ``tol`` of
    the truth are sampled; :meth:`distances` and :meth:`confusion` sample the labelled
    edges on demand. :meth:`matched_scores` finds and sorts every pair of a true and a
    detected sample within ``tol`` on its first call (about 0.3 s for the 0.8–1 million
    pairs of fandisk or mechpart, on an idle core); each call then only runs the greedy
    matching on the pairs of the labelled edges (10–25 ms for a typical labelling,
    35–55 ms with every edge labelled; two to three times that on a busy machine).
    :func:`evaluate` is the one-shot form.

    Parameters
    ----------
    truth : Truth
    V : (n, 3) float array
        Positions of the detection mesh's vertices *where they are to be judged*
        (for a noisy mesh, the clean positions of the same vertices).
    edges : (m, 2) int array
    tol : float
        Tolerance in units of ``truth.h``.
    """

    def __init__(self, truth: Truth, V: np.ndarray, edges: np.ndarray, tol: float = 2.0
                 ) -> None:
        self.truth, self.tol = truth, float(tol)
        h = truth.h
        self.radius = radius = tol * h
        self.V, self.edges = np.asarray(V, dtype=np.float64), np.asarray(edges)
        P0, P1 = self.V[self.edges[:, 0]], self.V[self.edges[:, 1]]
        self.edge_length = np.linalg.norm(P1 - P0, axis=1)
        self.n_edges = m = len(self.edges)
        tp, tw, town = sample_segments(truth.segments[:, 0], truth.segments[:, 1], h / 10)
        self.true_p, self.true_w = tp, tw
        self.true_lab = truth.labels[town] if len(town) else np.zeros(0, dtype=np.int64)
        self.true_len = np.array([tw[self.true_lab == c].sum() for c in (RIDGE, RAVINE)])
        # recall needs no fine sampling: h/4 pieces (the fine ones serve distances)
        self.rec_p, self.rec_w, rown = sample_segments(truth.segments[:, 0],
                                                       truth.segments[:, 1], h / 4)
        self.rec_lab = truth.labels[rown] if len(rown) else np.zeros(0, dtype=np.int64)
        self.tree = cKDTree(tp) if len(tp) else None
        self.class_tree = [cKDTree(tp[self.true_lab == c]) if (self.true_lab == c).any()
                           else None for c in (RIDGE, RAVINE)]
        # per edge and class: its length within tol of the truth (of that class / any)
        self.within = np.zeros((3, m))
        self.near = sp.csr_matrix((len(self.rec_p), m))
        # for the one-to-one matching: the truth resampled along its curves at h/4 and
        # the detected h/4 samples (position, length, edge); their pairs within tol
        # are found and sorted on first use (:meth:`_match_pairs`)
        self.match_p, self.match_w, self.match_lab = sample_curves(truth.segments,
                                                                   truth.labels, h / 4)
        self.match_len = np.array([self.match_w[self.match_lab == c].sum()
                                   for c in (RIDGE, RAVINE)])
        self._det_p, self._det_w = np.zeros((0, 3)), np.zeros(0)
        self._det_edge = np.zeros(0, dtype=np.int64)
        self._sorted: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        if self.tree is None or m == 0:
            return
        reach = radius + 0.5 * self.edge_length + h  # farther midpoints cannot match
        mid_d, _ = self.tree.query(0.5 * (P0 + P1), distance_upper_bound=float(reach.max()))
        cand = np.flatnonzero(mid_d <= reach)
        dp, dw, down = sample_segments(P0[cand], P1[cand], h / 4)
        down = cand[down]
        hit_any = np.zeros(len(dp), dtype=bool)
        for c in (RIDGE, RAVINE):
            tree = self.class_tree[c]
            if tree is None:
                continue
            d, _ = tree.query(dp, distance_upper_bound=radius * (1 + 1e-12))
            ok = d <= radius
            hit_any |= ok
            self.within[c] = np.bincount(down[ok], dw[ok], m)
        self.within[2] = np.bincount(down[hit_any], dw[hit_any], m)
        # coarse true sample -> detected edges within tol (sparse incidence), for recall
        pairs = cKDTree(self.rec_p).sparse_distance_matrix(cKDTree(dp), radius,
                                                           output_type="ndarray")
        # duplicates (several samples of one edge) just add up: only > 0 matters
        self.near = sp.coo_matrix((np.ones(len(pairs)), (pairs["i"], down[pairs["j"]])),
                                  shape=(len(self.rec_p), m)).tocsr()
        self._det_p, self._det_w, self._det_edge = dp, dw, down

    def _match_pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pairs of a true (:attr:`match_p`) and a detected sample at most ``tol``
        apart, closest first (ties: true, then detected sample index): true sample,
        detected sample, its edge, whether the true sample is a ridge. Computed on
        first use (the labelling does not change them)."""
        if self._sorted is None:
            if len(self.match_p) and len(self._det_p):
                pr = cKDTree(self.match_p).sparse_distance_matrix(
                    cKDTree(self._det_p), self.radius, output_type="ndarray")
            else:
                pr = np.zeros(0, dtype=[("i", np.intp), ("j", np.intp), ("v", np.float64)])
            o = np.lexsort((pr["j"], pr["i"], pr["v"]))
            # 32-bit indices: the per-call gathers over all pairs dominate the cost
            ti, dj = pr["i"][o].astype(np.int32), pr["j"][o].astype(np.int32)
            self._sorted = (ti, dj, self._det_edge[dj].astype(np.int32),
                            self.match_lab[ti] == RIDGE)
            self._det_p = self._det_p[:0]  # no longer needed
        return self._sorted

    def matched_scores(self, ridge: np.ndarray, ravine: np.ndarray) -> dict[str, float]:
        """One-to-one matched precision, recall and F1 of one labelling.

        See the module conventions. Keys: ``precision_matched``, ``recall_matched``,
        ``f1_matched`` (typed), the same with ``_any`` (untyped), ``_ridge`` and
        ``_ravine`` (per class).
        """
        masks = (np.asarray(ridge, dtype=bool), np.asarray(ravine, dtype=bool))
        any_mask = masks[0] | masks[1]
        ti, dj, de, t_ridge = self._match_pairs()
        nd = len(self._det_w)
        # typed: one problem, the ravine copy of every detected sample offset by nd;
        # true samples have one label, so each pair is in at most one class
        use_v = masks[1][de] & ~t_ridge
        sel = (masks[0][de] & t_ridge) | use_v
        mt, md, _ = greedy_match(ti[sel], dj[sel] + nd * use_v[sel], self.match_w,
                                 np.concatenate([self._det_w, self._det_w]))
        m_det = np.array([md[:nd].sum(), md[nd:].sum()])
        m_true = np.array([mt[self.match_lab == c].sum() for c in (RIDGE, RAVINE)])
        sel = any_mask[de]
        mt_any, _, _ = greedy_match(ti[sel], dj[sel], self.match_w, self._det_w)
        det_len = np.array([self.edge_length[mk].sum() for mk in masks])
        total_true = self.match_len.sum()
        out: dict[str, float] = {}
        p, r = _ratio(m_det.sum(), det_len.sum()), _ratio(m_true.sum(), total_true)
        out.update(precision_matched=p, recall_matched=r,
                   f1_matched=_f1(np.nan_to_num(p), np.nan_to_num(r)))
        # matched detected length = matched true length
        pa = _ratio(mt_any.sum(), self.edge_length[any_mask].sum())
        ra = _ratio(mt_any.sum(), total_true)
        out.update(precision_matched_any=pa, recall_matched_any=ra,
                   f1_matched_any=_f1(np.nan_to_num(pa), np.nan_to_num(ra)))
        for c, name in enumerate(LABELS):
            pc, rc = _ratio(m_det[c], det_len[c]), _ratio(m_true[c], self.match_len[c])
            out[f"precision_matched_{name}"], out[f"recall_matched_{name}"] = pc, rc
            out[f"f1_matched_{name}"] = _f1(np.nan_to_num(pc), np.nan_to_num(rc)) \
                if self.match_len[c] > 0 else float("nan")
        return out

    def scores(self, ridge: np.ndarray, ravine: np.ndarray) -> dict[str, float]:
        """Precision, recall and F1 (typed, untyped, per class) of one labelling."""
        masks = (np.asarray(ridge, dtype=bool), np.asarray(ravine, dtype=bool))
        any_mask = masks[0] | masks[1]
        det_len = np.array([self.edge_length[mk].sum() for mk in masks])
        tp_det = np.array([self.within[c][mk].sum() for c, mk in enumerate(masks)])
        any_det = self.within[2][any_mask].sum()
        any_len = self.edge_length[any_mask].sum()
        hit = [np.asarray(self.near @ mk.astype(np.float64)).ravel() > 0 for mk in masks]
        tp_true = np.array([self.rec_w[(self.rec_lab == c) & hit[c]].sum() for c in (0, 1)])
        any_true = self.rec_w[hit[0] | hit[1]].sum()
        total_true = self.true_len.sum()
        out: dict[str, float] = {}
        p, r = _ratio(tp_det.sum(), det_len.sum()), _ratio(tp_true.sum(), total_true)
        out.update(precision=p, recall=r, f1=_f1(np.nan_to_num(p), np.nan_to_num(r)))
        pa, ra = _ratio(any_det, any_len), _ratio(any_true, total_true)
        out.update(precision_any=pa, recall_any=ra,
                   f1_any=_f1(np.nan_to_num(pa), np.nan_to_num(ra)))
        for c, name in enumerate(LABELS):
            pc, rc = _ratio(tp_det[c], det_len[c]), _ratio(tp_true[c], self.true_len[c])
            out[f"precision_{name}"], out[f"recall_{name}"] = pc, rc
            out[f"f1_{name}"] = _f1(np.nan_to_num(pc), np.nan_to_num(rc)) \
                if self.true_len[c] > 0 else float("nan")
        out["detected_length_h"] = float(any_len / self.truth.h)
        out["true_length_h"] = float(total_true / self.truth.h)
        return out

    def _labelled_samples(self, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Samples of the labelled edges at ``h/10``, plus their end points (weight 0),
        so that distances to the detection are exact to ``h/20`` up to its very ends."""
        e = self.edges[mask]
        p, w, _ = sample_segments(self.V[e[:, 0]], self.V[e[:, 1]], self.truth.h / 10)
        ends = self.V[np.unique(e)]
        return np.concatenate([p, ends]), np.concatenate([w, np.zeros(len(ends))])

    def distances(self, ridge: np.ndarray, ravine: np.ndarray) -> dict[str, float]:
        """Mean and 95th percentile distances both ways, in units of ``h``."""
        h = self.truth.h
        nan = float("nan")
        out = dict.fromkeys(("det_to_true_mean", "det_to_true_p95", "true_to_det_mean",
                             "true_to_det_p95"), nan)
        any_mask = np.asarray(ridge, dtype=bool) | np.asarray(ravine, dtype=bool)
        if not any_mask.any() or self.tree is None:
            return out
        dp, dw = self._labelled_samples(any_mask)
        d = self.tree.query(dp)[0] / h
        back = cKDTree(dp).query(self.true_p)[0] / h
        out.update(det_to_true_mean=float(np.average(d, weights=dw)),
                   det_to_true_p95=weighted_quantile(d, dw, 0.95),
                   true_to_det_mean=float(np.average(back, weights=self.true_w)),
                   true_to_det_p95=weighted_quantile(back, self.true_w, 0.95))
        return out

    def confusion(self, ridge: np.ndarray, ravine: np.ndarray) -> np.ndarray:
        """(2, 3) detected length fractions: rows detected ridge/ravine, columns true
        ridge/ravine/none (the label of the nearest true curve within ``tol``)."""
        conf = np.zeros((2, 3))
        if self.tree is None:
            return conf
        for c, mk in enumerate((ridge, ravine)):
            mk = np.asarray(mk, dtype=bool)
            if not mk.any():
                continue
            dp, dw = self._labelled_samples(mk)
            d, j = self.tree.query(dp)
            col = np.where(d <= self.radius, self.true_lab[j], 2)
            conf[c] = np.bincount(col, dw, 3)
        total = conf.sum()
        return conf / total if total > 0 else conf

    def evaluate(self, ridge: np.ndarray, ravine: np.ndarray) -> dict[str, float]:
        """Every measure of one labelling (see the module conventions)."""
        out = self.scores(ridge, ravine)
        out.update(self.matched_scores(ridge, ravine))
        ridge, ravine = np.asarray(ridge, dtype=bool), np.asarray(ravine, dtype=bool)
        n = len(self.V)
        for name, mk in (("ridge", ridge), ("ravine", ravine)):
            out.update({f"{name}_{k}": v for k, v in curve_quality(self.edges, mk, n).items()})
        out.update(curve_quality(self.edges, ridge | ravine, n))
        out.update(self.distances(ridge, ravine))
        conf = self.confusion(ridge, ravine)
        for i, det in enumerate(LABELS):
            for j, tru in enumerate((*LABELS, "none")):
                out[f"conf_{det}_as_{tru}"] = float(conf[i, j])
        matched = conf[:, :2].sum()
        # matched length whose label disagrees with the nearest true curve
        out["label_confusion"] = float((conf[0, 1] + conf[1, 0]) / matched) if matched > 0 \
            else float("nan")
        return out


def evaluate(truth: Truth, V: np.ndarray, edges: np.ndarray, ridge: np.ndarray,
             ravine: np.ndarray, tol: float = 2.0) -> dict[str, float]:
    """Every measure of one detection against ``truth`` (see the module conventions).

    Parameters
    ----------
    truth : Truth
    V : (n, 3) float array
        Where the detection mesh's vertices are judged to be.
    edges : (m, 2) int array
    ridge, ravine : (m,) bool arrays
    tol : float
        Matching tolerance in units of ``truth.h``.
    """
    return Evaluator(truth, V, edges, tol).evaluate(ridge, ravine)


def true_curves(truth: Truth, through_deg: float = 60.0) -> list[np.ndarray]:
    """The true curves of ``truth`` as point polylines: its segments chained, straight
    through junctions that turn by less than ``through_deg`` (as voroskel chains its
    own lines), split at the others."""
    seg = truth.segments.reshape(-1, 3)
    if len(seg) == 0:
        return []
    pts, inv = np.unique(np.round(seg, 9), axis=0, return_inverse=True)
    e = inv.reshape(-1, 2)
    e = e[e[:, 0] != e[:, 1]]
    return [pts[c] for c in polylines(e, np.ones(len(e), dtype=bool), len(pts), pts,
                                      through_deg)]


def curve_counts(truth: Truth, lines: list[np.ndarray], tol: float = 2.0
                 ) -> dict[str, float]:
    """How many detected polylines each true curve is drawn with.

    A detected polyline (points, where they are judged) belongs to the true curve
    nearest to most of its length within ``tol`` h, or to none.

    Returns
    -------
    dict
        ``true_curves``; ``matched_polylines`` (polylines that belong to a curve);
        ``polylines_per_true_curve`` (those per true curve they cover: 1 is one whole
        polyline per curve; NaN when none is covered); ``unmatched_polylines``.
    """
    curves = true_curves(truth)
    out = {"true_curves": len(curves), "matched_polylines": 0,
           "polylines_per_true_curve": float("nan"), "unmatched_polylines": 0}
    if not curves or not lines:
        out["unmatched_polylines"] = len(lines)
        return out
    samples, owner = [], []
    for i, c in enumerate(curves):
        p, _, _ = sample_segments(c[:-1], c[1:], truth.h / 10)
        samples.append(p)
        owner.append(np.full(len(p), i))
    tree = cKDTree(np.concatenate(samples))
    own = np.concatenate(owner)
    covered = set()
    for P in lines:
        P = np.asarray(P, dtype=np.float64)
        mid, w, _ = sample_segments(P[:-1], P[1:], truth.h / 4)
        d, j = tree.query(mid)
        near = d <= tol * truth.h
        if w[near].sum() <= 0.5 * w.sum():
            out["unmatched_polylines"] += 1
            continue
        covered.add(int(np.bincount(own[j[near]], weights=w[near]).argmax()))
        out["matched_polylines"] += 1
    if covered:
        out["polylines_per_true_curve"] = out["matched_polylines"] / len(covered)
    return out
