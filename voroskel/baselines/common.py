"""The result type shared by every feature detector, and mesh helpers they all use.

Conventions
-----------
* A detector's answer is a :class:`Features`: a boolean label per **edge of the mesh
  it worked on** (``ridge``, ``ravine``), the vertex polylines those edges chain into
  (:func:`voroskel.mesh.adjacency.polylines`, so a closed loop repeats its first vertex),
  and the positions ``V`` of that mesh. This is the form :func:`voroskel.extract`
  gives (``e:ridge``/``e:ravine`` per surface edge, ``r.ridges``/``r.ravines``);
  :func:`from_voroskel` converts its result, so a comparison treats all methods alike.
  The mesh may differ from the input: voroskel Loop-subdivides small meshes first.
* Ridges are convex features (the surface bends away from its outward normal,
  ``k_max > 0``), ravines concave ones. Every detector assumes a consistently,
  **outward** oriented mesh (what :func:`voroskel.mesh.repair_mesh` and voroskel's
  orientation produce); on an inverted mesh ridges and ravines swap.
* Edges of a mesh built here are the unique vertex pairs ``(i, j)``, ``i < j``, in
  lexicographic order (:func:`mesh_edges`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp

from voroskel.mesh import adjacency


@dataclass
class Features:
    """Ridges and ravines found by one method on one mesh.

    Attributes
    ----------
    method : str
        Name of the detector (``"voroskel"``, ``"crest_lines"``, ...).
    V : (n, 3) float array
        Vertex positions of the mesh the labels refer to.
    edges : (m, 2) int array
        Its edges (vertex index pairs).
    ridge, ravine : (m,) bool arrays
        Feature label per edge; an edge may carry both.
    ridges, ravines : lists of int arrays
        Polylines of vertex indices chaining the labelled edges.
    params : dict
        The parameters and thresholds actually used (JSON-able).
    timings : dict
        Seconds per stage; ``"total"`` is the whole detection.
    curves : dict
        Optional sub-edge geometry: ``{"ridge": [(k, 3) arrays], "ravine": [...]}``,
        e.g. the crest lines through their zero crossings before snapping to edges.
    """

    method: str
    V: np.ndarray
    edges: np.ndarray
    ridge: np.ndarray
    ravine: np.ndarray
    ridges: list[np.ndarray]
    ravines: list[np.ndarray]
    params: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    curves: dict[str, list[np.ndarray]] = field(default_factory=dict, repr=False)

    @classmethod
    def from_masks(cls, method: str, V: np.ndarray, edges: np.ndarray, ridge: np.ndarray,
                   ravine: np.ndarray, **kw: Any) -> Features:
        """Build the result from edge masks, chaining them into polylines."""
        n = len(V)
        return cls(method=method, V=V, edges=edges, ridge=ridge, ravine=ravine,
                   ridges=adjacency.polylines(edges, ridge, n),
                   ravines=adjacency.polylines(edges, ravine, n), **kw)

    def counts(self) -> dict[str, int]:
        """Numbers of ridge/ravine edges and polylines."""
        return {"ridge_edges": int(self.ridge.sum()), "ravine_edges": int(self.ravine.sum()),
                "ridge_polylines": len(self.ridges), "ravine_polylines": len(self.ravines)}


class Prepared(Protocol):
    """A detector's per-mesh state: the costly part done once, thresholds applied after.

    ``edges`` are the mesh edges its masks refer to; ``masks(t)`` gives the ridge and
    ravine edge masks at threshold ``t`` (cheap, for sweeps), ``select(t)`` the whole
    :class:`Features`.
    """

    edges: np.ndarray

    def masks(self, threshold: float) -> tuple[np.ndarray, np.ndarray]: ...

    def select(self, threshold: float) -> Features: ...


@dataclass(frozen=True)
class Detector:
    """One feature detector of the registry (:data:`voroskel.baselines.DETECTORS`).

    Attributes
    ----------
    name : str
        Registry key and ``Features.method``.
    label : str
        Name in reports and plots.
    prepare : callable
        ``prepare(V, F) -> Prepared``: curvatures, angles, ... of one mesh.
    threshold_name : str
        What the threshold is (``"angle_deg"``, ``"percentile"``, ...).
    default : float
        The fixed threshold, chosen a priori (see the module of the detector).
    sweep : tuple of float
        Thresholds tried for the per-case tuned upper bound of the comparison.
    summary : str
        The fixed parameters in words (for the comparison report).
    """

    name: str
    label: str
    prepare: Callable[[np.ndarray, np.ndarray], Prepared]
    threshold_name: str
    default: float
    sweep: tuple[float, ...]
    summary: str

    def detect(self, V: np.ndarray, F: np.ndarray, threshold: float | None = None
               ) -> Features:
        """Prepare and select in one call (``threshold`` defaults to :attr:`default`)."""
        t0 = time.perf_counter()
        out = self.prepare(V, F).select(self.default if threshold is None else threshold)
        out.timings["total"] = time.perf_counter() - t0
        return out


def from_voroskel(result: Any, seconds: float | None = None) -> Features:
    """Convert a :class:`voroskel.Result` to :class:`Features` (on its own surface).

    Parameters
    ----------
    result : voroskel.Result
    seconds : float, optional
        Wall time of the whole call; defaults to the sum of the stage timings.
    """
    from voroskel.mesh import properties as prop

    V = np.array(result.vertices)
    edges = np.array(result.edges)
    timings = dict(result.timings)
    timings["total"] = float(seconds if seconds is not None else sum(result.timings.values()))
    return Features(method="voroskel", V=V, edges=edges,
                    ridge=np.asarray(result.array(prop.E_RIDGE), dtype=bool),
                    ravine=np.asarray(result.array(prop.E_RAVINE), dtype=bool),
                    ridges=list(result.ridges), ravines=list(result.ravines),
                    params=result.params.to_dict(), timings=timings)


@dataclass
class MeshTopology:
    """Edges of a triangle mesh and how they meet the triangles.

    Attributes
    ----------
    edges : (m, 2) int array
        Unique edges ``(i, j)`` with ``i < j``, lexicographically sorted.
    face_edges : (f, 3) int array
        Edge index of the sides ``(F[:,0],F[:,1])``, ``(F[:,1],F[:,2])``,
        ``(F[:,2],F[:,0])`` of every triangle.
    edge_faces : (m, 2) int array
        The two triangles of every edge, ``-1`` where there is no second one
        (boundary); for a non-manifold edge, two of its triangles.
    """

    edges: np.ndarray
    face_edges: np.ndarray
    edge_faces: np.ndarray
    n_vertices: int

    def edge_index(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Index of the edges ``(a[k], b[k])`` (either order); ``-1`` if not an edge."""
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        keys = self.edges[:, 0] * self.n_vertices + self.edges[:, 1]
        q = lo * self.n_vertices + hi
        pos = np.clip(np.searchsorted(keys, q), 0, len(keys) - 1)
        return np.where(keys[pos] == q, pos, -1)


