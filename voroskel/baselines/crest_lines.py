"""Crest lines from curvature extrema (Ohtake, Belyaev, Seidel 2004; Yoshizawa,
Belyaev, Seidel 2005).

Conventions
-----------
* A **ridge** point is where ``k_max`` has a maximum along its own curvature line:
  ``e_max = dk_max/ds = 0`` along ``d_max``, ``de_max/ds < 0``, and ``k_max > |k_min|``.
  A **ravine** point is the mirror image: ``e_min = 0`` along ``d_min``, a minimum of
  ``k_min`` (``de_min/ds > 0``), and ``k_min < -|k_max|``. Curvatures and derivatives
  come from :mod:`voroskel.baselines.curvature` (positive = convex for an outward mesh).
* On a mesh edge ``(i, j)`` the direction at ``j`` is first flipped to agree with the
  one at ``i`` (``d_i . d_j >= 0``), flipping ``e_j`` with it. The edge holds a zero
  crossing when ``e_i`` and the flipped ``e_j`` have opposite signs, at the linear
  interpolation point ``p_i + t (p_j - p_i)``, ``t = e_i / (e_i - e_j)``. It is a
  maximum when ``e`` decreases along the (summed) direction ``d_i + d_j``, i.e.
  ``e_i ((d_i + d_j) . (p_j - p_i)) > 0``; for ravines the inequality is reversed. The
  dominance condition must hold at both ends.
* In a triangle with two crossed edges the two crossing points are joined by a
  segment; with three, each is joined to their centroid. Segments sharing a crossing
  point form lines; so do crossings snapped to the same vertex (see below), which
  rejoins a line that a sign flip of ``e`` next to the crest has cut. The
  **ridgeness** of a line is ``∫ |k| ds`` along it (``k`` linearly interpolated at the
  crossing points), a dimensionless number, unchanged by scaling; lines below the
  threshold are dropped.
* **Edge labels** (the common form of :mod:`voroskel.baselines.common`): each crossing
  is snapped to the nearer end of its edge, and a segment labels the mesh edge between
  the snapped ends of its two crossings when these differ (both lie in the segment's
  triangle, so that edge exists). Snapped edges lie within half an edge of the crest
  and consecutive ones share a vertex, so a crest line becomes a chain of edges. The
  exact (sub-edge) lines are kept in ``Features.curves``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from voroskel.baselines.common import Detector, Features
from voroskel.baselines.curvature import (
    DEFAULT_DERIVATIVE_RINGS,
    DEFAULT_RADIUS,
    Curvature,
    curvature_derivatives,
    principal_curvatures,
)
from voroskel.mesh import adjacency
from voroskel.mesh.adjacency import Topology

#: Ridgeness threshold (``∫|k| ds``, dimensionless). One value for every mesh and noise
#: level; we picked it by looking at the noise-free CAD meshes of the comparison
#: (``analysis/``), where it is about the best single value: if anything this favours
#: the baseline.
DEFAULT_RIDGENESS = 1.0


@dataclass
class CrestCandidates:
    """Every ridge or ravine line before the ridgeness threshold.

    Attributes
    ----------
    kind : {'ridge', 'ravine'}
    points : (q, 3) float array
        Nodes: crossing points (one per crossed edge) and triangle centroids.
    segments : (s, 2) int array
        Pairs of node indices.
    line : (s,) int array
        Line (connected component) of every segment.
    ridgeness : (L,) float array
        ``∫|k| ds`` of every line.
    snapped_edge : (s,) int array
        Mesh edge labelled by every segment, ``-1`` if none.
    """

    kind: str
    points: np.ndarray
    segments: np.ndarray
    line: np.ndarray
    ridgeness: np.ndarray
    snapped_edge: np.ndarray

    def keep(self, threshold: float) -> np.ndarray:
        """Segments of lines whose ridgeness reaches ``threshold``, (s,) bool."""
        return self.ridgeness[self.line] >= threshold if len(self.line) else \
            np.zeros(0, dtype=bool)

    def edge_mask(self, threshold: float, n_edges: int) -> np.ndarray:
        """Mesh edges labelled by the lines kept at ``threshold``, (m,) bool."""
        mask = np.zeros(n_edges, dtype=bool)
        k = self.keep(threshold) & (self.snapped_edge >= 0)
        mask[self.snapped_edge[k]] = True
        return mask

    def curves(self, threshold: float) -> list[np.ndarray]:
        """The kept lines as polylines of points (closed ones repeat their start)."""
        k = self.keep(threshold)
        if not k.any():
            return []
        chains = adjacency.polylines(self.segments, k, len(self.points))
        return [self.points[c] for c in chains]


@dataclass
class CrestDetector:
    """Curvatures and crest-line candidates of a mesh; :meth:`select` applies a threshold.

    Build it with :func:`crest_candidates`; one instance serves any number of
    thresholds (the threshold sweep of the comparison reuses it).
    """

    V: np.ndarray
    topo: Topology
    curvature: Curvature
    ridge: CrestCandidates
    ravine: CrestCandidates
    params: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    @property
    def edges(self) -> np.ndarray:
        """The mesh edges the masks refer to."""
        return self.topo.ev

    def masks(self, threshold: float = DEFAULT_RIDGENESS) -> tuple[np.ndarray, np.ndarray]:
        """Ridge and ravine edge masks of the lines with ridgeness at least ``threshold``."""
        m = len(self.topo.ev)
        return self.ridge.edge_mask(threshold, m), self.ravine.edge_mask(threshold, m)

    def select(self, threshold: float = DEFAULT_RIDGENESS) -> Features:
        """Ridges and ravines of the lines with ridgeness at least ``threshold``."""
        t0 = time.perf_counter()
        out = Features.from_masks(
            "crest_lines", self.V, self.topo.ev, *self.masks(threshold),
            params={**self.params, "ridgeness": float(threshold)},
            timings=dict(self.timings),
            curves={"ridge": self.ridge.curves(threshold),
                    "ravine": self.ravine.curves(threshold)})
        out.timings["select"] = time.perf_counter() - t0
        out.timings["total"] = sum(v for k, v in out.timings.items() if k != "total")
        return out


def detect(V: np.ndarray, F: np.ndarray, ridgeness: float = DEFAULT_RIDGENESS,
           radius: int = DEFAULT_RADIUS,
           derivative_rings: int = DEFAULT_DERIVATIVE_RINGS) -> Features:
    """Ridges and ravines as crest lines of the principal curvatures.

    Parameters
    ----------
    V : (n, 3) float array
    F : (f, 3) int array
        Outward-oriented triangles.
    ridgeness : float
        Lines with ``∫|k| ds`` below this are dropped.
    radius : int
        Neighbourhood (rings) of libigl's curvature fit.
    derivative_rings : int
        Neighbourhood of the polynomial fit of the curvature derivatives.

    Returns
    -------
    Features
        On the input mesh, with the sub-edge lines in ``curves``.
    """
    mesh = Topology.from_arrays(np.asarray(V, dtype=np.float64), np.asarray(F, np.int64))
    return crest_candidates(mesh, radius, derivative_rings).select(ridgeness)


def crest_candidates(mesh: Topology, radius: int = DEFAULT_RADIUS,
                     derivative_rings: int = DEFAULT_DERIVATIVE_RINGS) -> CrestDetector:
    """Curvatures, derivatives and every candidate line of ``mesh`` (see
    :class:`CrestDetector`)."""
    V, F = mesh.V, mesh.F
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    curv = principal_curvatures(V, F, radius)
    t1 = time.perf_counter()
    timings["curvature"] = t1 - t0
    curv = curvature_derivatives(mesh, curv, derivative_rings)
    t2 = time.perf_counter()
    timings["derivatives"] = t2 - t1
    ridge = _candidates(V, F, mesh, curv, "ridge")
    ravine = _candidates(V, F, mesh, curv, "ravine")
    timings["lines"] = time.perf_counter() - t2
    return CrestDetector(V=V, topo=mesh, curvature=curv, ridge=ridge, ravine=ravine,
                         params={"radius": radius, "derivative_rings": derivative_rings},
                         timings=timings)


def _candidates(V: np.ndarray, F: np.ndarray, topo: Topology, curv: Curvature,
                kind: str, join_snapped: bool = True) -> CrestCandidates:
    """Zero crossings, segments, lines and their ridgeness for one kind."""
    assert curv.e_max is not None and curv.e_min is not None
    if kind == "ridge":
        k, e, d = curv.k_max, curv.e_max, curv.d_max
        dominant = k > np.abs(curv.k_min)
    else:
        k, e, d = curv.k_min, curv.e_min, curv.d_min
        dominant = k < -np.abs(curv.k_max)
    i, j = topo.ev[:, 0], topo.ev[:, 1]
    flip = np.where((d[i] * d[j]).sum(1) < 0, -1.0, 1.0)
    ei, ej = e[i], flip * e[j]
    dbar = d[i] + flip[:, None] * d[j]
    along = (dbar * (V[j] - V[i])).sum(1)
    with np.errstate(invalid="ignore"):
        extremum = ei * along > 0 if kind == "ridge" else ei * along < 0
        crossed = (ei * ej < 0) & extremum & dominant[i] & dominant[j] \
            & np.isfinite(ei) & np.isfinite(ej)
    m = len(topo.ev)
    t = np.zeros(m)
    t[crossed] = ei[crossed] / (ei[crossed] - ej[crossed])
    cross_pt = V[i] + t[:, None] * (V[j] - V[i])
    cross_k = (1 - t) * k[i] + t * k[j]
    snap = np.where(t < 0.5, i, j)

    fe = topo.side_edges  # (f, 3)
    c = crossed[fe]
    n_cross = c.sum(1)
    # two crossings: one segment between them
    two = np.flatnonzero(n_cross == 2)
    order = np.argsort(~c[two], axis=1, kind="stable")[:, :2]  # the two crossed sides
    sa = fe[two, order[:, 0]]
    sb = fe[two, order[:, 1]]
    seg2 = np.stack([sa, sb], 1)
    snap2 = topo.edge_between(snap[sa], snap[sb])
    snap2[snap[sa] == snap[sb]] = -1
    # three crossings: each to the centroid node (index m + face)
    three = np.flatnonzero(n_cross == 3)
    cen = m + three
    seg3 = np.stack([fe[three].ravel(), np.repeat(cen, 3)], 1)
    s3 = snap[fe[three]]  # (t, 3)
    s3n = np.roll(s3, -1, axis=1)
    snap3 = topo.edge_between(s3.ravel(), s3n.ravel())
    snap3[(s3 == s3n).ravel()] = -1
    segments = np.concatenate([seg2, seg3]).astype(np.int64)
    snapped = np.concatenate([snap2, snap3]).astype(np.int64)

    points = np.concatenate([cross_pt, np.zeros((len(F), 3))])
    node_k = np.concatenate([cross_k, np.zeros(len(F))])
    if len(three):
        points[cen] = cross_pt[fe[three]].mean(1)
        node_k[cen] = cross_k[fe[three]].mean(1)
    # compact the node set to the nodes segments use
    used, inv = np.unique(segments.ravel(), return_inverse=True)
    segments = inv.reshape(-1, 2)
    points, node_k = points[used], node_k[used]
    q = len(used)
    if len(segments):
        a, b = segments[:, 0], segments[:, 1]
        if join_snapped:
            # also join every crossing to its snapped vertex (nodes q..q+n-1): lines
            # broken by a sign flip of e next to the crest meet again there
            is_cross = used < m
            a = np.concatenate([a, np.flatnonzero(is_cross)])
            b = np.concatenate([b, q + snap[used[is_cross]]])
        n_graph = q + len(V)
        g = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(n_graph, n_graph))
        _, label = connected_components(g, directed=False)
        line = label[segments[:, 0]]
        length = np.linalg.norm(points[segments[:, 0]] - points[segments[:, 1]], axis=1)
        w = length * 0.5 * (np.abs(node_k[segments[:, 0]]) + np.abs(node_k[segments[:, 1]]))
        ridgeness = np.bincount(line, w, n_graph)
    else:
        line = np.zeros(0, dtype=np.int64)
        ridgeness = np.zeros(0)
    return CrestCandidates(kind=kind, points=points, segments=segments, line=line,
                           ridgeness=ridgeness, snapped_edge=snapped)


#: The registry record (:data:`voroskel.baselines.DETECTORS`).
DETECTOR = Detector(
    name="crest_lines", label="crest lines", prepare=crest_candidates,
    threshold_name="ridgeness", default=DEFAULT_RIDGENESS,
    sweep=(0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0),
    summary=f"libigl curvature ({DEFAULT_RADIUS}-ring), quadratic fit of dk/ds on the "
    f"{DEFAULT_DERIVATIVE_RINGS}-ring, ridgeness ∫|k|ds ≥ {DEFAULT_RIDGENESS:g}",
    params={"radius": DEFAULT_RADIUS, "derivative_rings": DEFAULT_DERIVATIVE_RINGS})
