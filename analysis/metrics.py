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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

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


class Evaluator:
    """Precomputed matching of one truth against the edges of one detection mesh.

    Thresholding a detector only changes which edges are labelled, so the geometry is
    matched once here and :meth:`scores` costs a few sparse products (the threshold
    sweeps of the comparison rely on it). Only edges that can come within ``tol`` of
    the truth are sampled; :meth:`distances` and :meth:`confusion` sample the labelled
    edges on demand. :func:`evaluate` is the one-shot form.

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