def mesh_edges(F: np.ndarray, n_vertices: int | None = None) -> MeshTopology:
    """Edges of the triangles ``F`` and their incidences (see :class:`MeshTopology`)."""
    F = np.asarray(F, dtype=np.int64)
    n = int(F.max()) + 1 if n_vertices is None else int(n_vertices)
    side = np.stack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]], axis=1)  # (f, 3, 2)
    lo, hi = side.min(axis=2).ravel(), side.max(axis=2).ravel()
    keys, inv = np.unique(lo * n + hi, return_inverse=True)
    inv = inv.ravel()
    edges = np.stack([keys // n, keys % n], axis=1)
    face = np.repeat(np.arange(len(F)), 3)
    order = np.argsort(inv, kind="stable")
    first = np.r_[True, inv[order][1:] != inv[order][:-1]]
    edge_faces = np.full((len(keys), 2), -1, dtype=np.int64)
    edge_faces[inv[order][first], 0] = face[order][first]
    # the second triangle of an edge is the next halfedge in sorted order
    second = ~first
    edge_faces[inv[order][second], 1] = face[order][second]
    return MeshTopology(edges=edges, face_edges=inv.reshape(-1, 3), edge_faces=edge_faces,
                        n_vertices=n)


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unit normals (f, 3) by the right-hand rule (outward for an outward mesh)."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(norm > 0, norm, 1.0)


def average_edge_length(V: np.ndarray, F: np.ndarray) -> float:
    """Mean length of the unique edges of ``(V, F)``."""
    e = mesh_edges(F, len(V)).edges
    return float(np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1).mean())


def ring_pairs(edges: np.ndarray, n_vertices: int, rings: int) -> tuple[np.ndarray, np.ndarray]:
    """All pairs ``(i, j)``, ``i != j``, with ``j`` in the ``rings``-ring of ``i``.

    Returns
    -------
    rows, cols : int arrays
        Sorted by ``rows`` (CSR order), so per-vertex sums can use ``np.add.reduceat``.
    """
    a = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])),
                      shape=(n_vertices, n_vertices)).tocsr()
    a = ((a + a.T) > 0).astype(np.int8)
    reach = a.copy()
    step = a
    for _ in range(rings - 1):
        step = (step @ a > 0).astype(np.int8)
        reach = ((reach + step) > 0).astype(np.int8)
    reach.setdiag(0)
    reach.eliminate_zeros()
    reach = reach.tocsr()
    reach.sort_indices()
    rows = np.repeat(np.arange(n_vertices), np.diff(reach.indptr))
    return rows, reach.indices.astype(np.int64)
