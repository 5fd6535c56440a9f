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
* Every detector reads the mesh as one :class:`voroskel.mesh.adjacency.Topology`, built
  once per mesh and shared (the comparison hands the same one to all of them): its
  edges in OpenMesh's order are the edges every mask refers to.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp

from voroskel.mesh import adjacency
from voroskel.mesh.adjacency import Topology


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
        ``prepare(mesh) -> Prepared``: curvatures, angles, ... of one mesh
        (a :class:`voroskel.mesh.adjacency.Topology`).
    threshold_name : str
        What the threshold is (``"angle_deg"``, ``"percentile"``, ...).
    default : float
        The fixed threshold, chosen a priori (see the module of the detector).
    sweep : tuple of float
        Thresholds tried for the per-case tuned upper bound of the comparison.
    summary : str
        The fixed parameters in words (for the comparison report).
    params : dict
        Every other fixed number of the detector by name (its module's ``DEFAULT_*``),
        recorded with the comparison's results (``config.methods``).
    """

    name: str
    label: str
    prepare: Callable[[Topology], Prepared]
    threshold_name: str
    default: float
    sweep: tuple[float, ...]
    summary: str
    params: dict[str, float] = field(default_factory=dict)

    def detect(self, V: np.ndarray, F: np.ndarray, threshold: float | None = None
               ) -> Features:
        """Prepare and select in one call (``threshold`` defaults to :attr:`default`)."""
        t0 = time.perf_counter()
        mesh = Topology.from_arrays(np.asarray(V, dtype=np.float64), np.asarray(F, np.int64))
        out = self.prepare(mesh).select(self.default if threshold is None else threshold)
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


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unit normals (f, 3) by the right-hand rule (outward for an outward mesh)."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(norm > 0, norm, 1.0)


def average_edge_length(V: np.ndarray, F: np.ndarray) -> float:
    """Mean length of the unique edges of ``(V, F)``."""
    return float(Topology.from_arrays(np.asarray(V, dtype=np.float64),
                                      np.asarray(F, dtype=np.int64)).edge_lengths.mean())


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
